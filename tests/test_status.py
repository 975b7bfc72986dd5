"""One outcome vocabulary (tendoscope.status.Status) across statics, simulation, Riccati,
the observer and the integrators; InputError from the integrators and the Riccati solver."""

import json

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation.riccati import RiccatiSolver, solve_filter_are
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.model.gvs import GVSModel
from tendoscope.setups import preset
from tendoscope.simulation.integrators import RK4, RK45, get_integrator
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics
from tendoscope.status import Status


def test_every_outcome_speaks_status():
    m = GVSModel(preset("paper-1tendon"), "ky=1")
    st = solve_statics(m, [-1.0])
    assert st.status is Status.OK and st.converged
    bad = solve_statics(m, [-1.0], max_iter=1, max_load_steps=1)
    assert bad.status is Status.NOT_CONVERGED and not bad.converged
    sim = simulate(m, 0.02, [-0.5], dt_out=0.01)
    assert sim.status is Status.OK and sim.success
    A = np.array([[0.0, 1.0], [-1.0, -0.1]])
    res = solve_filter_are(A, np.array([[1.0, 0.0]]), np.eye(2), np.eye(1), 0.5)
    assert res.status is Status.OK and res.ok
    hidden = solve_filter_are(np.diag([1.0, -1.0]), np.array([[0.0, 1.0]]), np.eye(2), np.eye(1), 0.0)
    assert hidden.status is Status.NOT_DETECTABLE and not hidden.ok
    e = SDREObserver(m).update(0.0, [0.0], [0.0])
    assert isinstance(e.status, Status) and e.status.ok
    # string-compatible: JSON and comparisons see the old strings
    assert json.dumps({"s": Status.GAIN_FALLBACK}) == '{"s": "gain_fallback"}'
    assert Status.OK == "ok" and f"{Status.DIVERGED}" == "diverged"


@pytest.mark.parametrize("make, field", [
    (lambda: RK4(dt=-1.0), "dt"),
    (lambda: RK45(rtol=0.0), "rtol"),
    (lambda: RK45(rtol=2.0), "rtol"),
    (lambda: RK45(atol=-1.0), "atol"),
    (lambda: get_integrator("euler"), "integrator"),
    (lambda: RiccatiSolver(2, 1, np.eye(2), np.eye(1), alpha=-1.0), "alpha"),
    (lambda: RiccatiSolver(2, 1, np.eye(2), -np.eye(1), 0.0), "R"),
])
def test_solver_options_raise_input_error(make, field):
    with pytest.raises(InputError) as exc:
        make()
    assert exc.value.field == field and "expected" in str(exc.value)


def test_fit_result_status_and_warnings():
    from tendoscope.experiment.identify import FitResult

    z = np.zeros(1)
    f = FitResult("s", ("E",), z + 1, z, z + 1, z, np.eye(1), 1, False, "max nfev", 0.0, "ky=1")
    assert f.status is Status.NOT_CONVERGED
    assert any("did not converge" in w for w in f.warnings)
