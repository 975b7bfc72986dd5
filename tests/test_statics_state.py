"""``simulation.statics.statics_state`` never hands a non-converged static state back
silently: it raises ``ConvergenceError`` naming the residual and the tolerance, returns the
caller's ``fallback``, or (``best_effort``) the equilibrium of the last converged part of the load with a
``StaticsWarning``; and a
non-converged ``solve_statics`` reports the residual of the ``q`` it returns under the full
load (not that of the last continuation step's part load)."""

import unittest.mock as mock

import numpy as np
import pytest

from tendoscope.errors import ConvergenceError
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.simulation import statics

U = [-5.0]


@pytest.fixture(scope="module")
def model():
    return GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads(gravity=(9.81, 0.0, 0.0)))


def _cut_short(m, u, **_):
    """A real non-converged solve: one Newton step, then one load step (to 10 % of ``u``)."""
    return _real(m, u, max_iter=1, max_load_steps=1)


_real = statics.solve_statics


def test_non_converged_residual_is_the_full_loads(model):
    st = _cut_short(model, U)
    assert not st.converged and np.all(np.isfinite(st.q))
    r, scale = model.system.static_residual(st.q, U)
    assert st.residual == pytest.approx(np.linalg.norm(r) / scale)
    assert st.residual > 1e-3                    # 10 % of the load: far from the equilibrium
    ok = _real(model, U)
    assert ok.converged and ok.residual < statics.DEFAULT_TOL


def test_statics_state_raises_warns_or_falls_back(model):
    from tendoscope.estimation.setup import initial_state

    good = statics.statics_state(model, U)
    np.testing.assert_array_equal(good[:model.n], _real(model, U).q)
    assert not np.any(good[model.n:])
    with mock.patch.object(statics, "solve_statics", _cut_short):
        with pytest.raises(ConvergenceError, match=r"relative residual \S+ against the tolerance 1e-10"):
            statics.statics_state(model, U)
        with pytest.raises(ConvergenceError, match="did not converge"):
            initial_state(model, "statics", U)          # x0 = "statics" does not start silently off
        x0 = np.full(2 * model.n, 0.25)
        np.testing.assert_array_equal(statics.statics_state(model, U, fallback=x0), x0)
        with pytest.warns(statics.StaticsWarning, match="relative residual"):
            x = statics.statics_state(model, U, best_effort=True)
    np.testing.assert_array_equal(x[:model.n], _cut_short(model, U).q)
    assert np.abs(x[:model.n] - good[:model.n]).max() > 1e-3


def test_best_effort_is_an_equilibrium_at_part_of_the_load(model):
    """What ``best_effort`` returns, as its docstring says: not a Newton iterate, but an
    equilibrium of the load scaled by some ``0 < lam < 1`` (here the 10 % continuation step),
    lam recovered by least squares from the residual (linear in the load)."""
    with mock.patch.object(statics, "solve_statics", _cut_short), pytest.warns(statics.StaticsWarning):
        q = statics.statics_state(model, U, best_effort=True)[:model.n]
    ue = model.check_u_e(None)
    Kq, _ = model.system.static_residual(q, [0.0], 0 * ue)
    r, _ = model.system.static_residual(q, U, ue)
    b = Kq - r                                         # Ba U + Be ue at q
    lam = float(Kq @ b / (b @ b))
    res, scale = model.system.static_residual(q, lam * np.asarray(U), lam * ue)
    assert 0.05 < lam < 0.5 and np.linalg.norm(res) / scale < 1e-8, (lam, np.linalg.norm(res) / scale)
    assert np.linalg.norm(r) / scale > 1e-3           # and not under the full load
