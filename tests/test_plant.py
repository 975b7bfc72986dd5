"""The independent PyElastica plant (tendoscope.plant) against closed forms, tendoscope's
converged GVS statics, its own energy balance and an independent tendon geometry.

Laws: every statics test uses ``law="linear"`` (tendoscope's law, so the closed forms and GVS
apply); the fixture test reads recordings made with the native law."""

import json
import math
import os
import warnings

import numpy as np
import pytest

pytest.importorskip("elastica")

from tendoscope.errors import InputError  # noqa: E402
from tendoscope.model.robot import Robot, Rod, Taper  # noqa: E402
from tendoscope.plant.rod import ElasticaPlant  # noqa: E402
from tendoscope.setups import preset  # noqa: E402

DATA = os.path.join(os.path.dirname(__file__), "data", "plant")
UNIFORM = Rod(L=0.25, radius=Taper(0.006, 0.006), E=2e6, nu=0.5, rho=1121.0, eta=0.0)


def test_tip_load_matches_euler_bernoulli():
    """Small tip load on a uniform cantilever: delta = F L^3 / (3 E I)."""
    robot = Robot(UNIFORM, (), name="uniform")
    F = 2e-3
    p = ElasticaPlant(robot, element_length=UNIFORM.L / 20, law="linear",
                      point_loads=[(UNIFORM.L, (0.0, 0.0, -F), (0.0, 0.0, 0.0))])
    p.relax([])
    I = math.pi * 0.006**4 / 4
    delta = F * UNIFORM.L**3 / (3 * UNIFORM.E * I)
    assert 0.01 < delta / UNIFORM.L < 0.05          # small but clearly measurable
    assert p.tip()[2] == pytest.approx(-delta, rel=0.01)


def test_gravity_matches_euler_bernoulli():
    """Uniform rod under its own weight: delta = q L^4 / (8 E I), q = rho A g."""
    rod = Rod(L=0.25, radius=Taper(0.006, 0.006), E=5e7, nu=0.5, rho=1121.0)
    p = ElasticaPlant(Robot(rod, (), name="uniform"), element_length=rod.L / 20, law="linear",
                      gravity=(0.0, 0.0, -9.81))
    p.relax([])
    A = math.pi * 0.006**2
    I = math.pi * 0.006**4 / 4
    delta = rod.rho * A * 9.81 * rod.L**4 / (8 * rod.E * I)
    assert 0.01 < delta / rod.L < 0.05
    assert p.tip()[2] == pytest.approx(-delta, rel=0.01)


def test_linear_law_matches_converged_gvs_statics():
    """Continuous tendon, gravity, 2 N: the plant (linear law, 20 elements) and tendoscope's
    converged GVS statics (ky=8,ex=6; ky=10,ex=8 moves the tip < 0.01 mm) agree within
    0.4 % of L at the tip, and y_a within 5 % (the plant's y_a converges as h^2: 4 % off at
    20 elements, 1 % at 40; docs/plant.md)."""
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.simulation.statics import solve_statics

    robot = preset("paper-1tendon").with_law("linear")    # matched to the plant's law="linear"
    g = (0.0, 0.0, -9.81)
    m = GVSModel(robot, "ky=8,ex=6", Loads(gravity=g))
    st = solve_statics(m, [-2.0], raise_on_fail=True)
    tip_gvs = m.tip(st.q)[0]
    p = ElasticaPlant(robot, element_length=robot.rod.L / 20, law="linear", gravity=g)
    p.relax([2.0])
    assert np.linalg.norm(p.tip() - tip_gvs) < 0.004 * robot.rod.L
    assert tip_gvs[2] > 0.04                              # a real bend (tip lifted > 4 cm)
    ya_gvs = m.tendons(st.q)[1][0]
    assert p.y_a()[0] == pytest.approx(ya_gvs, rel=0.05)


def test_geometric_length_and_disk_law_match_tendoscope_disks():
    """The plant's hole positions on a bent disk-guided rod give the same tendon length as
    tendoscope.model.disks from the same node poses (straight chords); y_a = 0 at rest."""
    from tendoscope.model.disks import DiskRouting
    from tendoscope.plant import _kernels as K
    from tendoscope.setups.prototype import prototype_robot

    robot = prototype_robot(n_disks=5)
    p = ElasticaPlant(robot, element_length=robot.rod.L / 10)
    assert abs(p.y_a()[0]) < 1e-12
    p.relax([1.0])
    assert p.y_a()[0] < -1e-3                              # reeled in
    # node frames -> tendoscope's (R columns = local x, y, z in spatial coordinates)
    nodes = np.arange(1, p.n + 1)
    fr = np.zeros((3, 3, len(nodes)))
    K.node_frames(p.Q, nodes, fr)
    R = np.stack([np.stack([fr[2, :, j], fr[0, :, j], fr[1, :, j]], axis=1) for j in range(len(nodes))])
    R[0] = np.eye(3)                                       # the clamped base
    dr = DiskRouting(robot.tendons[0], p.X[1:], robot.rod)
    assert p.tendon_lengths()[0] == pytest.approx(dr.length(R, p.positions()), abs=1e-12)
    assert p.y_a()[0] == pytest.approx(dr.length(R, p.positions()) - dr.rest_length, abs=1e-9)


def test_energy_balance_undamped_and_damped():
    """Released from a tip-loaded equilibrium without gravity: with eta = 0 the energy
    (kinetic + elastic, linear law) is conserved within 1 %; with Kelvin-Voigt damping it
    only decreases, at least as fast as the first mode's closed-form decay
    ``exp(-2 zeta_1 omega_1 t)`` with ``zeta_1 = 3 eta omega_1 / (2 E)`` (the higher modes in
    the released shape decay faster)."""
    L = UNIFORM.L
    for eta, check in ((0.0, "conserved"), (2e3, "decays")):
        rod = Rod(L=L, radius=Taper(0.006, 0.006), E=2e6, nu=0.5, rho=1121.0, eta=eta)
        robot = Robot(rod, (), name="u")
        loaded = ElasticaPlant(robot, element_length=L / 10, law="linear",
                               point_loads=[(L, (0.0, 0.0, -5e-3), (0.0, 0.0, 0.0))])
        loaded.relax([])
        p = ElasticaPlant(robot, element_length=L / 10, law="linear")
        p.set_state(loaded.state())
        e = []
        for _ in range(20):
            p.advance(0.01, [])
            en = p.energy()
            e.append(en["kinetic"] + en["elastic"])
        e = np.array(e)
        if check == "conserved":
            assert np.ptp(e) < 0.01 * e[0]
        else:
            assert np.all(np.diff(e) < 1e-12)
            I, A = math.pi * 0.006**4 / 4, math.pi * 0.006**2
            w1 = 1.875**2 * math.sqrt(rod.E * I / (rod.rho * A * L**4))
            zeta = 3 * eta * w1 / (2 * rod.E)
            assert 0.8 < e[-1] / e[0] < math.exp(-2 * zeta * w1 * 0.2)


def test_bad_inputs_are_input_errors():
    robot = preset("paper-1tendon")
    with pytest.raises(InputError, match="law"):
        ElasticaPlant(robot, law="hooke")
    p = ElasticaPlant(robot, element_length=robot.rod.L / 8)
    with pytest.raises(InputError, match="tension"):
        p.advance(1e-4, [-1.0])
    with pytest.raises(InputError, match="tension"):
        p.advance(1e-4, [float("nan")])


@pytest.mark.parametrize("name", ["prototype_random", "paper3_circle"])
def test_shipped_plant_recordings(name):
    """The shipped fixtures load, cover 0-7 N, and their mocap is the noise-free truth plus
    the 0.3 mm sensor noise."""
    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.model.robotfile import load_robot

    path = os.path.join(DATA, name + ".csv")
    if not os.path.exists(path):
        pytest.skip("fixture not generated")
    with warnings.catch_warnings():      # load-cell noise near 0 N: readings read as slack
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(path)
    robot = load_robot(os.path.join(DATA, name + "_robot.toml"))
    with open(os.path.join(DATA, name + "_truth.json"), encoding="utf-8") as f:
        truth = json.load(f)
    assert rec.y_a.shape[1] == robot.n_tendons
    T = -rec.u_a
    assert T.max() > 6.5 and T.min() < 0.5
    tip = np.array(truth["tip_m"])
    ok = np.all(np.isfinite(rec.tip), axis=1)
    err = rec.tip[ok] - tip[: len(rec.tip)][ok]
    assert 0.2e-3 < np.std(err) < 0.4e-3
    assert np.all(np.isfinite(rec.y_a))


def test_plant_record_cli_errors(capsys):
    from tendoscope.cli import main

    assert main(["plant", "record", "--robot", "paper-1tendon", "--duration", "-1",
                 "--out", "x.csv"]) == 2
    assert "duration" in capsys.readouterr().err
    assert main(["plant", "record", "--robot", "paper-1tendon", "--duration", "1",
                 "--out", "/nonexistent-dir/x.csv"]) == 2
    assert main(["plant", "record", "--robot", "paper-1tendon", "--duration", "1",
                 "--out", "x.txt"]) == 2


def test_disk_forces_follow_the_capstan_law_of_model_disks():
    """On a bent rod with mu = 0.3 the plant's hole forces (spatial) equal
    tendoscope.model.disks' ``T_{i-1} v_L + T_i v_R`` with ``T_j = T exp(-mu sum phi)`` from
    the same hole positions: one law in both."""
    from tendoscope.model.disks import DiskRouting
    from tendoscope.plant import _kernels as K
    from tendoscope.setups.prototype import prototype_robot

    robot = prototype_robot(n_disks=5, mu=0.3)
    p = ElasticaPlant(robot, element_length=robot.rod.L / 10)
    p.relax([1.0])
    nodes = np.arange(1, p.n + 1)
    fr = np.zeros((3, 3, len(nodes)))
    K.node_frames(p.Q, nodes, fr)
    R = np.stack([np.stack([fr[2, :, j], fr[0, :, j], fr[1, :, j]], axis=1) for j in range(len(nodes))])
    R[0] = np.eye(3)
    st = DiskRouting(robot.tendons[0], p.X[1:], robot.rod).evaluate_full(R, p.positions(), T=2.0)
    assert np.max(st.phi) > 0.05                              # real wrap angles
    assert st.tension[-1] < 0.9 * st.tension[0]               # a real capstan drop
    np.testing.assert_allclose(p.hole_forces(0, 2.0), st.force, atol=1e-10)
