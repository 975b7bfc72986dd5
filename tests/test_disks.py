"""Disk-guided tendons (paper Section V.A, eqs. 23-26), checked against things the
routing code does not compute itself: contact geometry rebuilt from the node poses,
finite differences of the chord length and of the contact points, the continuous-routing
model in the limit of many disks, straight-rod statics and the power balance."""

import numpy as np
import pytest

from tendoscope.model.disks import DiskRouting
from tendoscope.model.gvs import GVSModel
from tendoscope.model.robot import DiskTendon, LinearRouting, RadialRouting, Robot, Tendon
from tendoscope.setups.paper import PAPER_ROD
from tendoscope.simulation.statics import solve_statics

L = PAPER_ROD.L
FRAC = 0.9
BASIS = "ky=2,kz=1,ex=0"
RNG = np.random.default_rng(20240611)


def hole(X):
    """Hole offset used both by the disks and by the continuous routing: FRAC r(X) along +z."""
    return FRAC * float(PAPER_ROD.r(X))


def disk_tendon(nd, mu=0.0):
    X = tuple(L * (i + 1) / nd for i in range(nd))
    return DiskTendon(X, tuple((0.0, hole(x)) for x in X), mu=mu, base_offset=(0.0, hole(0.0)))


def disk_model(nd=10, mu=0.0, extra=()):
    return GVSModel(Robot(PAPER_ROD, (disk_tendon(nd, mu),) + tuple(extra)), BASIS)


def rand_q(n):
    q = RNG.normal(size=n) * 0.4
    q[-1] = RNG.normal() * 0.01  # stretch (dimensionless)
    return q


def state(m, q, T=1.0, k=0):
    J = m.jacobian(q)
    return m._disk_models[k].evaluate_full(m._R, m._r, J, T=T)


def contacts_from_pose(m, q, dt):
    """Contact points rebuilt from GVSModel.pose and the DiskTendon description."""
    R, r = m.pose(q)
    pts = [np.array([0.0, *dt.base_offset])]  # base: R = I, r = 0
    for X, (y, z) in zip(dt.X, dt.offsets, strict=True):
        i = m.node_index(X)
        pts.append(r[i] + R[i] @ np.array([0.0, y, z]))
    return np.array(pts)


# --------------------------------------------------------------------------- capstan


@pytest.mark.parametrize("mu", [0.0, 0.1, 0.3])
def test_capstan_ratio_and_forces_from_geometry(mu):
    m = disk_model(10, mu)
    dt = m.robot.tendons[0]
    q = rand_q(m.n)
    T = 3.0
    s = state(m, q, T)
    P = contacts_from_pose(m, q, dt)
    np.testing.assert_allclose(s.contacts, P, atol=1e-15)
    vL = P[:-2] - P[1:-1]
    vR = P[2:] - P[1:-1]
    vL /= np.linalg.norm(vL, axis=1)[:, None]
    vR /= np.linalg.norm(vR, axis=1)[:, None]
    phi = np.arccos(np.clip(-np.sum(vL * vR, axis=1), -1.0, 1.0))
    assert np.all(phi > 1e-3)  # genuinely bent: every disk wraps
    np.testing.assert_allclose(s.phi, phi, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(s.tension[1:] / s.tension[:-1], np.exp(-mu * phi), rtol=1e-9)
    assert s.tension[0] == T
    # eq. 24 with vectors pointing away from the disk; anchor disk only T_last v_L
    f = np.empty((10, 3))
    f[:-1] = s.tension[:-1, None] * vL + s.tension[1:, None] * vR
    vl_last = (P[-2] - P[-1]) / np.linalg.norm(P[-2] - P[-1])
    f[-1] = s.tension[-1] * vl_last
    np.testing.assert_allclose(s.force, f, rtol=1e-12, atol=1e-12 * T)
    # compiled evaluate == numpy evaluate_full
    Ba, ya = m.tendons(q)
    np.testing.assert_allclose(Ba[:, 0], s.Ba, rtol=1e-12, atol=1e-15)
    assert abs(ya[0] - s.y_a) < 1e-15


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_Ba_is_virtual_work_of_disk_forces(mu):
    """-Ba . dq = sum_i f_i . dp_i (unit tension), with dp_i/dq by finite differences of
    the contact points: checks R^T, the hole lever arm and J^T of eqs. 25-26 at once."""
    m = disk_model(10, mu)
    dt = m.robot.tendons[0]
    q = rand_q(m.n)
    s = state(m, q, 1.0)
    h = 1e-6
    g = np.zeros(m.n)
    for j in range(m.n):
        e = np.zeros(m.n)
        e[j] = h
        dP = (contacts_from_pose(m, q + e, dt) - contacts_from_pose(m, q - e, dt))[1:] / (2 * h)
        g[j] = np.sum(s.force * dP)
    np.testing.assert_allclose(s.Ba, -g, rtol=1e-6, atol=1e-8 * np.abs(g).max())


# --------------------------------------------------------------------------- mu = 0


def test_mu0_length_gradient_equals_Ba():
    m = disk_model(10, 0.0)
    for _ in range(3):
        q = rand_q(m.n)
        Ba, _ = m.tendons(q)
        h = 1e-6
        g = np.array([(m.tendons(q + h * e)[1][0] - m.tendons(q - h * e)[1][0]) / (2 * h)
                      for e in np.eye(m.n)])
        np.testing.assert_allclose(g, Ba[:, 0], rtol=1e-6, atol=1e-6 * np.abs(Ba).max())


def test_mu0_converges_to_continuous_routing():
    """Same rod, same grid and same q for both: column 0 continuous, column 1 disks."""
    cont = Tendon(RadialRouting(90.0, FRAC))
    q = np.array([-0.8, 0.2, -0.1, 0.3, 0.1, 0.01])
    eB, ey = [], []
    for nd in (5, 10, 20, 40, 80):
        m = GVSModel(Robot(PAPER_ROD, (cont, disk_tendon(nd))), BASIS)
        assert np.allclose(m.robot.tendons[1].offsets[-1][1], hole(L))
        Ba, ya = m.tendons(q)
        eB.append(np.linalg.norm(Ba[:, 1] - Ba[:, 0]) / np.linalg.norm(Ba[:, 0]))
        ey.append(abs(ya[1] - ya[0]) / abs(ya[0]))
    eB, ey = np.array(eB), np.array(ey)
    print("rel. error Ba", eB, "y_a", ey)
    assert np.all(np.diff(eB) < 0) and np.all(np.diff(ey) < 0)
    assert eB[-1] < 1e-3 and ey[-1] < 1e-2
    # chords: second order in the disk spacing
    assert np.all(eB[:-1] / eB[1:] > 3.5) and np.all(ey[:-1] / ey[1:] > 3.5)


# --------------------------------------------------------------------------- statics


def test_straight_rod_wrench():
    """q = 0: no length change; with a constant hole offset the tendon is straight, the
    intermediate disks carry nothing and the anchor carries -T along x plus the moment
    d x f -- exactly what the continuous routing gives at q = 0."""
    z = 0.0025  # inside the tip radius 3 mm, as the continuous routing requires
    X = tuple(L * (i + 1) / 10 for i in range(10))
    for mu in (0.0, 0.1):
        dt = DiskTendon(X, tuple((0.0, z) for _ in X), mu=mu)
        cont = Tendon(LinearRouting(0.0, z, 0.0, z))
        m = GVSModel(Robot(PAPER_ROD, (cont, dt)), BASIS)
        q0 = np.zeros(m.n)
        T = 2.5
        s = state(m, q0, T, 0)
        assert s.y_a == 0.0 and np.all(s.phi == 0.0)
        np.testing.assert_allclose(s.tension, T)
        np.testing.assert_allclose(s.force[:-1], 0.0, atol=1e-15)
        np.testing.assert_allclose(s.force[-1], [-T, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(s.wrench[-1], [0.0, -z * T, 0.0, -T, 0.0, 0.0], atol=1e-15)
        Ba, ya = m.tendons(q0)
        assert ya[1] == 0.0
        np.testing.assert_allclose(Ba[:, 1], Ba[:, 0], rtol=1e-12, atol=1e-15)
    # tapered holes, q = 0: y_a = 0 and the disks' net force is -T e_0 (compression
    # along the first chord; the forces telescope when mu = 0)
    m = disk_model(10, 0.0)
    s = state(m, np.zeros(m.n), 2.5)
    assert s.y_a == 0.0
    np.testing.assert_allclose(s.force.sum(axis=0), -2.5 * s.e[0], atol=1e-14)
    assert s.e[0][0] > 0.999


def test_friction_reduces_tip_deflection():
    T = 2.0
    tips = {}
    for mu in (0.0, 0.1):
        m = disk_model(10, mu)
        res = solve_statics(m, [-T])
        assert res.converged
        r_tip, _ = m.tip(res.q)
        tips[mu] = r_tip
        Ba, ya = m.tendons(res.q)
        assert ya[0] < 0  # reeled in
        f = m.elastic_force(res.q)   # K(q) q (the rod's own law)
        np.testing.assert_allclose(f, Ba[:, 0] * -T, atol=1e-8 * np.abs(f).max())
    print("tip mu=0", tips[0.0], "mu=0.1", tips[0.1])
    assert tips[0.0][2] > 0.02  # bends toward the tendon (+z) by a few cm
    assert 0 < tips[0.1][2] < tips[0.0][2]
    d0 = np.linalg.norm(tips[0.0] - [L, 0, 0])
    d1 = np.linalg.norm(tips[0.1] - [L, 0, 0])
    assert d1 < 0.99 * d0


# --------------------------------------------------------------------------- power


def power_terms(m, q, qdot, T, h=1e-6):
    """(actuator power T (-dy_a/dt), power into the rod (Ba u_a)^T qdot, friction power
    sum (T_{i-1} - T_i) w_i, sliding speeds w_i) with rates by central differences."""
    s = state(m, q, T)
    sp, sm = state(m, q + h * qdot, T), state(m, q - h * qdot, T)
    # L_i = tendon length from disk i to the anchor, i = 0..nd-1 (0: base hole)
    Li = lambda st: np.cumsum(st.chord[::-1])[::-1]  # noqa: E731
    w = -(Li(sp) - Li(sm)) / (2 * h)
    P_act = T * w[0]
    P_rod = float((s.Ba * -T) @ qdot)
    P_fric = float(np.sum((s.tension[:-1] - s.tension[1:]) * w[1:]))
    return P_act, P_rod, P_fric, w


@pytest.mark.parametrize("mu", [0.0, 0.1, 0.3])
def test_power_balance_identity(mu):
    """T (-dy_a/dt) - (Ba u_a)^T qdot = sum_i (T_{i-1} - T_i) w_i for any q, qdot."""
    m = disk_model(10, mu)
    T = 2.0
    for _ in range(3):
        q, qd = rand_q(m.n), rand_q(m.n)
        Pa, Pr, Pf, _ = power_terms(m, q, qd, T)
        assert abs(Pa - Pr - Pf) < 1e-7 * max(abs(Pa), abs(Pr))
        if mu == 0.0:
            assert abs(Pf) == 0.0 and abs(Pa - Pr) < 1e-7 * abs(Pa)


def test_power_friction_dissipates_when_reeling_in():
    T = 2.0
    for mu in (0.1, 0.3):
        m = disk_model(10, mu)
        q = solve_statics(m, [-T]).q
        Pa, Pr, Pf, w = power_terms(m, q, q, T)  # load further: deformation grows
        assert np.all(w > 0)  # the tendon slides toward the actuator at every disk
        print(f"mu={mu}: P_act={Pa:.5g} W, P_rod={Pr:.5g} W, P_fric={Pf:.5g} W")
        assert Pa > Pr > 0 and Pf > 0
        assert abs(Pa - Pr - Pf) < 1e-7 * Pa
        # unloading: the same capstan law then gives negative 'dissipation'
        Pa, Pr, Pf, w = power_terms(m, q, -q, T)
        assert np.all(w < 0) and Pf < 0


# --------------------------------------------------------------------------- misc


def test_rest_length_and_validation():
    m = disk_model(10, 0.0)
    dm = m._disk_models[0]
    dt = m.robot.tendons[0]
    P = np.array([[0.0, *dt.base_offset]] + [[X, y, z] for X, (y, z) in zip(dt.X, dt.offsets, strict=True)])
    assert dm.rest_length == pytest.approx(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)), rel=1e-15)
    assert dm.length(*m.pose(np.zeros(m.n))) == pytest.approx(dm.rest_length, rel=1e-15)
    from tendoscope.errors import InputError

    with pytest.raises(InputError):
        DiskRouting(dt, np.linspace(0, L, 7), PAPER_ROD)  # disks are not nodes
    # a single disk (no intermediate disk, no wrap): pure chord from the base hole
    one = DiskTendon((L,), ((0.0, 0.005),), mu=0.5)
    m1 = GVSModel(Robot(PAPER_ROD, (one,)), BASIS)
    s = state(m1, rand_q(m1.n))
    assert s.phi.shape == (0,) and s.tension.shape == (1,)
