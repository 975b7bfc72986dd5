"""Identification (paper Section V.B) recovers known parameters from synthetic noisy data.

Not circular: the data are made here with a *richer* model than the fits use (static tests
with the plant basis ``ky=6,ex=2``, 9 DoF, fitted with the default ``ky=5,ex=1``; the free
response simulated with ``ky=5,ex=1`` and fitted with the default ``ky=3,ex=0``), with the
tip weight as an explicit point force per test (solve_statics, poses; tendoscope.simulation.simulate
with a time-dependent load scale), not with tendoscope.experiment.identify, and written to / read from
the documented CSV formats. Stated tolerances (they include the bias of the smaller fit
basis): E, rho within 1 %, mu within 5 % (truncation bias about -2.3 % noise-free), eta
within 2 %, and each within 4 sigma of its reported uncertainty. The linear law throughout: these
tests check the fits' numerics (under the default incompressible law the ky=5,ex=1 fit of
ky=6,ex=2 data biases mu by about +7 %; the shipped data are identified under the plant's law).

Independent of the model code: Euler-Bernoulli closed forms for a uniform cantilever --
static deflection under a tip weight and its own weight (E and rho within 1 %), and the
damped modal free response after a tip force is released (eta from the first mode's
logarithmic decrement, within 3 %) -- and the reported 1-sigma against the scatter over
noise seeds.
"""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from tendoscope.errors import InputError
from tendoscope.experiment.identify import (
    FreeResponse,
    ModelFamily,
    StaticTests,
    fit_damping,
    fit_friction,
    fit_stiffness_density,
    identify,
    load_free_response,
    load_static_tests,
    save_free_response,
    save_static_tests,
    with_parameters,
)
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import Robot, Rod, Taper
from tendoscope.setups.prototype import prototype_robot
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics

G = (0.0, 0.0, -9.81)
PLANT = "ky=6,ex=2"          # static data (fits: the default IDENTIFY_BASIS ky=5,ex=1)
DYN_PLANT = "ky=5,ex=1"      # free-response data (fit: the default ky=3,ex=0)
TRUE = {"E": 2.0e6, "rho": 1121.0, "mu": 0.1, "eta": 3300.0}
NOISE = 5e-5   # m, static readings (averaged mocap)
ROBOT = with_parameters(prototype_robot(n_disks=6).with_law("linear"), **TRUE)
L = ROBOT.rod.L
MX = (0.5 * L, 0.75 * L, L)


def static_markers(masses, tensions, rng):
    out = []
    for m, T in zip(masses, tensions, strict=True):
        pts = (PointLoad(L, (0.0, 0.0, -9.81 * m)),) if m > 0 else ()
        model = GVSModel(ROBOT, PLANT, Loads(gravity=G, points=pts), extra_points=MX[:2])
        st = solve_statics(model, [-T])
        assert st.converged
        _, r = model.pose(st.q)
        out.append([r[model.node_index(X)] for X in MX])
    return np.array(out) + rng.normal(0, NOISE, size=(len(masses), 3, 3))


def check(fit, name, tol, true=None):
    true = TRUE[name] if true is None else true
    v, s = fit.value(name), float(fit.sigma[fit.names.index(name)])
    assert abs(v - true) / true < tol, (name, v)
    assert 0 < s and abs(v - true) < 4 * s + 1e-3 * true, (name, v, s)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("ident")
    rng = np.random.default_rng(7)
    masses = [0.0, 0.005, 0.01, 0.02]
    save_static_tests(d / "w.csv", masses, [0.0] * 4, MX, static_markers(masses, [0.0] * 4, rng),
                      gravity=G, decimals=6)
    tens = [0.5, 1.0, 1.5, 2.0]
    save_static_tests(d / "t.csv", [0.0] * 4, tens, MX, static_markers([0.0] * 4, tens, rng),
                      gravity=G, decimals=6)
    # free response: a 10 g tip weight (u_e[1] = 1) released at t = 0 (u_e[1] -> 0)
    m = GVSModel(ROBOT.replace(tendons=()), DYN_PLANT,
                 Loads(gravity=G, points=(PointLoad(L, (0.0, 0.0, -9.81 * 0.01)),)))
    q0 = solve_statics(m, [], u_e=[1.0, 1.0]).q
    sim = simulate(m, 1.2, u_a=None, u_e=lambda t: np.array([1.0, 0.0]),
                   x0=np.concatenate([q0, 0 * q0]), dt_out=1 / 90, rtol=1e-8, atol=1e-11)
    tip = sim.tip + rng.normal(0, 3e-4, size=sim.tip.shape)
    save_free_response(d / "f.csv", sim.t, tip, release_mass=0.01, gravity=G)
    return d


def test_stiffness_and_density_from_tip_weights(data):
    w = load_static_tests(data / "w.csv")
    assert w.marker_X == MX and np.isnan(w.markers[:, :, 1]).all()   # no y columns in the file
    fit = fit_stiffness_density(w, prototype_robot(n_disks=6).with_law("linear"))   # default basis; starts at 1 MPa, 1000
    assert fit.basis == "ky=5,ex=1"
    check(fit, "E", 0.01)
    check(fit, "rho", 0.01)
    assert fit.rms_residual < 2 * NOISE and len(fit.residuals) == 4 * 3 * 2
    assert fit.correlation.shape == (2, 2) and abs(fit.correlation[0, 1]) < 1


def test_one_mass_does_not_identify_both(data):
    w = load_static_tests(data / "w.csv").subset([False, False, True, False])
    with pytest.raises(InputError, match="two different tip masses"):
        fit_stiffness_density(w, ROBOT)


def test_friction_from_tension_tests(data):
    t = load_static_tests(data / "t.csv")
    fit = fit_friction(t, with_parameters(ROBOT, mu=0.0), mu0=0.05)
    check(fit, "mu", 0.05)
    # friction matters here: the frictionless model misses the markers by far more
    m = GVSModel(with_parameters(ROBOT, mu=0.0), PLANT, Loads(gravity=G), extra_points=MX[:2])
    q = solve_statics(m, [-2.0]).q
    tip0 = m.pose(q)[1][-1]
    miss = np.hypot(*(tip0 - t.markers[-1, -1])[[0, 2]])   # x, z of the tip at 2 N
    assert miss > 20 * fit.rms_residual


def test_damping_from_free_response(data):
    f = load_free_response(data / "f.csv")
    np.testing.assert_allclose(f.release_force, (0.0, 0.0, -0.0981))
    fit = fit_damping(f, ROBOT, eta0=1000.0)     # default basis ky=3,ex=0
    assert fit.basis == "ky=3,ex=0"
    check(fit, "eta", 0.02)
    assert 2.5e-4 < fit.rms_residual < 3.5e-4     # s ~ the 0.3 mm mocap noise


def test_identify_chains_the_steps(data):
    w = load_static_tests(data / "w.csv")
    t = load_static_tests(data / "t.csv")
    rep = identify(prototype_robot(n_disks=6).with_law("linear"), w, t, None)
    assert rep.damping is None
    assert abs(rep.robot.rod.E / TRUE["E"] - 1) < 0.01
    assert abs(rep.robot.tendons[0].mu / TRUE["mu"] - 1) < 0.05
    d = rep.as_dict()
    assert set(d["stiffness_and_density"]["parameters"]) == {"E", "rho"}


def test_bad_identification_files(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("mass_kg,tension_N,m1_x,m1_z\n0,0,0.1,0\n")
    with pytest.raises(InputError, match="# markers"):
        load_static_tests(p)
    p.write_text("# markers: 0.125\nmass_kg,tension_N,m1_x,m1_z\n-0.01,0,0.1,0\n")
    with pytest.raises(InputError, match="line 3, column mass_kg"):
        load_static_tests(p)
    p.write_text("# markers: 0.125\nmass_kg,tension_N,m1_x,m1_z\n0.01,0,124.0,-3\n")
    with pytest.raises(InputError, match="millimetres"):
        load_static_tests(p)
    p.write_text("# markers: 0.125\nmass_kg,tension_N,m1_x\n0.01,0,0.1\n")
    with pytest.raises(InputError, match="m1_z"):
        load_static_tests(p)
    p.write_text("t,tip_x,tip_y,tip_z\n0,0.2,0,0\n0.01,0.2,0,0\n0.02,0.2,0,0\n")
    with pytest.raises(InputError, match="release"):
        load_free_response(p)
    p.write_text("# release_mass_kg: 0.01\nt,tip_x,tip_y,tip_z\n0,0.2,0,0\n0.02,0.2,0,0\n0.01,0.2,0,0\n")
    with pytest.raises(InputError, match="line 5, column t"):
        load_free_response(p)
    p.write_text("# release_mass_kg: 0.01\nt,tip_x,tip_y,tip_z\n0,0.2,0,0\n0.01,0.2,0,0,9\n0.02,0.2,0,0\n")
    with pytest.raises(InputError, match="line 4.*at most 4 cells"):
        load_free_response(p)


def test_millimetre_limit_is_the_recordings(tmp_path):
    """Coordinates beyond 3 L (1 m without a robot length) look like millimetres, as in
    tendoscope.experiment.recording."""
    p = tmp_path / "s.csv"
    p.write_text("# markers: 0.125\nmass_kg,m1_x,m1_z\n0.01,0.8,-0.01\n")
    assert load_static_tests(p).markers[0, 0, 0] == 0.8                  # within 1 m
    with pytest.raises(InputError, match="within 0.75 m.*millimetres"):
        load_static_tests(p, robot_length=0.25)
    p.write_text("# release_mass_kg: 0.01\nt,tip_x,tip_y,tip_z\n0,0.8,0,0\n0.01,0.2,0,0\n0.02,0.2,0,0\n")
    assert len(load_free_response(p).t) == 3
    with pytest.raises(InputError, match="line 3, column tip_x.*within 0.75 m"):
        load_free_response(p, robot_length=0.25)


# --------------------------------------------------------------------------- model reuse


def test_model_family_equals_a_rebuilt_model():
    """The fits re-parametrise one model instead of rebuilding it: same K, D, mass matrix
    terms and equilibria as a freshly built model."""
    loads = Loads(gravity=G, points=(PointLoad(L, G),))
    fam = ModelFamily(ROBOT, "ky=3,ex=1", loads, extra_points=MX[:2])
    for E, rho, eta, mu in ((1.5e6, 900.0, 1e3, 0.0), (3e6, 1300.0, 5e3, 0.3)):
        r = with_parameters(ROBOT, E=E, rho=rho, eta=eta, mu=mu)
        m, fresh = fam.at(r), GVSModel(r, "ky=3,ex=1", loads, extra_points=MX[:2])
        np.testing.assert_allclose(m.K, fresh.K, rtol=1e-12)
        np.testing.assert_allclose(m.D, fresh.D, rtol=1e-12)
        np.testing.assert_allclose(m.Ms, fresh.Ms, rtol=1e-12)
        assert m.mass == pytest.approx(fresh.mass, rel=1e-12) and m.robot == r
        q1 = solve_statics(m, [-1.5], u_e=[1.0, 0.01]).q
        q2 = solve_statics(fresh, [-1.5], u_e=[1.0, 0.01]).q
        np.testing.assert_allclose(q1, q2, rtol=1e-9, atol=1e-12)
    with pytest.raises(InputError):
        fam.at(prototype_robot(n_disks=5).with_law("linear"))


# --------------------------------------------------------------------------- closed forms

# A uniform cantilever (Euler-Bernoulli: slender, r/L = 0.04; small deflections, 2-3 % of L)
EB_E, EB_RHO, EB_R, EB_L = 50e6, 1121.0, 0.010, 0.25
EB_I, EB_A = np.pi * EB_R**4 / 4, np.pi * EB_R**2
EB_EI = EB_E * EB_I
UNIFORM = Robot(Rod(EB_L, Taper(EB_R, EB_R), EB_E, 0.5, EB_RHO, 0.0), (), "uniform")


def eb_markers(masses, g=9.81):
    """Marker positions of the uniform cantilever (clamped along +x, gravity -z) under a
    tip weight ``m g`` plus its own weight ``q = rho A g``, Euler-Bernoulli::

        w(x) = P x^2 (3 L - x) / (6 E I) + q x^2 (6 L^2 - 4 L x + x^2) / (24 E I)

    (``w(L) = P L^3 / (3 E I) + q L^4 / (8 E I)``), the x-coordinate shortened by the
    second-order ``(1/2) int_0^X w'^2``."""
    L_, EI, q = EB_L, EB_EI, EB_RHO * EB_A * g
    X = (0.5 * L_, 0.75 * L_, L_)
    out = np.zeros((len(masses), 3, 3))
    for k, m in enumerate(masses):
        P = m * g

        def w(x, P=P):
            return P * x**2 * (3 * L_ - x) / (6 * EI) + q * x**2 * (6 * L_**2 - 4 * L_ * x + x**2) / (24 * EI)

        def dw(x, P=P):
            return P * (2 * L_ * x - x**2) / (2 * EI) + q * (12 * L_**2 * x - 12 * L_ * x**2 + 4 * x**3) / (24 * EI)

        assert w(L_) == pytest.approx(P * L_**3 / (3 * EI) + q * L_**4 / (8 * EI), rel=1e-12)
        for i, Xi in enumerate(X):
            out[k, i] = [Xi - 0.5 * quad(lambda s: dw(s) ** 2, 0.0, Xi)[0], 0.0, -w(Xi)]
    return X, out


def eb_tests(noise, seed, masses=(0.0, 0.01, 0.02, 0.03)):
    X, mk = eb_markers(masses)
    mk = mk + np.random.default_rng(seed).normal(0.0, noise, mk.shape) if noise else mk
    return StaticTests(np.array(masses), np.zeros((len(masses), 0)), mk, X, G)


def test_E_and_rho_against_euler_bernoulli():
    tests = eb_tests(0.0, 0)
    assert 0.004 < -tests.markers[-1, -1, 2] < 0.009            # tip 4 .. 8 mm: small deflections
    fit = fit_stiffness_density(tests, UNIFORM, E0=1e7, rho0=1000.0)
    # measured: both 0.2 % low (the model is geometrically exact; the closed form linear)
    assert fit.value("E") == pytest.approx(EB_E, rel=0.01)
    assert fit.value("rho") == pytest.approx(EB_RHO, rel=0.01)
    assert fit.rms_residual < 5e-6


def test_reported_sigma_matches_the_scatter_over_noise_seeds():
    noise = 5e-5
    fits = [fit_stiffness_density(eb_tests(noise, seed), UNIFORM, "ky=3,ex=0", E0=1e7, rho0=1000.0)
            for seed in range(8)]
    E = np.array([f.value("E") for f in fits])
    sig = np.array([f.sigma[0] for f in fits])
    scatter = float(np.std(E, ddof=1))
    assert 1 / 2.5 < scatter / float(np.mean(sig)) < 2.5, (scatter, sig)
    # s^2 ~ noise^2: the residuals are the noise (the model fits the closed form to 1 um)
    s = np.array([np.sqrt(np.sum(f.residuals**2) / (len(f.residuals) - 2)) for f in fits])
    assert np.all((0.6 * noise < s) & (s < 1.4 * noise)), s


def test_eta_from_the_logarithmic_decrement_of_a_modal_free_response():
    """A uniform cantilever without gravity, a tip force P released at t = 0. With the
    model's Kelvin-Voigt convention (bending stress ``E eps + 3 eta eps_dot``, see
    tendoscope.model.robot.Rod) mode n obeys ``a'' + 2 zeta_n w_n a' + w_n^2 a = 0`` with
    ``zeta_n = 3 eta w_n / (2 E)``: the first mode's logarithmic decrement
    ``Lambda = 2 pi zeta_1 / sqrt(1 - zeta_1^2)`` gives ``eta = 2 E zeta_1 / (3 w_1)``.
    The response is the analytic modal sum (first four Euler-Bernoulli modes)."""
    L_, EI, rhoA = EB_L, EB_EI, EB_RHO * EB_A
    bl = [brentq(lambda b: np.cosh(b) * np.cos(b) + 1.0, a, a + 1.5) for a in (1.0, 4.0, 7.0, 10.3)]
    assert bl[0] == pytest.approx(1.8751, abs=1e-4)
    om = np.array([b**2 * np.sqrt(EI / (rhoA * L_**4)) for b in bl])
    log_dec = 0.126                                              # per period of mode 1
    zeta1 = log_dec / np.sqrt(4 * np.pi**2 + log_dec**2)        # inverts Lambda(zeta)
    eta = 2 * EB_E * zeta1 / (3 * om[0])
    zeta = 3 * eta * om / (2 * EB_E)
    assert np.all(zeta < 1)

    def shape(n, x, d=0):
        b = bl[n] / L_
        sg = (np.cosh(bl[n]) + np.cos(bl[n])) / (np.sinh(bl[n]) + np.sin(bl[n]))
        if d == 0:
            return np.cosh(b * x) - np.cos(b * x) - sg * (np.sinh(b * x) - np.sin(b * x))
        return b * (np.sinh(b * x) + np.sin(b * x) - sg * (np.cosh(b * x) - np.cos(b * x)))

    P = 0.3
    ws = lambda x: P * x**2 * (3 * L_ - x) / (6 * EI)  # noqa: E731  static deflection
    a0 = np.array([quad(lambda x, n=n: ws(x) * shape(n, x), 0, L_, limit=200)[0]
                   / quad(lambda x, n=n: shape(n, x) ** 2, 0, L_, limit=200)[0] for n in range(4)])
    assert a0 @ [shape(n, L_) for n in range(4)] == pytest.approx(ws(L_), rel=2e-3)
    t = np.arange(0.0, 1.0 + 1e-9, 1 / 200)
    wd = om * np.sqrt(1 - zeta**2)
    h = np.exp(-np.outer(zeta * om, t)) * (np.cos(np.outer(wd, t))
                                           + (zeta / np.sqrt(1 - zeta**2))[:, None] * np.sin(np.outer(wd, t)))
    H = a0[:, None] * h
    xs = np.linspace(0.0, L_, 401)
    slope = np.array([shape(n, xs, 1) for n in range(4)]).T @ H
    tip = np.stack([L_ - 0.5 * np.trapezoid(slope**2, xs, axis=0), 0 * t,
                    -np.array([shape(n, L_) for n in range(4)]) @ H], axis=1)
    noise = 1e-4
    meas = tip + np.random.default_rng(2).normal(0.0, noise, tip.shape)
    free = FreeResponse(t, meas, (0.0, 0.0, -P), (0.0, 0.0, 0.0))
    fit = fit_damping(free, UNIFORM, eta0=3000.0)
    # measured: eta 0.2 % low, sigma 0.9 %
    check(fit, "eta", 0.03, true=eta)
    assert 0.8 * noise < fit.rms_residual < 1.3 * noise
