"""The exact Jacobian of the base wrench (``BaseWrench.H``, ``model._inertial_wrench_kernels``)
against what it does not compute itself: Richardson-extrapolated central differences of the
NumPy balance ``h`` (``BaseWrench.wrench``, through the model's own forward dynamics), the
second time derivative of the body Jacobian against central differences of ``Jdot`` along a
motion, the Maurer-Cartan identity ``d(J qdot)/dq = Jdot + ad(eta) J`` against differences,
and the tangent operator's second coefficients against differences of the first.

Tolerances: ``H`` within 1e-7 of each block's largest entry (q and qdot columns); leaving out
the damping's ``(dD/dq) qdot`` term alone costs about 1e-3, the accelerations' ``qdd`` in the
kinematics about 1e-2 to 1."""

import numpy as np
import pytest

from tendoscope.model._inertial_wrench_kernels import kinematics2, tangent_coeffs2
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.lie import SERIES_THRESHOLD, ad_apply, tangent_coeffs
from tendoscope.model.measurement_wrench import BaseWrench
from tendoscope.setups import preset, resolve_robot


def _fd(f, x, h):
    """Central differences, relative steps ``h`` (2n,) times ``max(1, |x|)``."""
    d = h * np.maximum(1.0, np.abs(x))
    return np.array([(f(x + di * e) - f(x - di * e)) / (2 * di) for di, e in zip(d, np.eye(len(x)), strict=True)]).T


def _richardson(f, x, h):
    return (4.0 * _fd(f, x, h) - _fd(f, x, 2 * h)) / 3.0


def _state(m, seed, scale):
    rng = np.random.default_rng(seed)
    return np.r_[rng.normal(size=m.n) * scale, rng.normal(size=m.n) * scale]


def test_tangent_second_coefficients():
    f, g, hc = np.empty(4), np.empty(4), np.empty(4)
    fp, gp, fm, gm = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    tangent_coeffs2(0.0, f, g, hc)
    assert np.all(np.isfinite(hc))
    for t in (0.3, 1.2, SERIES_THRESHOLD - 1e-9, SERIES_THRESHOLD, 2.7, 4.5):
        tangent_coeffs2(t, f, g, hc)
        e = 1e-5
        tangent_coeffs(t + e, fp, gp)
        tangent_coeffs(t - e, fm, gm)
        np.testing.assert_allclose(hc, (gp - gm) / (2 * e) / t, rtol=1e-7, atol=1e-12)


def test_second_time_derivative_of_the_jacobian():
    m = GVSModel(preset("paper-3tendon"), "ky=3,kz=2,tx=1,ex=1,sy=1")
    rng = np.random.default_rng(1)
    n, N, g = m.n, m.N, m._grid
    q, qd, qdd = 2.0 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    R, r = np.zeros((N, 3, 3)), np.zeros((N, 3))
    J, Jd, Jdd = np.zeros((N, 6, n)), np.zeros((N, 6, n)), np.zeros((N, 6, n))
    kinematics2(q, qd, qdd, g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, R, r, J, Jd, Jdd)
    J0, Jd0 = m.jacobian(q, qd)
    np.testing.assert_allclose(J, J0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(Jd, Jd0, rtol=0, atol=1e-14)

    def jdot(t):     # along q(t) = q + t qd + t^2/2 qdd
        return m.jacobian(q + t * qd + 0.5 * t * t * qdd, qd + t * qdd)[1]

    e = 1e-3
    ref = (4 * (jdot(e) - jdot(-e)) / (2 * e) - (jdot(2 * e) - jdot(-2 * e)) / (4 * e)) / 3
    assert np.abs(ref).max() > 0.1
    np.testing.assert_allclose(Jdd, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    # the identity d(J qd)/dq = Jd + ad(eta) J that the kernel's derivatives rest on
    eta = J @ qd
    mc = Jd.copy()
    Y = np.empty((6, n))
    for k in range(N):
        ad_apply(eta[k], J[k], Y)
        mc[k] += Y
    fd = np.stack([(m.jacobian(q + 1e-5 * ei) @ qd - m.jacobian(q - 1e-5 * ei) @ qd) / 2e-5
                   for ei in np.eye(n)], axis=-1)
    np.testing.assert_allclose(mc, fd, rtol=0, atol=1e-8 * np.abs(fd).max())


def _paper():
    rob = preset("paper-3tendon")
    L = rob.rod.L
    return rob, "ky=4,kz=4,ex=2", (0.0, 0.0, -9.81), (PointLoad(L, (0.1, 0.2, -0.1), (0.01, 0.0, -0.02)),
                                                       PointLoad(0.5 * L, (0.05, -0.1, 0.0), frame="local")), \
        [-0.5, -0.2, 0.0]


def _crl():
    rob = resolve_robot("crl-tdcr")
    L = rob.rod.L
    return rob, "ky=2,kz=2,ex=1", (9.81, 0.0, 0.0), (PointLoad(L, (0.2, -0.1, 0.3), (0.0, 0.01, 0.0)),), \
        [-1.0, -0.5, 0.0, -2.0]


@pytest.mark.parametrize("setup", [_paper, _crl], ids=["paper-3tendon", "crl-tdcr"])
@pytest.mark.parametrize("tip_load", [False, True], ids=["gravity", "gravity+loads"])
@pytest.mark.parametrize("inertia", [True, False], ids=["inertial", "quasi-static"])
def test_base_wrench_jacobian_is_exact(setup, tip_load, inertia):
    """Incompressible law with a 13-DoF basis (paper-3tendon, continuous tendons), linear law
    with spacer disks and disk-guided tendons (crl-tdcr); spatial and local-frame loads."""
    rob, spec, grav, points, ua = setup()
    m = GVSModel(rob, spec, Loads(gravity=grav, points=points if tip_load else ()))
    bw = BaseWrench(m, sign=-1, feedthrough=0.5, inertia=inertia)
    bw.set_input(ua)
    x = _state(m, 0, 0.5 if m.n > 10 else 0.3)
    H = bw.H(x)
    n = m.n
    # steps: 3e-5 along q; 0.1 along qdot, where h is a quadratic (differences exact but for
    # rounding, which the stiff modes' forward dynamics amplify at small steps)
    ref = _richardson(bw.h, x, np.r_[np.full(n, 3e-5), np.full(n, 0.1)])
    for blk in (slice(0, n), slice(n, 2 * n)):
        scale = np.abs(ref[:, blk]).max()
        if not inertia and blk.start == n:
            assert scale == 0.0 and np.all(H[:, blk] == 0.0)
            continue
        assert scale > 1e-3
        np.testing.assert_allclose(H[:, blk], ref[:, blk], rtol=0, atol=1e-7 * scale)


@pytest.mark.parametrize("kappa", [0.0, 2.5], ids=["straight", "bent"])
def test_static_base_wrench_of_a_disk_laden_rod_is_its_weight(kappa):
    """The quasi-static base wrench of crl-tdcr (8 spacer disks, 62 % of its mass) under a
    gravity across the rest axis, straight and bent to a constant curvature ``kappa``
    [1/m] about +y: the force is the whole weight (rod, fine quadrature of rho pi r^2, plus
    the disks' masses) and the moment about the base the weight at the closed-form centre
    of mass of the circular arc ``r(X) = [sin(kX)/k, 0, -(1 - cos(kX))/k]`` (a positive
    bending strain about +y turns the tangent toward -z), rod and disks. The balance's mass
    matrix is the model's (the dynamics'), disks included."""
    rob = resolve_robot("crl-tdcr")
    g = np.array([0.0, 3.0, -9.0])
    m = GVSModel(rob, "ky=1,kz=1", Loads(gravity=tuple(g)))
    L = rob.rod.L
    X = np.linspace(0.0, L, 40001)
    mu = rob.rod.rho * np.pi * np.asarray(rob.rod.r(X), dtype=float) ** 2      # [kg/m]

    def arc(s):
        s = np.asarray(s, dtype=float)
        if kappa == 0.0:
            return np.stack([s, 0 * s, 0 * s], axis=-1)
        return np.stack([np.sin(kappa * s) / kappa, 0 * s, -(1 - np.cos(kappa * s)) / kappa], axis=-1)

    def trap(y):
        return np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(X)[:, None], axis=0)

    md = np.asarray(rob.disks.mass, dtype=float)
    Xd = np.asarray(rob.disks.X, dtype=float)
    md = md[Xd > 0]                               # a disk at X = 0 would be the clamped base
    Xd = Xd[Xd > 0]
    assert md.sum() > 0.5 * (md.sum() + trap(mu[:, None])[0])
    mass = trap(mu[:, None])[0] + md.sum()
    first = trap(mu[:, None] * arc(X)) + md @ arc(Xd)                          # [kg m]
    # the model's bending mode is constant along the rod (ky=1); set it to kappa
    q = np.zeros(m.n)
    q[0] = kappa / float(m.Phi[len(m.Phi) // 2, 1, 0]) if kappa else 0.0
    np.testing.assert_allclose(m.tip(q)[0], arc(L), atol=1e-9)     # the model's shape is the arc
    w = BaseWrench(m, inertia=False).wrench(np.r_[q, np.zeros(m.n)], np.zeros(m.n_a))
    np.testing.assert_allclose(w[:3], mass * g, rtol=1e-8)
    np.testing.assert_allclose(w[3:], np.cross(first, g), rtol=1e-6, atol=1e-9)
    bw = BaseWrench(m)
    x = _state(m, 2, 0.3)
    bw.H(x)
    M = m.system._inertial_arrays()[9]
    np.testing.assert_allclose(M, m.evaluate(x[:m.n], x[m.n:]).M, rtol=1e-12, atol=1e-14 * np.abs(M).max())
