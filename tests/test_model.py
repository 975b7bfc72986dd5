"""Model checks against results the model does not compute itself: finite differences,
an independent ODE integration of the kinematics, direct path-length quadrature,
Euler-Bernoulli beam theory and the cantilever frequency formula."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from tendoscope.model.basis import StrainBasis
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import RadialRouting, Robot, Rod, Taper, Tendon
from tendoscope.setups import preset
from tendoscope.setups.paper import PAPER_ROD
from tendoscope.simulation.statics import residual, residual_jacobian, solve_statics

RNG = np.random.default_rng(1234)


def hat(x):
    return np.array([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]])


@pytest.fixture(scope="module")
def m3():
    return GVSModel(preset("paper-3tendon"), "tx=1,ky=2,kz=2,ex=1,sy=0,sz=1",
                    Loads(gravity=(0.0, 0.0, -9.81), points=(PointLoad(0.1, (0.2, -0.1, 0.3), (0.01, 0, 0)),)))


def rand_q(m, scale=0.4):
    return RNG.normal(size=m.n) * scale * np.where(np.array(m.basis.units()) == "rad", 1.0, 0.05)


@pytest.mark.parametrize("extra", [0, 40])
def test_kinematics_match_independent_ode(m3, extra):
    """Magnus recursion vs scipy integration of g' = g xi^ with the same strain field;
    4th-order: refining the grid from ~13 to ~53 intervals shrinks the error ~100x+."""
    q = rand_q(m3)
    mm = m3 if extra == 0 else GVSModel(m3.robot, m3.basis, m3.loads,
                                         extra_points=np.linspace(0, m3.L, extra + 1))
    R, r = mm.pose(q)
    tol = 1e-5 if extra == 0 else 1e-8

    def f(X, y):
        Rm = y[:9].reshape(3, 3)
        xi = m3.strain(q, [X])[0]
        return np.concatenate([(Rm @ hat(xi[:3])).ravel(), Rm @ xi[3:]])

    sol = solve_ivp(f, (0, m3.L), np.concatenate([np.eye(3).ravel(), np.zeros(3)]),
                    t_eval=mm.X, rtol=1e-12, atol=1e-14)
    assert np.max(abs(sol.y[9:].T - r)) < tol * m3.L
    assert np.max(abs(sol.y[:9].T.reshape(-1, 3, 3) - R)) < 10 * tol


def test_straight_rod_is_exact():
    m = GVSModel(preset("paper-1tendon"), "ky=2,ex=1")
    R, r = m.pose(np.zeros(m.n))
    assert np.allclose(r[:, 0], m.X, atol=1e-15) and np.allclose(r[:, 1:], 0)
    Ba, ya = m.tendons(np.zeros(m.n))
    assert abs(ya[0]) < 1e-16


def test_jacobian_finite_differences(m3):
    """dr/dq_i = R J_v e_i, dR/dq_i = R [J_w e_i]^ at every node."""
    q = rand_q(m3)
    J = m3.jacobian(q)
    R, r = m3.pose(q)
    h = 1e-6
    for i in range(m3.n):
        e = np.zeros(m3.n)
        e[i] = h
        Rp, rp = m3.pose(q + e)
        Rm, rm = m3.pose(q - e)
        dr = (rp - rm) / (2 * h)
        dR = (Rp - Rm) / (2 * h)
        assert np.allclose(dr, np.einsum("kij,kj->ki", R, J[:, 3:, i]), atol=1e-7)
        pred = np.einsum("kij,kjl->kil", R, np.array([hat(w) for w in J[:, :3, i]]))
        assert np.allclose(dR, pred, atol=1e-6)


def test_jdot_finite_differences(m3):
    q, qd = rand_q(m3), rand_q(m3)
    _, Jd = m3.jacobian(q, qd)
    h = 1e-6
    Jp = m3.jacobian(q + h * qd)
    Jm = m3.jacobian(q - h * qd)
    assert np.allclose(Jd, (Jp - Jm) / (2 * h), atol=1e-7 * max(1, abs(Jd).max()))


def test_jdot_smooth_at_zero_strain_rotation():
    """Straight rod: the tangent series must give the exact first derivative."""
    m = GVSModel(preset("paper-1tendon"), "ky=1,kz=1,tx=0")
    q = np.zeros(m.n)
    qd = RNG.normal(size=m.n)
    _, Jd = m.jacobian(q, qd)
    h = 1e-5
    num = (m.jacobian(q + h * qd) - m.jacobian(q - h * qd)) / (2 * h)
    assert np.allclose(Jd, num, atol=1e-8)


def test_tendon_length_gradient_is_Ba(m3):
    q = rand_q(m3)
    Ba, _ = m3.tendons(q)
    h = 1e-6
    G = np.zeros_like(Ba)
    for i in range(m3.n):
        e = np.zeros(m3.n)
        e[i] = h
        G[i] = (m3.tendons(q + e)[1] - m3.tendons(q - e)[1]) / (2 * h)
    assert np.allclose(G, Ba, rtol=1e-6, atol=1e-10)


def test_tendon_length_equals_geometric_path_length():
    """y_a vs the polyline length of the deformed tendon path r(X) + R(X) d(X) sampled
    densely, and vs eqs. 12-13 with the corrected '+ d'' sign."""
    robot = preset("paper-3tendon")
    basis = "ky=2,kz=1,ex=1"
    Xf = np.linspace(0, 0.25, 4001)
    m = GVSModel(robot, basis, n_gauss=24)
    mf = GVSModel(robot, basis, n_gauss=24, extra_points=Xf)
    q = np.array([0.8, -0.3, 0.2, 0.5, 0.3, 0.02, -0.01])
    Ba, ya = m.tendons(q)
    R, r = mf.pose(q)
    for k, t in enumerate(robot.tendons):
        y, z, _, _ = t.offset(mf.X, robot.rod)
        path = r + np.einsum("kij,kj->ki", R, np.stack([0 * y, y, z], 1))
        rest = np.stack([mf.X, y, z], 1)
        geo = np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) - np.sum(
            np.linalg.norm(np.diff(rest, axis=0), axis=1))
        assert abs(geo - ya[k]) < 2e-7, (k, geo, ya[k])
    # eqs. 12-13: y_a = Ba^T q + int (Phi_a - Phi_a*)^T (xi* + [0; d']) dX  (note + d')
    z = np.zeros(3)
    for k, t in enumerate(robot.tendons):
        y_, z_, dy, dz = t.offset(m.X, robot.rod)
        xi = m.strain(q, m.X)
        tot = 0.0
        for i in range(m.N):
            d = np.array([0, y_[i], z_[i]])
            dd = np.array([0, dy[i], dz[i]])
            p = xi[i, 3:] + np.cross(xi[i, :3], d) + dd
            tt = p / np.linalg.norm(p)
            p0 = np.array([1.0, 0, 0]) + dd
            t0 = p0 / np.linalg.norm(p0)
            dPa = np.concatenate([np.cross(d, tt) - np.cross(d, t0), tt - t0])
            tot += m.W_t[i, k] * dPa @ np.concatenate([z, [1.0, 0, 0] + dd])
        assert abs(Ba[:, k] @ q + tot - ya[k]) < 1e-14


def test_mass_matrix_spd_and_coriolis_from_lagrangian(m3):
    q, qd = rand_q(m3), rand_q(m3) * 3
    s = m3.evaluate(q, qd)
    assert np.allclose(s.M, s.M.T, atol=1e-15)
    assert np.linalg.eigvalsh(s.M).min() > 0
    h = 1e-6
    Mp = m3.evaluate(q + h * qd, qd).M
    Mm = m3.evaluate(q - h * qd, qd).M
    Mdot = (Mp - Mm) / (2 * h)
    dT = np.zeros(m3.n)
    for i in range(m3.n):
        e = np.zeros(m3.n)
        e[i] = h
        dT[i] = 0.5 * qd @ (m3.evaluate(q + e, qd).M - m3.evaluate(q - e, qd).M) @ qd / (2 * h)
    cor = Mdot @ qd - dT  # Coriolis/centrifugal terms of the Lagrangian
    assert np.allclose(s.C @ qd, cor, rtol=1e-6, atol=1e-9 * abs(cor).max())
    S = Mdot - 2 * s.C
    assert np.allclose(S, -S.T, atol=1e-6 * abs(s.C).max())


def uniform_robot(r=0.002, L=0.25, E=2e6, tendon_offset=None, eta=0.0):
    rod = Rod(L=L, radius=Taper(r, r), E=E, nu=0.5, rho=1000.0, eta=eta)
    tendons = ()
    if tendon_offset is not None:
        tendons = (Tendon(RadialRouting(90.0, tendon_offset / r)),)
    return Robot(rod, tendons)


def test_euler_bernoulli_tip_load_and_gravity():
    r, L, E = 0.002, 0.25, 2e6
    I = np.pi * r**4 / 4
    P = 1e-5  # N, small deflection
    rob = uniform_robot(r, L, E)
    m = GVSModel(rob, "ky=3", Loads(points=(PointLoad(L, (0.0, 0.0, P)),)))
    res = solve_statics(m, np.zeros(0))
    tipz = m.tip(res.q)[0][2]
    assert res.converged
    assert tipz == pytest.approx(P * L**3 / (3 * E * I), rel=2e-3)
    g = 1e-3
    w = 1000.0 * np.pi * r**2 * g
    m = GVSModel(rob, "ky=4", Loads(gravity=(0.0, 0.0, -g)))
    res = solve_statics(m, np.zeros(0))
    assert m.tip(res.q)[0][2] == pytest.approx(-w * L**4 / (8 * E * I), rel=2e-3)


def test_first_natural_frequency_cantilever():
    r, L, E = 0.001, 0.25, 2e6
    m = GVSModel(uniform_robot(r, L, E), "ky=5", n_gauss=12)
    M = m.evaluate(np.zeros(m.n), np.zeros(m.n)).M
    w2 = eigh(m.K, M, eigvals_only=True)
    A, I = np.pi * r**2, np.pi * r**4 / 4
    w1 = 1.8751040687**2 * np.sqrt(E * I / (1000.0 * A * L**4))
    assert np.sqrt(w2[0]) == pytest.approx(w1, rel=2e-3)


def test_straight_tendon_constant_curvature():
    r, d, T = 0.004, 0.003, 1e-3
    E = 2e6
    m = GVSModel(uniform_robot(r, 0.25, E, tendon_offset=d), "ky=3,ex=0")
    res = solve_statics(m, [-T])
    I = np.pi * r**4 / 4
    kappa = m.strain(res.q, np.linspace(0, 0.25, 11))[:, 1]
    # pulling the tendon at +z bends toward +z: negative k_y
    assert np.allclose(kappa, -T * d / (E * I), rtol=2e-3)


def test_statics_jacobian_is_exact(m3):
    q = rand_q(m3, 0.3)
    u = np.array([-2.0, -0.5, -1.0])
    Jr = residual_jacobian(m3, q, u)
    h = 1e-6
    num = np.zeros_like(Jr)
    for i in range(m3.n):
        e = np.zeros(m3.n)
        e[i] = h
        num[:, i] = (residual(m3, q + e, u)[0] - residual(m3, q - e, u)[0]) / (2 * h)
    assert np.allclose(Jr, num, rtol=1e-5, atol=1e-7 * abs(num).max())


def test_large_deflection_statics_converges():
    m = GVSModel(preset("paper-1tendon"), "ky=3,ex=1", Loads(gravity=(0, 0, -9.81)))
    res = solve_statics(m, [-40.0])
    assert res.converged
    tip = m.tip(res.q)[0]
    assert tip[0] < 0.1 and tip[2] > 0.05  # curled up strongly toward +z


def test_convergence_with_basis_degree():
    """Tip under gravity plus a tendon load moves < 0.1 % of L between the two highest degrees."""
    rob = preset("paper-1tendon")
    tips = []
    for d in (5, 6, 7):  # the taper (r^4 falls 300x) needs high degrees near the tip
        m = GVSModel(rob, f"ky={d},ex={d}", Loads(gravity=(0, 0, -9.81)), n_gauss=20)
        res = solve_statics(m, [-3.0])
        assert res.converged
        tips.append(m.tip(res.q)[0])
    assert np.linalg.norm(tips[2] - tips[1]) < 1e-3 * rob.rod.L
    assert np.linalg.norm(tips[2] - tips[1]) < np.linalg.norm(tips[1] - tips[0])


def test_other_basis_family_same_span():
    """Chebyshev and Legendre of the same degree span the same space: same statics."""
    rob = preset("paper-1tendon")
    tips = []
    for spec in ("ky=3,ex=1", "chebyshev:ky=3,ex=1", "monomial:ky=3,ex=1"):
        m = GVSModel(rob, spec, Loads(gravity=(0, 0, -9.81)))
        tips.append(m.tip(solve_statics(m, [-2.0]).q)[0])
    assert np.allclose(tips[0], tips[1], atol=1e-10) and np.allclose(tips[0], tips[2], atol=1e-9)


def test_basis_parse_errors():
    from tendoscope.errors import InputError

    for bad in ("kq=1", "", "ky=-1", "ky=x", "ky=1,ky=2"):
        with pytest.raises(InputError):
            StrainBasis.parse(bad)
    assert StrainBasis.parse("ky=4,ex=4").ndof == 10


def test_paper_rod_preset_values():
    assert PAPER_ROD.L == 0.25 and PAPER_ROD.E == 2e6 and PAPER_ROD.rho == 1121.0
    rob = preset("paper-3tendon")
    y, z, _, _ = rob.tendons[1].offset(np.array([0.0]), rob.rod)
    assert y[0] == pytest.approx(-0.0125 * np.cos(np.pi / 6)) and z[0] == pytest.approx(-0.0125 * 0.5)


def test_basis_polynomials_against_numpy():
    from numpy.polynomial import chebyshev, legendre

    s = np.linspace(0, 1, 7)
    b = StrainBasis.parse("ky=5")
    P = b.evaluate(s * 0.25, 0.25)[:, 1, :] * 0.25  # undo the 1/L scaling of angular rows
    for n in range(6):
        assert np.allclose(P[:, n], legendre.legval(2 * s - 1, np.eye(6)[n]), atol=1e-14)
    P = StrainBasis.parse("chebyshev:ex=4").evaluate(s * 0.25, 0.25)[:, 3, :]
    for n in range(5):
        assert np.allclose(P[:, n], chebyshev.chebval(2 * s - 1, np.eye(5)[n]), atol=1e-14)


def test_evaluate_checks_the_state_values_on_its_fast_path():
    """``evaluate`` leaves the value checks of ``q``, ``qdot`` to its compiled kernel (finite,
    ``|x| <= MAX_STATE``): a NaN, an inf or a value past the bound in either is still the
    one-line error naming the entry, and the packed kernel gives what the separate kernels
    give (kinematics, assembly, tendons), to round-off (the compiler fuses differently)."""
    from tendoscope import limits
    from tendoscope.errors import InputError
    from tendoscope.model import _kernels as kern

    m = GVSModel(preset("paper-3tendon"), "ky=2,kz=1,ex=1", Loads(gravity=(0.0, 0.0, -9.81)))
    rng = np.random.default_rng(3)
    q, qd = 0.2 * rng.standard_normal(m.n), rng.standard_normal(m.n)
    for which, i, bad, msg in ((0, 2, np.nan, r"^q: .*finite"), (1, 1, np.inf, r"^qdot: .*finite"),
                               (1, 4, 2 * limits.MAX_STATE, r"^qdot\[4\]: .*MAX|^qdot\[4\]"),
                               (0, 0, -2 * limits.MAX_STATE, r"^q\[0\]")):
        x = [q.copy(), qd.copy()]
        x[which][i] = bad
        with pytest.raises(InputError, match=msg):
            m.evaluate(*x)
    s = m.evaluate(q, qd)
    ka = m._kernel_args
    R, r, J, Jd = (np.empty_like(x) for x in (ka.R, ka.r, ka.J, ka.Jd))
    kern.kinematics(q, qd, ka.H, ka.Phi1, ka.Phi2, ka.xs1, ka.xs2, R, r, J, Jd, True, True)
    M, C, Fg = np.empty((m.n, m.n)), np.empty((m.n, m.n)), np.empty(m.n)
    kern.assemble_dynamics(qd, ka.W, ka.Ms, R, J, Jd, ka.grav, M, C, Fg)
    Ba, ya = np.empty((m.n, m.n_a)), np.empty(m.n_a)
    kern.tendon_terms(q, ka.W_t, ka.Phi_n, ka.xsn, ka.td, ka.tdd, ka.l0, Ba, ya)
    for a, b in ((s.M, M), (s.C, C), (s.Be[:, 0], Fg), (s.Ba, Ba), (s.y_a, ya), (m._J, J), (m._r, r)):
        assert np.abs(a - b).max() <= 1e-14 * np.abs(b).max()   # (m._J, m._r: views of the packed buffer)


def test_a_pickled_model_evaluates_as_the_original():
    """A model through pickle (the live viewer's child process gets one) has its own packed
    buffers and views: disk-tendon columns, which read the node poses the packed kernel
    wrote, come out as in the original."""
    import pickle

    from tendoscope.setups import resolve_robot

    m = GVSModel(resolve_robot("crl-tdcr"), "ky=1,kz=1,ex=0", Loads(gravity=(9.81, 0.0, 0.0)))
    m2 = pickle.loads(pickle.dumps(m))
    q = np.r_[0.3 * np.arange(1.0, m.n), 1e-4]
    qd = np.linspace(-0.2, 0.2, m.n)
    a, b = m.evaluate(q, qd), m2.evaluate(q, qd)
    for x, y in ((a.M, b.M), (a.Ba, b.Ba), (a.y_a, b.y_a), (a.C, b.C)):
        assert np.array_equal(x, y)
    assert np.array_equal(m2._R, m._R) and np.abs(a.Ba).max() > 0
