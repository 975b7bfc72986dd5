"""The exact state Jacobian of the forward dynamics (issue 19): ``System.jacobian`` with the
inertial terms ``dM/dq qdd``, ``d(C qdot)/dq`` and ``d(C qdot)/dqdot`` (analytic, from the
node wrenches of ``model/_inertial_wrench_kernels.py``, the derivative the base-wrench
Jacobian takes too), checked away from equilibrium (bent, moving, under tendon force) against
Richardson-extrapolated central differences of ``System.dynamics`` (the model's own kernels,
which the analytic derivative does not use): continuous tendons on a stiff basis with gravity
and a tip load, disk tendons with friction on the incompressible law (its ``d(D(q) qdot)/dq``),
and the spacer-disk CRL robot under a tip load."""

import numpy as np
import pytest

from tendoscope.model._inertial_wrench_kernels import inertial_wrench_terms
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import preset, resolve_robot
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot

G = (0.0, 0.0, -9.81)


def _scale(m):
    return np.array([0.3 if u == "rad" else 3e-3 for u in m.basis.units()])


def _state(m, seed=0):
    rng = np.random.default_rng(seed)
    s = _scale(m)
    return np.r_[s * rng.standard_normal(m.n), 20.0 * s * rng.standard_normal(m.n)]


def _fd(fun, x, steps):
    """Richardson-extrapolated central differences ``(4 D(h/2) - D(h)) / 3`` (error h^4),
    one step per state component."""

    def d(c):
        cols = []
        for i in range(len(x)):
            e = np.zeros(len(x))
            e[i] = c * steps[i]
            cols.append((fun(x + e) - fun(x - e)) / (2 * c * steps[i]))
        return np.array(cols).T

    return (4 * d(0.5) - d(1.0)) / 3


def _cases():
    L1 = preset("paper-1tendon").rod.L
    crl = resolve_robot("crl-tdcr")
    return {
        "stiff-continuous": (GVSModel(preset("paper-1tendon"), "ky=3,ex=1",
                                      Loads(G, (PointLoad(L1, (0.0, 0.0, 1.0)),))), [-3.0]),
        "three-tendon": (GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=1", Loads(G)), [-2.0, -0.5, -1.0]),
        "disk-friction": (GVSModel(prototype_robot(mu=0.3), "sections=disks:ky=3,ex=1",
                                   Loads(gravity=PROTOTYPE_GRAVITY)), [-4.0]),
        "crl-spacer-disks-tip-load": (GVSModel(crl, "ky=2,kz=2,ex=1", Loads(G, (PointLoad(
            crl.rod.L, (0.3, -0.2, 0.5)),))), [-3.0, -1.0, -0.5, -2.0]),
    }


@pytest.mark.parametrize("case", list(_cases()))
def test_jacobian_is_exact_away_from_equilibrium(case):
    m, u = _cases()[case]
    u = np.array(u)
    if case == "disk-friction":   # the case that covers d(D(q) qdot)/dq and capstan friction
        assert m.law == "incompressible" and not m._linear and m.transmission.wrench_parts
    sys_ = m.system
    n = m.n
    x = _state(m)
    J = sys_.jacobian(0.0, x, u)
    s = _scale(m)
    # f is quadratic in qdot: central differences in qdot are exact at any step (the large
    # one keeps rounding out); in q the step balances truncation and rounding
    ref = _fd(lambda xx: sys_.dynamics(0.0, xx, u), x, np.r_[1e-2 * s, 20.0 * s])
    # per block: the rate block is much smaller than the stiffness block
    for blk in (np.s_[n:, :n], np.s_[n:, n:]):
        err = np.abs(J[blk] - ref[blk]).max() / np.abs(ref[blk]).max()
        assert err < 1e-6, (case, blk, err)
    # the inertial terms matter here: the Jacobian without them is far off
    st = m.evaluate(x[:n], x[n:])
    old = -np.linalg.solve(st.M, st.C + st.D)
    assert np.abs(old - ref[n:, n:]).max() > 1e-3 * np.abs(ref[n:, n:]).max()


def test_inertial_node_wrenches_give_the_model_mass_and_coriolis_terms():
    """The value behind the analytic derivative: the generalised force ``-sum J_k^T w_k`` of
    the inertial node wrenches (``kinematics2``, without loads) and the kernel's ``M``
    against the model kernels' ``M a + C qdot`` and ``M`` (assembled from the body Jacobians,
    another code path), with spacer disks (lumped inertia)."""
    m = GVSModel(resolve_robot("crl-tdcr"), "ky=2,kz=2,ex=1", Loads(G))
    x = _state(m, 1)
    n = m.n
    a = np.random.default_rng(2).standard_normal(n)
    st = m.evaluate(x[:n], x[n:])
    R, r, J, Jd, Jdd, F, dF, Hx, Wa, M, Cv, Wb = m.system._inertial_arrays()
    g = m._grid
    inertial_wrench_terms(True, x[:n].copy(), x[n:].copy(), a, np.zeros(m.n_e), False, g.H, g.Phi1,
                          g.Phi2, g.xs1, g.xs2, R, r, J, Jd, Jdd, m._Wm, m._Msm, m.grav, m.pl_idx,
                          m.pl_wrench, m.pl_spatial, F, dF, Hx, Wa, M, Cv, Wb)
    ref = st.M @ a + st.C @ x[n:]
    T = -np.einsum("kin,ki->n", J, F)
    assert np.abs(T - ref).max() < 1e-12 * np.abs(ref).max()
    assert np.abs(M - st.M).max() < 1e-12 * np.abs(st.M).max()
