"""The system contract ``model.system``: f(t, x, u), its Jacobian, the SDC form and the statics,
checked against finite differences of f at an equilibrium (where the left-out dM/dq and dC/dq
terms vanish, so the Jacobian must be exact) and against each other's independent paths."""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.model.gvs import GVSModel
from tendoscope.model.robot import DiskTendon, RadialRouting, Robot, Tendon
from tendoscope.setups.paper import PAPER_ROD
from tendoscope.simulation.statics import solve_statics

L = PAPER_ROD.L
BASIS = "ky=2,kz=1,ex=0"


def _robots():
    X = tuple(L * (i + 1) / 5 for i in range(5))
    disk = DiskTendon(X, tuple((0.0, 0.8 * float(PAPER_ROD.r(x))) for x in X), mu=0.1,
                      base_offset=(0.0, 0.8 * float(PAPER_ROD.r(0.0))))
    cont = (Tendon(RadialRouting(90.0)), Tendon(RadialRouting(210.0)))
    return {"continuous": Robot(PAPER_ROD, cont), "mixed": Robot(PAPER_ROD, (disk, cont[1]))}


@pytest.mark.parametrize("kind", ["continuous", "mixed"])
def test_jacobian_is_exact_at_an_equilibrium(kind):
    m = GVSModel(_robots()[kind], BASIS)
    sys_ = m.system
    u = np.array([-3.0, -1.0])
    st = solve_statics(m, u)
    assert st.converged
    x = np.concatenate([st.q, np.zeros(m.n)])
    assert np.abs(sys_.dynamics(0.0, x, u)).max() < 1e-6 * np.abs(m.K @ st.q).max()
    Jm = sys_.jacobian(0.0, x, u)
    h = 1e-6
    fd = np.zeros_like(Jm)
    for i in range(2 * m.n):
        e = np.zeros(2 * m.n)
        e[i] = h
        fd[:, i] = (sys_.dynamics(0.0, x + e, u) - sys_.dynamics(0.0, x - e, u)) / (2 * h)
    assert np.abs(Jm - fd).max() <= 1e-5 * np.abs(fd).max()


@pytest.mark.parametrize("kind", ["continuous", "mixed"])
def test_sdc_reproduces_dynamics_and_statics(kind):
    m = GVSModel(_robots()[kind], BASIS)
    sys_ = m.system
    rng = np.random.default_rng(7)
    x = rng.normal(size=2 * m.n) * 0.3
    x[m.n - 1] *= 0.01
    u = np.array([-2.0, -0.5])
    s = sys_.sdc(x, u)
    np.testing.assert_allclose(s.A @ x + s.drift, sys_.dynamics(0.0, x, u), rtol=1e-9,
                               atol=1e-9 * np.abs(s.A @ x).max())
    np.testing.assert_allclose(s.C @ x + s.z, sys_.output(x), rtol=1e-12, atol=1e-15)
    # at rest, M qdd = -r(q): the statics residual is the dynamics' generalised force
    x0 = np.concatenate([x[:m.n], np.zeros(m.n)])
    r, _ = sys_.static_residual(x[:m.n], u)
    M = m.evaluate(x[:m.n], np.zeros(m.n), want_C=False).M
    np.testing.assert_allclose(M @ sys_.dynamics(0.0, x0, u)[m.n:], -r, rtol=1e-9,
                               atol=1e-9 * np.abs(r).max())


def test_bad_inputs_raise_input_error():
    sys_ = GVSModel(_robots()["continuous"], BASIS).system
    with pytest.raises(InputError, match="x"):
        sys_.dynamics(0.0, np.zeros(3), np.zeros(2))
    with pytest.raises(InputError, match="u_a"):
        sys_.sdc(np.zeros(sys_.n_x), np.zeros(5))


# --------------------------------------------------------------------------- with_material


def test_with_material_equals_a_rebuilt_model_and_leaves_the_original_alone():
    """Cheap re-parametrisation (shared discretisation) == a model built from scratch."""
    robot = _robots()["mixed"]
    m = GVSModel(robot, BASIS)
    K0, D0, M0 = m.K.copy(), m.D.copy(), m.Ms.copy()
    rng = np.random.default_rng(11)
    q, qd = rng.normal(size=m.n) * 0.3, rng.normal(size=m.n)
    s0 = m.evaluate(q, qd)
    u = np.array([-2.0, -1.0])
    for E, rho, eta, mu in ((3.1e6, 800.0, 2e3, 0.25), (0.7e6, 1500.0, 0.0, 0.0)):
        cheap = m.with_material(E=E, rho=rho, eta=eta, mu=mu)
        fresh = GVSModel(robot.with_material(E=E, rho=rho, eta=eta, mu=mu), BASIS)
        assert cheap.robot == fresh.robot and cheap is not m
        assert cheap.Phi is m.Phi and cheap._R is not m._R  # shared structure, own buffers
        sc, sf = cheap.evaluate(q, qd), fresh.evaluate(q, qd)
        for a in ("M", "C", "D", "K", "Ba", "Be", "y_a"):
            np.testing.assert_allclose(getattr(sc, a), getattr(sf, a), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(cheap.system.dynamics(0, np.r_[q, qd], u),
                                   fresh.system.dynamics(0, np.r_[q, qd], u), rtol=1e-10)
        assert cheap.mass == pytest.approx(fresh.mass, rel=1e-13)
    # the original is untouched (no shared mutation)
    np.testing.assert_array_equal(m.K, K0)
    np.testing.assert_array_equal(m.D, D0)
    np.testing.assert_array_equal(m.Ms, M0)
    np.testing.assert_allclose(m.evaluate(q, qd).Ba, s0.Ba, rtol=0, atol=0)
    with pytest.raises(InputError, match="rod.E"):
        m.with_material(E=-1.0)
    with pytest.raises(InputError, match="robot"):
        m.with_robot(robot.replace(tendons=robot.tendons[:1]))


def test_fused_kernels_agree_with_the_general_path():
    """The one remaining branch (fused kernels for pose-free tendons vs evaluate + solve)
    gives the same dynamics and SDC matrices on a continuous-tendon model."""
    from tendoscope.model.system import System

    m = GVSModel(_robots()["continuous"], BASIS)
    fused, general = m.system, System(m)
    general._fused = False
    rng = np.random.default_rng(5)
    x = rng.normal(size=2 * m.n) * 0.3
    u = np.array([-2.0, -0.7])
    assert fused._fused
    np.testing.assert_allclose(fused.dynamics(0, x, u), general.dynamics(0, x, u), rtol=1e-10,
                               atol=1e-10 * np.abs(general.dynamics(0, x, u)).max())
    a, b = fused.sdc(x, u), general.sdc(x, u)
    for k in ("A", "B", "C", "z"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=1e-10,
                                   atol=1e-10 * np.abs(getattr(b, k)).max())


def test_jacobian_carries_the_stiffness_of_a_tip_load():
    """Issue 19: with gravity and a 1 N tip load the Jacobian is exact at an equilibrium
    (central differences of the dynamics), and the load term matters there (without it the
    Jacobian is off by far more than the tolerance)."""
    from tendoscope.model.gvs import Loads, PointLoad

    robot = _robots()["continuous"]
    m = GVSModel(robot, BASIS, Loads((0.0, 0.0, -9.81), (PointLoad(robot.rod.L, (1.0, 0.0, 0.0)),)))
    sys_ = m.system
    u = np.array([-2.0, -0.5])
    st = solve_statics(m, u)
    assert st.converged
    x = np.concatenate([st.q, np.zeros(m.n)])
    Jm = sys_.jacobian(0.0, x, u)
    h = 1e-6
    fd = np.zeros_like(Jm)
    for i in range(2 * m.n):
        e = np.zeros(2 * m.n)
        e[i] = h
        fd[:, i] = (sys_.dynamics(0.0, x + e, u) - sys_.dynamics(0.0, x - e, u)) / (2 * h)
    assert np.abs(Jm - fd).max() <= 1e-5 * np.abs(fd).max()
    n = m.n
    M = m.evaluate(st.q, np.zeros(n), want_C=False).M
    without = Jm[n:, :n] - np.linalg.solve(M, sys_.load_jacobian(st.q))
    assert np.abs(without - fd[n:, :n]).max() > 1e-2 * np.abs(fd[n:, :n]).max()


def test_load_jacobian_matches_central_differences_of_the_external_forces():
    """The compiled load stiffness d(Be(q) u_e)/dq (gravity, spatial force and moment at
    the tip, a local-frame force mid-rod, unequal scales) against central differences of
    ``Be(q) u_e`` at a bent, twisted and stretched state; zero without loads."""
    import dataclasses

    from tendoscope.model.gvs import Loads, PointLoad
    from tendoscope.model.robot import SpacerDisks

    robot = _robots()["continuous"]
    L = robot.rod.L
    # spacer disks with mass: gravity pulls on them too (their share of the stiffness)
    robot = dataclasses.replace(robot, disks=SpacerDisks((0.4 * L, 0.8 * L), (0.02, 0.03), 1e-6, 1e-6, 0.02))
    loads = Loads((0.0, 0.0, -9.81), (PointLoad(L, (0.3, -0.7, 0.5), (0.01, 0.02, -0.015)),
                                      PointLoad(0.5 * L, (0.2, 0.4, -0.1), frame="local")))
    m = GVSModel(robot, "ky=2,kz=2,tx=0,ex=0", loads)
    rng = np.random.default_rng(3)
    q = 2.0 * rng.standard_normal(m.n)
    ue = np.array([1.7, 0.8, -1.3])
    Jl = m.system.load_jacobian(q, ue)
    h = 1e-6
    fd = np.empty((m.n, m.n))
    for i in range(m.n):
        e = np.zeros(m.n)
        e[i] = h
        fd[:, i] = (m.external(q + e) @ ue - m.external(q - e) @ ue) / (2 * h)
    assert np.abs(fd).max() > 1e-3
    np.testing.assert_allclose(Jl, fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    assert not np.any(m.system.load_jacobian(q, np.zeros(3)))
