"""Explicit integrators on a stiff model (issue 9, item 6): a blow-up stops with an error
naming stiffness, and a slow or unstable explicit run warns once. The reference is the
stability limit of RK4 on the real axis (h |lambda| <= 2.785) with lambda from the
model's linearisation."""

import warnings

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.errors import TendoscopeError
from tendoscope.model.gvs import GVSModel
from tendoscope.setups import preset
from tendoscope.simulation.integrators import get_integrator
from tendoscope.simulation.simulate import (
    StiffnessWarning,
    dynamics_function,
    simulate,
    stiffest_rate,
    warn_explicit,
)


@pytest.fixture(scope="module")
def stiff10():
    return GVSModel(preset("paper-1tendon"), "ky=4,ex=4")


def test_rk4_blowup_is_an_error(stiff10):
    with pytest.warns(StiffnessWarning) as w:
        with pytest.raises(TendoscopeError, match="blew up.*--integrator stiff"):
            simulate(stiff10, 1.0, u_a=[-7.0], integrator="rk4", dt=0.01)
    assert len(w) == 1


def test_rk4_blowup_cli_exit_2(capsys):
    rc = main(["simulate", "--robot", "paper-1tendon", "--basis", "ky=4,ex=4", "--duration", "1",
               "--integrator", "rk4", "--dt", "0.01"])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2 and "tip" not in out
    assert lines[0].startswith("tendoscope: warning: ") and lines[-1].startswith("tendoscope: error: simulation blew up")
    assert len(lines) == 2 and "stiff" in lines[-1]


def test_stability_limit_matches_rk4_theory(stiff10):
    """Below the predicted limit RK4 is stable, above it the run blows up."""
    _, jac = dynamics_function(stiff10)
    rate = stiffest_rate(jac, np.zeros(2 * stiff10.n))
    h = 2.785 / rate
    assert 1e4 < rate < 1e6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StiffnessWarning)
        ok = simulate(stiff10, 2000 * h, u_a=[-1.0], integrator="rk4", dt=0.9 * h, dt_out=100 * h)
        assert ok.success and np.isfinite(ok.q).all()
        with pytest.raises(TendoscopeError, match="blew up"):
            simulate(stiff10, 2000 * h, u_a=[-1.0], integrator="rk4", dt=1.2 * h, dt_out=100 * h)


def test_long_explicit_run_warns_once():
    with pytest.warns(StiffnessWarning, match="much faster") as w:
        warn_explicit(get_integrator("rk45"), 8e4, 10.0)
    assert len(w) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warn_explicit(get_integrator("rk45"), 50.0, 10.0)   # not stiff: silent
        warn_explicit(get_integrator("rk4", dt=2e-5), 8e4, 0.1)  # stable and short: silent
