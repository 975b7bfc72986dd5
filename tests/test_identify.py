"""Identification (paper Section V.B) recovers known parameters from synthetic noisy data.

The data are made here with the model directly (a separate model per test with the tip
weight as an explicit point force, solve_statics, poses; the free response with
tendoscope.simulate and a time-dependent load scale), not with tendoscope.identify, and
written to / read from the documented CSV formats. Stated tolerances: E, rho within 2 %,
mu within 3 %, eta within 2 %, and each within 4 sigma of its reported uncertainty.
"""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.identify import (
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
from tendoscope.model import GVSModel, Loads, PointLoad
from tendoscope.robot import prototype_robot
from tendoscope.simulate import simulate
from tendoscope.statics import solve_statics

G = (0.0, 0.0, -9.81)
BASIS = "ky=2,ex=0"
DYN_BASIS = "ky=2"
TRUE = {"E": 2.0e6, "rho": 1121.0, "mu": 0.1, "eta": 3300.0}
NOISE = 5e-5   # m, static readings (averaged mocap)
ROBOT = with_parameters(prototype_robot(n_disks=6), **TRUE)
L = ROBOT.rod.L
MX = (0.5 * L, 0.75 * L, L)


def static_markers(masses, tensions, rng):
    out = []
    for m, T in zip(masses, tensions, strict=True):
        pts = (PointLoad(L, (0.0, 0.0, -9.81 * m)),) if m > 0 else ()
        model = GVSModel(ROBOT, BASIS, Loads(gravity=G, points=pts), extra_points=MX[:2])
        st = solve_statics(model, [-T])
        assert st.converged
        _, r = model.pose(st.q)
        out.append([r[model.node_index(X)] for X in MX])
    return np.array(out) + rng.normal(0, NOISE, size=(len(masses), 3, 3))


def check(fit, name, tol):
    v, s = fit.value(name), float(fit.sigma[fit.names.index(name)])
    assert abs(v - TRUE[name]) / TRUE[name] < tol, (name, v)
    assert 0 < s and abs(v - TRUE[name]) < 4 * s + 1e-3 * TRUE[name], (name, v, s)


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
    m = GVSModel(ROBOT.replace(tendons=()), DYN_BASIS,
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
    fit = fit_stiffness_density(w, prototype_robot(n_disks=6), BASIS)   # starts at 1 MPa, 1000
    check(fit, "E", 0.02)
    check(fit, "rho", 0.02)
    assert fit.rms_residual < 2 * NOISE and len(fit.residuals) == 4 * 3 * 2
    assert fit.correlation.shape == (2, 2) and abs(fit.correlation[0, 1]) < 1


def test_one_mass_does_not_identify_both(data):
    w = load_static_tests(data / "w.csv").subset([False, False, True, False])
    with pytest.raises(InputError, match="two different tip masses"):
        fit_stiffness_density(w, ROBOT, BASIS)


def test_friction_from_tension_tests(data):
    t = load_static_tests(data / "t.csv")
    fit = fit_friction(t, with_parameters(ROBOT, mu=0.0), BASIS, mu0=0.05)
    check(fit, "mu", 0.03)
    # friction matters here: the frictionless model misses the markers by far more
    m = GVSModel(with_parameters(ROBOT, mu=0.0), BASIS, Loads(gravity=G), extra_points=MX[:2])
    q = solve_statics(m, [-2.0]).q
    tip0 = m.pose(q)[1][-1]
    miss = np.hypot(*(tip0 - t.markers[-1, -1])[[0, 2]])   # x, z of the tip at 2 N
    assert miss > 20 * fit.rms_residual


def test_damping_from_free_response(data):
    f = load_free_response(data / "f.csv")
    np.testing.assert_allclose(f.release_force, (0.0, 0.0, -0.0981))
    fit = fit_damping(f, ROBOT, DYN_BASIS, eta0=1000.0)
    check(fit, "eta", 0.02)
    assert fit.rms_residual < 4e-4


def test_identify_chains_the_steps(data):
    w = load_static_tests(data / "w.csv")
    t = load_static_tests(data / "t.csv")
    rep = identify(prototype_robot(n_disks=6), w, t, None, basis=BASIS)
    assert rep.damping is None
    assert abs(rep.robot.rod.E / TRUE["E"] - 1) < 0.02
    assert abs(rep.robot.tendons[0].mu / TRUE["mu"] - 1) < 0.03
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
