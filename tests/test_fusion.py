"""Sensors beyond the tendon readings (issue 21): the base force/torque sensor and the tip IMU.

Checked against what the measurement code does not compute itself: closed forms (a hanging
rod's weight, the moment arm of a horizontal rod's weight, a tendon's pull at its base hole),
the time derivative of the rod's momentum along a simulated motion (finite differences of
``p(t)`` and ``h(t)`` against the inertial terms from the forward dynamics), central
differences of ``h`` for ``H``, the PBH rank, and a short fused estimate."""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation.observability import observability_at, sensor_observability
from tendoscope.estimation.registry import make_estimator
from tendoscope.estimation.sensors import (
    parse_sensors,
    rest_state,
    sensor_columns,
    sensor_measurement,
)
from tendoscope.experiment.recording import load_recording, measurement_readings
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.measurement import Stack, TendonLengths
from tendoscope.model.measurement_imu import TipIMU
from tendoscope.model.measurement_wrench import BaseWrench, estimate_bias
from tendoscope.setups import preset
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics

ROBOT = preset("paper-3tendon")
L = ROBOT.rod.L


def _fd(f, x, h=1e-6):
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))]).T


def _state(m, seed=0, scale=1.0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=m.n) * 2.0 * scale
    q[np.array([lab.startswith("e") for lab in m.basis.labels()])] *= 0.01
    return np.r_[q, rng.normal(size=m.n) * scale]


# --------------------------------------------------------------------------- closed forms


def test_hanging_rod_base_force_is_its_weight():
    m = GVSModel(ROBOT, "ky=2,kz=2,ex=1", Loads(gravity=(9.81, 0.0, 0.0)))
    q = solve_statics(m, np.zeros(3)).q
    w = BaseWrench(m).wrench(np.r_[q, np.zeros(m.n)], np.zeros(3))
    weight = ROBOT.rod.rho * np.pi * 9.81 * _taper_r2_integral()
    np.testing.assert_allclose(w[:3], [weight, 0, 0], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(w[3:], 0.0, atol=1e-9)


def _taper_r2_integral():
    """int_0^L r(X)^2 dX of the linear taper, in closed form."""
    r0, r1 = ROBOT.rod.radius.r_base, ROBOT.rod.radius.r_tip
    return L * (r0 * r0 + r0 * r1 + r1 * r1) / 3


def test_horizontal_rod_weight_moment_arm():
    """Weak gravity (the rod stays straight): M_y = int rho A g X dX (closed form of the
    taper's first moment), F = -W e_z."""
    g = 1e-3
    m = GVSModel(ROBOT, "ky=2,kz=2,ex=1", Loads(gravity=(0.0, 0.0, -g)))
    q = solve_statics(m, np.zeros(3)).q
    w = BaseWrench(m).wrench(np.r_[q, np.zeros(m.n)], np.zeros(3))
    r0, r1 = ROBOT.rod.radius.r_base, ROBOT.rod.radius.r_tip
    d = r1 - r0
    first = L**2 * (r0**2 / 2 + 2 * r0 * d / 3 + d**2 / 4)       # int_0^L r(X)^2 X dX
    rho = ROBOT.rod.rho
    np.testing.assert_allclose(w[2], -rho * np.pi * g * _taper_r2_integral(), rtol=1e-6)
    np.testing.assert_allclose(w[4], rho * np.pi * g * first, rtol=2e-3)   # straight to 0.1 %


def test_tendon_pull_and_tip_force_reach_the_base():
    """Tendon-bent rod under a tip force, no gravity: F = F_tip, M = r_tip x F_tip with the
    tendon internal; with the actuators beyond the sensor (feed-through 1) each tendon's
    pull T (-e_x) at its base hole p adds T (-e_x) and p x T (-e_x)."""
    F = np.array([0.0, 0.05, 0.02])
    m = GVSModel(ROBOT, "ky=3,kz=3,ex=1", Loads(points=(PointLoad(L, tuple(F)),)))
    u = np.array([-0.3, 0.0, -0.1])
    q = solve_statics(m, u).q
    x = np.r_[q, np.zeros(m.n)]
    tip = m.tip(q)[0]
    assert abs(tip[1]) + abs(tip[2]) > 0.02 * L                       # really bent
    w = BaseWrench(m).wrench(x, u)
    np.testing.assert_allclose(w, np.r_[F, np.cross(tip, F)], rtol=1e-9, atol=1e-12)
    w1 = BaseWrench(m, feedthrough=1.0).wrench(x, u)
    T = -u
    holes = []
    for t in ROBOT.tendons:                                           # radial holes at X = 0
        y, z, _, _ = t.offset(np.array([0.0]), ROBOT.rod)
        holes.append([0.0, float(np.ravel(y)[0]), float(np.ravel(z)[0])])
    e = np.array([-1.0, 0, 0])
    extra = np.r_[T.sum() * e, sum(Ti * np.cross(p, e) for Ti, p in zip(T, holes, strict=True))]
    np.testing.assert_allclose(w1 - w, extra, rtol=1e-12, atol=1e-14)
    with pytest.raises(InputError, match="feedthrough"):
        BaseWrench(m, feedthrough=1.5)


# --------------------------------------------------------------------------- dynamics


def test_inertial_terms_equal_the_momentum_rate_along_a_motion():
    """Along a simulated pull (gravity, no loads), the base wrench with inertia minus the
    quasi-static one is ``-(dp/dt, dh/dt)``, with ``p = sum m_k rdot_k`` and ``h = sum
    (r_k x m_k rdot_k + R_k I_k w_k)`` differentiated by central differences of the
    trajectory (a fine output grid of a tight integration)."""
    m = GVSModel(ROBOT, "ky=2,kz=1,ex=0", Loads(gravity=(0.0, 0.0, -9.81)))
    dt = 2e-4
    sim = simulate(m, 0.06, lambda t: np.array([-2.0 - np.sin(30 * t), 0.0, 0.0]),
                   dt_out=dt, rtol=1e-10, atol=1e-12)
    assert sim.success
    bw = BaseWrench(m)
    mass, Irot = bw.node_inertia(m)

    def momentum(k):
        q, qd = sim.q[k], sim.qdot[k]
        R, r = m.pose(q)
        J = m.jacobian(q)
        eta = J @ qd
        rdot = np.einsum("kij,kj->ki", R, eta[:, 3:])
        p = (mass[:, None] * rdot).sum(0)
        h = (np.cross(r, mass[:, None] * rdot) + np.einsum("kij,kj->ki", R, Irot * eta[:, :3])).sum(0)
        return np.r_[p, h]

    qs = BaseWrench(m, inertia=False)
    checked = 0
    for k in range(50, len(sim.t) - 1, 60):
        rate = (momentum(k + 1) - momentum(k - 1)) / (2 * dt)
        x = np.r_[sim.q[k], sim.qdot[k]]
        d = bw.wrench(x, sim.u_a[k]) - qs.wrench(x, sim.u_a[k])
        assert np.abs(rate).max() > 1e-4                               # a real motion
        np.testing.assert_allclose(d, -rate, rtol=2e-3, atol=2e-3 * np.abs(rate).max())
        checked += 1
    assert checked >= 3


# --------------------------------------------------------------------------- Jacobians


@pytest.mark.parametrize("inertia", [False, True])
def test_base_wrench_jacobian_against_central_differences(inertia):
    m = GVSModel(ROBOT, "ky=2,kz=2,ex=1", Loads(gravity=(0.0, 0.0, -9.81),
                                               points=(PointLoad(0.2, (0.1, 0.2, -0.1)),)))
    bw = BaseWrench(m, sign=-1, feedthrough=0.5, inertia=inertia)
    bw.set_input([-0.4, -0.1, 0.0])
    x = _state(m, 1, 0.5)
    H = bw.H(x)
    fd = _fd(bw.h, x, 1e-5)
    assert np.abs(H - fd).max() < 1e-5 * max(1.0, np.abs(fd).max())
    assert np.abs(H[3:, :m.n]).max() > 1e-3                            # the moments see the shape


def test_imu_jacobian_is_exact():
    m = GVSModel(ROBOT, "ky=2,kz=2,ex=1", Loads(gravity=(0.0, 0.0, -9.81)))
    imu = TipIMU(m)
    x = _state(m, 2, 0.5)
    np.testing.assert_allclose(np.linalg.norm(imu.h(x)[:3]), 1.0, rtol=1e-12)
    fd = _fd(imu.h, x)
    np.testing.assert_allclose(imu.H(x), fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    with pytest.raises(InputError, match="gravity"):
        TipIMU(GVSModel(ROBOT, "ky=1"))


# --------------------------------------------------------------------------- observability


def test_base_wrench_adds_observable_modes_to_one_tendon():
    m = GVSModel(preset("paper-1tendon"), "ky=2,kz=2,ex=0", Loads(gravity=(0.0, 0.0, -9.81)))
    x = np.r_[solve_statics(m, [-2.0]).q, np.zeros(m.n)]
    tl = TendonLengths(m)
    both = sensor_measurement(m, "tendons,base-wrench")
    r_t = observability_at(m, x, measurement=tl)
    r_b = observability_at(m, x, measurement=both)
    assert r_b.rank >= r_t.rank
    assert not r_t.observable and r_b.observable     # one tendon misses the out-of-plane modes
    maps = sensor_observability(m, x, {"tendons": tl, "both": both})
    assert maps["both"]["modes_seen"] == 2 * m.n > maps["tendons"]["modes_seen"]
    assert maps["both"]["static_rank"] == maps["tendons"]["static_rank"] + 2   # the two lateral moments


# --------------------------------------------------------------------------- names, columns, estimates


def test_sensor_names_and_columns():
    assert parse_sensors("tendons, base-wrench") == ("tendons", "base-wrench")
    assert sensor_columns("tendons,imu") == ("imu_gx", "imu_gy", "imu_gz", "imu_wx", "imu_wy", "imu_wz")
    for bad in ("", "tendons,tendons", "sonar"):
        with pytest.raises(InputError, match="sensors"):
            parse_sensors(bad)


def test_base_wrench_columns_round_trip_and_bias(tmp_path):
    """A recording with Fb/Mb columns (on actuator rows and on mocap rows) loads into the
    sensor columns at the actuator times; the offset at rest is the readings' mean minus
    the prediction at the rest shape (the statics under the first tension, not the straight
    rod)."""
    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads(gravity=(9.81, 0.0, 0.0)))
    xr = rest_state(m, [-0.5])
    assert np.abs(xr[:m.n]).max() > 0.1 and np.all(xr[m.n:] == 0)     # bent by the 0.5 N pull
    W = BaseWrench(m, inertia=False).wrench(xr, [-0.5])
    W_straight = BaseWrench(m, inertia=False).wrench(np.zeros(2 * m.n), [-0.5])
    assert np.abs(W[3:] - W_straight[3:]).max() > 5e-4       # the weight's moment arm of the bend
    off = np.array([0.1, -0.2, 0.3, 0.01, -0.02, 0.03])
    lines = ["# gravity: 9.81, 0, 0", "t,y1,u1,tip_x,tip_y,tip_z,Fb_x,Fb_y,Fb_z,Mb_x,Mb_y,Mb_z"]
    for k in range(30):
        vals = ",".join(f"{v:.9g}" for v in W + off + 1e-4 * k)
        lines.append(f"{0.01 * k:.2f},0.0,-0.5,,,,{vals}")
    lines.append("0.295,,,0.25,0.0,0.0," + ",".join(f"{v:.9g}" for v in W + off))
    p = tmp_path / "r.csv"
    p.write_text("\n".join(lines) + "\n")
    rec = load_recording(str(p), 1, robot_length=m.L)
    bw = sensor_measurement(m, "base-wrench", rec)
    Y = measurement_readings(rec, bw)
    np.testing.assert_allclose(Y[:, 0], W[0] + off[0] + 1e-4 * np.arange(30), rtol=1e-8)
    np.testing.assert_allclose(bw.bias, off + 1e-4 * 9.5, rtol=1e-6, atol=1e-9)
    with pytest.raises(InputError, match="readings"):
        estimate_bias(bw, np.zeros((3, 5)), np.zeros(2 * m.n))
    # the bench's noise against the model, declared by the recording
    assert np.allclose(bw.std, [0.05] * 3 + [0.003] * 3)
    p.write_text("# base_wrench_std: 0.35, 0.004\n" + p.read_text())
    assert np.allclose(sensor_measurement(m, "base-wrench", load_recording(str(p), 1, robot_length=m.L)).std,
                       [0.35] * 3 + [0.004] * 3)
    p.write_text(p.read_text().replace("0.35, 0.004", "0.35, 0, 1"))
    with pytest.raises(InputError, match="base_wrench_std"):
        sensor_measurement(m, "base-wrench", load_recording(str(p), 1, robot_length=m.L))


def test_tendon_std_sets_the_reference_of_the_sdre_weights(tmp_path):
    """``# tendon_std:`` is the tendons' noise in a fused measurement; the SDRE keeps the
    paper's R = 0.1 per tendon reading and weights the wrench by its variance relative to
    that noise (not to the encoder default), so declaring the tendons' error against the
    model raises the wrench's weight by (std_t / 3e-4)^2."""
    from tendoscope.estimation.sdre import default_R

    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads(gravity=(9.81, 0.0, 0.0)))
    lines = ["# gravity: 9.81, 0, 0", "# base_wrench_std: 0.3, 0.004",
             "t,y1,u1,Fb_x,Fb_y,Fb_z,Mb_x,Mb_y,Mb_z"]
    lines += [f"{0.01 * k:.2f},0.0,-0.5," + ",".join(["0"] * 6) for k in range(25)]
    p = tmp_path / "r.csv"
    p.write_text("\n".join(lines) + "\n")
    rec = load_recording(str(p), 1, robot_length=m.L)
    R0 = default_R(sensor_measurement(m, "tendons,base-wrench", rec))
    np.testing.assert_allclose(R0, 0.1 * (np.r_[3e-4, [0.3] * 3, [0.004] * 3] / 3e-4) ** 2)
    p.write_text("# tendon_std: 0.0025\n" + p.read_text())
    fused = sensor_measurement(m, "tendons,base-wrench", load_recording(str(p), 1, robot_length=m.L))
    assert np.allclose(fused.std[:1], 2.5e-3) and np.allclose(fused.std[1:], [0.3] * 3 + [0.004] * 3)
    R1 = default_R(fused)
    assert R1[0] == pytest.approx(0.1)
    np.testing.assert_allclose(R1[1:], R0[1:] * (3e-4 / 2.5e-3) ** 2)
    assert default_R(sensor_measurement(m, "base-wrench", rec)) == pytest.approx(R0[1:])   # no tendons: as before
    for bad in ("0", "1e-3, 2e-3", "x"):
        p.write_text(p.read_text().replace(p.read_text().splitlines()[0], f"# tendon_std: {bad}"))
        with pytest.raises(InputError, match="tendon_std"):
            sensor_measurement(m, "tendons,base-wrench", load_recording(str(p), 1, robot_length=m.L))


def test_fused_estimate_converges_on_a_simulated_pull():
    """One tendon plus the base wrench (both from the model, noise-free, an out-of-plane
    start error): the fused EKF converges to the true tip, no worse than the tendon alone."""
    m = GVSModel(preset("paper-1tendon"), "ky=1,kz=1,ex=0", Loads(gravity=(0.0, 0.0, -9.81)))
    sim = simulate(m, 1.0, lambda t: np.array([-1.0 - 0.5 * np.sin(6 * t)]), dt_out=0.01, rtol=1e-8, atol=1e-10)
    bw = BaseWrench(m, inertia=False)
    meas = Stack([TendonLengths(m), bw])
    Y = np.array([np.r_[y, (bw.set_input(u), bw.h(np.r_[q, qd]))[1]]
                  for y, u, q, qd in zip(sim.y_a, sim.u_a, sim.q, sim.qdot, strict=True)])
    x0 = np.zeros(2 * m.n)
    x0[1] = 0.8                                                       # wrong out-of-plane bend
    errs = {}
    for name, mm, y in (("tendons", None, sim.y_a), ("fused", meas, Y)):
        est = make_estimator("ekf", m, x0, measurement=mm)
        r = est.run(sim.t, y, sim.u_a)
        errs[name] = np.linalg.norm(r.tip()[-20:] - sim.tip[-20:], axis=1).mean()
    assert errs["fused"] <= 1.05 * errs["tendons"]
    assert errs["fused"] < 2e-3 * L


def test_cli_observability_and_estimate_with_sensors(tmp_path, capsys):
    """``observability --sensors``: one in-plane tendon misses the out-of-plane modes, the
    base wrench sees them (exit 0 instead of 1 at alpha 5); ``estimate --sensors`` runs
    on a recording with base-wrench columns and records the sensor set."""
    import json

    from tendoscope.cli import main

    base = ["observability", "--robot", "paper-1tendon", "--basis", "ky=0,kz=0", "--alpha", "5",
            "--gravity", "0,0,-9.81", "--levels", "1", "--json"]
    assert main(base) == 1
    capsys.readouterr()
    assert main(base + ["--sensors", "tendons,base-wrench"]) == 0
    d = json.loads(capsys.readouterr().out)
    s = d["states"][1]["sensors"]
    assert s["tendons"]["modes_seen"] < s["tendons+base-wrench"]["modes_seen"] == 4
    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads(gravity=(9.81, 0.0, 0.0)))
    bw = BaseWrench(m, inertia=False)
    lines = ["# gravity: 9.81, 0, 0", "t,y1,u1,tip_x,tip_y,tip_z,Fb_x,Fb_y,Fb_z,Mb_x,Mb_y,Mb_z"]
    sim = simulate(m, 0.3, lambda t: np.array([-0.5]), dt_out=0.01)
    for t, y, u, q, qd, tip in zip(sim.t, sim.y_a, sim.u_a, sim.q, sim.qdot, sim.tip, strict=True):
        w = bw.wrench(np.r_[q, qd], u)
        lines.append(f"{t:.3f},{y[0]:.9g},{u[0]:.6g},{tip[0]:.9g},{tip[1]:.9g},{tip[2]:.9g},"
                     + ",".join(f"{v:.9g}" for v in w))
    p = tmp_path / "r.csv"
    p.write_text("\n".join(lines) + "\n")
    assert main(["estimate", str(p), "--robot", "paper-1tendon", "--basis", "ky=1,ex=0",
                 "--estimator", "ekf", "--sensors", "tendons,base-wrench", "--json", "--no-progress"]) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert d["mean_tip_error_m"] < 0.01 * m.L
    assert main(["estimate", str(p), "--robot", "paper-1tendon", "--sensors", "sonar"]) == 2
    assert "sensors: got 'sonar'" in capsys.readouterr().err


def _plane_angle_deg(tangent):
    return float(np.degrees(np.arctan2(tangent[2], tangent[0])))


def test_plant_tip_frame_is_the_tip_not_the_last_element():
    """The plant's tip orientation (the IMU's frame) against the closed form of a uniform rod
    bent by a tendon at a constant offset d: a circular arc of curvature ``T d / EI``, tip
    angle ``L kappa`` (no gravity), and against the GVS tip frame. The last element's
    directors are the frame half an element before the tip (they read ``(L - h/2) kappa``):
    the plant IMU read them before, 8 degrees off the GVS tip at 40 elements on a tapered rod."""
    pytest.importorskip("elastica")
    import dataclasses

    from tendoscope.model.robot import Taper
    from tendoscope.plant.recordings import plant_imu
    from tendoscope.plant.rod import ElasticaPlant

    base = preset("paper-1tendon").with_law("linear")
    r, T = 0.005, 0.5
    robot = dataclasses.replace(base, rod=dataclasses.replace(base.rod, radius=Taper(r, r)))
    Lr, E = robot.rod.L, robot.rod.E
    kappa = T * r / (E * np.pi * r**4 / 4)                          # fraction-1 radial hole: d = r
    p = ElasticaPlant(robot, element_length=Lr / 20, law="linear")
    p.relax([T])
    h = Lr / 20
    assert _plane_angle_deg(p.tip_frame()[2]) == pytest.approx(np.degrees(Lr * kappa), abs=0.05)
    assert _plane_angle_deg(p.Q[2, :, -1]) == pytest.approx(np.degrees((Lr - h / 2) * kappa), abs=0.05)
    m = GVSModel(robot, "ky=4,ex=2", Loads())
    R = m.tip(solve_statics(m, [-T], raise_on_fail=True).q)[1]
    assert _plane_angle_deg(R[:, 0]) == pytest.approx(np.degrees(Lr * kappa), abs=0.05)
    # a tapered rod under gravity (the curvature grows as 1/r^3 to the tip): plant against GVS
    g = (0.0, 0.0, -9.81)
    m = GVSModel(base, "ky=6,kz=1,ex=4", Loads(gravity=g))
    R = m.tip(solve_statics(m, [-2.0], raise_on_fail=True).q)[1]
    p = ElasticaPlant(base, element_length=base.rod.L / 40, law="linear", gravity=g)
    p.relax([2.0])
    a_gvs = _plane_angle_deg(R[:, 0])
    assert _plane_angle_deg(p.tip_frame()[2]) == pytest.approx(a_gvs, abs=2.0)
    assert abs(_plane_angle_deg(p.Q[2, :, -1]) - a_gvs) > 6.0         # the old reading
    np.testing.assert_allclose(plant_imu(p, g)[:3], R.T @ np.array([0.0, 0.0, -1.0]), atol=0.03)


def test_plant_imu_from_its_own_geometry_and_rotation():
    """The PyElastica plant's own tip IMU (its tip frame and angular velocity, mapped to the
    model's axes): the straight rod, a pull at rest, and the gyro against the rotation rate
    of its own tip frame (central differences over steps of a released pull)."""
    pytest.importorskip("elastica")
    from tendoscope.model.measurement_imu import IMU_COLUMNS
    from tendoscope.plant.recordings import plant_imu
    from tendoscope.plant.rod import ElasticaPlant
    from tendoscope.setups.sensors import IMU_COLUMNS as SETUP_COLUMNS

    assert SETUP_COLUMNS == IMU_COLUMNS
    robot = preset("paper-1tendon").with_law("linear")
    g = (0.0, 0.0, -9.81)
    p = ElasticaPlant(robot, element_length=robot.rod.L / 20, law="linear", gravity=g)
    np.testing.assert_allclose(plant_imu(p, g), [0, 0, -1, 0, 0, 0], atol=1e-12)   # straight
    p.relax([2.0])
    a = plant_imu(p, g)
    assert a[0] < -0.5                                               # the tip turned up
    assert a[0] == pytest.approx(p.tip_frame()[2] @ np.array(g) / 9.81, abs=1e-12)
    np.testing.assert_allclose(a[3:], 0.0, atol=1e-3)                 # at rest
    h = p.dt
    p.advance(20 * h, [0.5])
    Qm = p.tip_frame()
    p.advance(h, [0.5])
    w = plant_imu(p, g)[3:]
    Q1 = p.tip_frame()
    p.advance(h, [0.5])
    Qp = p.tip_frame()
    # material-frame rate: d(Q^T)/dt = Q^T [w]x  ->  [w]x = Q (dQ^T/dt)
    S = Q1 @ ((Qp - Qm).T / (2 * h))
    w_fd = p.Q0.T @ np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2
    assert np.linalg.norm(w) > 0.1                                    # moving
    np.testing.assert_allclose(w, w_fd, rtol=0.02, atol=1e-3 * np.linalg.norm(w))


def test_static_base_wrench_against_the_plant():
    """A tendon-bent rod under gravity (the tendon internal): the model's base wrench at its
    converged statics against the PyElastica plant's own balance (the sum of its external
    loads: node masses times g at the plant's node positions), as the weight's direction
    and its moment arm (within 1 % of L)."""
    pytest.importorskip("elastica")
    from tendoscope.plant.rod import ElasticaPlant

    robot = preset("paper-1tendon").with_law("linear")
    g = np.array([0.0, 0.0, -9.81])
    m = GVSModel(robot, "ky=6,ex=4", Loads(gravity=tuple(g)))
    q = solve_statics(m, [-2.0], raise_on_fail=True).q
    w = BaseWrench(m).wrench(np.r_[q, np.zeros(m.n)], [-2.0])
    p = ElasticaPlant(robot, element_length=robot.rod.L / 40, law="linear", gravity=tuple(g))
    p.relax([2.0])
    f = p.mass[1:, None] * g[None, :]            # node weights, without the clamp's ghost node
    x = p.positions()
    F_p, M_p = f.sum(0), np.cross(x, f).sum(0)
    # the plant lumps 2.8 % more mass on this taper (its element volumes); compare the
    # weight's line of action: moment per unit weight [m], the centre of mass's arm
    np.testing.assert_allclose(w[:3] / np.linalg.norm(w[:3]), F_p / np.linalg.norm(F_p), atol=1e-9)
    arm_m, arm_p = w[3:] / np.linalg.norm(w[:3]), M_p / np.linalg.norm(F_p)
    assert abs(arm_p[1]) > 0.05 * robot.rod.L                         # a real moment arm
    np.testing.assert_allclose(arm_m, arm_p, atol=0.01 * robot.rod.L)


@pytest.mark.parametrize("moment", [False, True])
def test_estimated_tip_load_enters_the_base_wrench(moment):
    """With ``--load tip``, the estimated load is part of the predicted base wrench: ``h`` of
    the augmented system equals the wrench of the model with that load as a known load (the
    independent known-load path), and ``H`` (its q, qdot and load columns) matches central
    differences of ``h`` over the augmented state."""
    from tendoscope.estimation.filtering import GVSSystem
    from tendoscope.estimation.load import LoadAugmentation

    g = (0.0, 0.0, -9.81)
    m = GVSModel(ROBOT, "ky=2,kz=2,ex=1", Loads(gravity=g))
    load = LoadAugmentation(m, moment=moment, components=(["Fx@0.25m", "Fy@0.25m", "Fz@0.25m"]
                                                          + (["My@0.25m"] if moment else [])))
    bw = BaseWrench(m, sign=-1, feedthrough=0.3, inertia=False, bias=np.arange(6) * 0.01)
    ua = np.array([-1.0, -0.5, 0.0])
    bw.set_input(ua)
    sysm = GVSSystem(m, load, Stack([TendonLengths(m), bw]))
    rng = np.random.default_rng(3)
    x = np.r_[_state(m, 1, 0.3), rng.normal(size=load.n_w) * ([0.3, -0.2, 0.5] + ([0.05] if moment else []))]
    w_full = load.full_load(x[2 * m.n:])
    known = BaseWrench(load.load_model, sign=-1, feedthrough=0.3, inertia=False, bias=bw.bias)
    known.set_input(ua, load.u_e(None, x[2 * m.n:]))
    assert np.abs(w_full).max() > 0.1
    np.testing.assert_allclose(sysm.h(x)[m.n_a:], known.h(x[:2 * m.n]), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sysm.h(x)[:m.n_a], m.tendons(x[:m.n])[1], atol=1e-15)
    H = sysm.H(x)
    H_fd = _fd(sysm.h, x)
    assert np.abs(H[m.n_a:, 2 * m.n:]).max() > 0.1                   # the load columns are there
    np.testing.assert_allclose(H, H_fd, atol=1e-7 * np.abs(H_fd).max())
    # the UKF's batched h over sigma points carries the load's share too
    X = x + rng.normal(size=(5, x.size)) * 1e-2
    np.testing.assert_allclose(sysm.h_many(X), [sysm.h(xp) for xp in X], rtol=1e-12, atol=1e-14)
    # the SDRE's output rows carry the same load columns
    C = load.sdc(x, ua, None, measurement=sysm.measurement).C
    np.testing.assert_allclose(C[:, 2 * m.n:], H[:, 2 * m.n:], rtol=1e-12, atol=1e-15)


def test_base_wrench_input_is_validated_before_the_kernels():
    """``BaseWrench.set_input`` checks the actuator forces (a NaN tension used to be accepted,
    and ``H`` then failed inside numpy instead of with one line naming ``u_a``)."""
    from tendoscope.errors import InputError
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.model.measurement_wrench import BaseWrench
    from tendoscope.setups import preset

    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads((0.0, 0.0, -9.81)))
    b = BaseWrench(m, inertia=True)
    for bad in ([float("nan")], [1.0, 2.0]):
        with pytest.raises(InputError, match="u_a"):
            b.set_input(bad)
    with pytest.raises(ValueError, match="shape"):
        b.H(np.zeros(2 * m.n - 1))
