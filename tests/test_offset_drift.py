"""A drifting load-cell offset estimated by the SDRE observer, the EKF and the UKF (issue 18,
item 3; estimation/offset.py).

The first tests are algorithm checks, not physics checks: the run is simulated with
tendoscope's own GVS model on the observer's own basis (an inverse crime by design), so that
the one thing that differs between the plant and the observer is the drifting offset.
``test_offset_state_on_independent_plant_data`` is the physics check, on the shipped
recording of the independent PyElastica plant with a drifting load cell."""

import pathlib

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation.setup import ObserverSettings, build_observer
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot
from tendoscope.simulation.simulate import simulate

DRIFT = 0.04   # [N] linear drift of the load cell's offset over the run


def _tension(t):
    """Actuator force [N]: a tension between 0.7 and 4.3 N."""
    return np.array([-(2.5 + 1.2 * np.sin(2 * np.pi * 0.4 * t) + 0.6 * np.sin(2 * np.pi * 1.1 * t))])


@pytest.fixture(scope="module")
def case():
    rob = prototype_robot()
    m = GVSModel(rob, "ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    sim = simulate(m, 6.0, u_a=_tension, dt_out=0.01)
    u = np.array([_tension(t) for t in sim.t])
    y = np.array([m.tendons(q)[1] for q in sim.q])
    d = DRIFT * sim.t / sim.t[-1]
    u_read = u - d[:, None]            # the cell reads T + d: u_read = -(T + d)
    tip = np.array([m.tip(q)[0] for q in sim.q])
    return rob, m, sim.t, y, u_read, d, tip


def _run(case, offset_drift, estimator="sdre"):
    rob, m, t, y, u_read, d, tip = case
    obs = build_observer(rob, ObserverSettings(estimator=estimator, offset_drift=offset_drift, x0="statics"),
                         model=m, u_a0=u_read[0])
    run = obs.estimator.run(t, y, u_read)
    half = t > t[-1] / 2
    return run, float(np.linalg.norm(run.tip() - tip, axis=1)[half].mean())


def test_offset_state_tracks_a_linear_drift_and_lowers_the_tip_error(case):
    d = case[5]
    run0, e0 = _run(case, None)
    run1, e1 = _run(case, 1.0)
    print(f"tip error, second half: {e0 * 1e3:.3f} mm without, {e1 * 1e3:.3f} mm with the offset state; "
          f"final offset {run1.load[-1, 0]:.4f} N (true {d[-1]:.4f} N)")
    assert run0.load is None and run1.load_labels == ["offset1"]
    assert abs(run1.load[-1, 0] - d[-1]) < 0.3 * DRIFT          # measured: 8 %
    assert e1 < 0.5 * e0                                          # measured: 0.13 mm against 1.04 mm
    assert run1.status[-1] == "ok"


def test_offset_drift_settings_are_validated():
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(InputError, match="offset_drift"):
            ObserverSettings(offset_drift=bad)
    for est in ("sdre", "ekf", "ukf"):        # one line that says why, for every estimator
        with pytest.raises(InputError, match="load_points.*same static map"):
            ObserverSettings(estimator=est, offset_drift=1.0, load_points=(0.25,))
    assert ObserverSettings(estimator="ukf", offset_drift=0.02).offset_drift == 0.02
    assert "offset_drift" not in ObserverSettings().record()


def test_offset_augmentation_pbh_and_static_map(case):
    """The augmented pair is detectable on the one-tendon prototype; the static offset-to-output
    map is the tendon-space compliance, checked against a finite difference of the statics."""
    from tendoscope.estimation.offset import OffsetAugmentation
    from tendoscope.simulation.statics import solve_statics

    m = case[1]
    aug = OffsetAugmentation(m, 1.0)
    assert aug.pbh.detectable and aug.nx == 2 * m.n + 1
    O = aug.output_map()
    dT = 0.05   # [N]: the offset d adds d / g to u_a
    y1 = m.tendons(solve_statics(m, np.array([dT])).q)[1]
    y0 = m.tendons(solve_statics(m, np.array([0.0])).q)[1]
    assert O[0, 0] == pytest.approx((y1[0] - y0[0]) / dT, rel=0.05)


def test_cli_estimate_offset_drift_columns_and_errors(case, tmp_path, capsys):
    import json

    from tendoscope.cli import main
    from tendoscope.model.robotfile import dump_robot

    rob, _m, t, y, u_read, d, _tip = case
    robot = tmp_path / "proto.toml"
    robot.write_text(dump_robot(rob))
    rec = tmp_path / "rec.csv"
    rec.write_text("t,y1,u1\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(t, y[:, 0], u_read[:, 0],
                                                                                  strict=True)))
    base = ["estimate", str(rec), "--robot", str(robot), "--basis", "ky=3,ex=1", "--no-progress",
            "--gravity", ",".join(map(str, PROTOTYPE_GRAVITY)), "--x0", "statics"]
    out = tmp_path / "est.csv"
    assert main(base + ["--offset-drift", "1", "--out", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["load_labels"] == ["offset1"] and abs(rep["final_load"][0] - d[-1]) < 0.3 * DRIFT
    head = next(line for line in out.read_text().splitlines() if not line.startswith("#")).split(",")
    assert head[-1] == "offset1"
    assert main(base + ["--offset-drift", "0.02", "--estimator", "ekf", "--out", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["load_labels"] == ["offset1"] and abs(rep["final_load"][0] - d[-1]) < 0.3 * DRIFT
    for argv, field in ((["--offset-drift", "0"], "offset-drift"), (["--offset-drift", "x"], "offset-drift"),
                        (["--offset-drift", "1", "--estimator", "ukf", "--load", "tip"], "offset_drift")):
        assert main(base + argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"tendoscope: error: {field}"), err


def test_offset_drift_refused_where_not_detectable(case):
    """Two tendons on the same path: only the sum of their offsets changes the readings, so
    the augmented pair is not detectable (PBH) and the observer is refused with one line."""
    rob = case[0]
    twin = rob.replace(tendons=(rob.tendons[0], rob.tendons[0]))
    m = GVSModel(twin, "ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    with pytest.raises(InputError, match="offset_drift.*detectable") as e:
        build_observer(twin, ObserverSettings(offset_drift=1.0), model=m)
    assert "\n" not in str(e.value)
    build_observer(twin, ObserverSettings(), model=m)    # without the offset state: fine


@pytest.mark.parametrize("estimator", ["ekf", "ukf"])
def test_filters_offset_state_tracks_a_linear_drift(case, estimator):
    """The Kalman filters with the offset state (a physical random walk of 0.02 N/sqrt(s)) on
    the same run. Measured: EKF 0.688 mm without, 0.058 mm with, final 0.0375 N of 0.0400 N;
    UKF 0.681 and 0.054 mm, 0.0374 N (the UKF's run without the state is not repeated here)."""
    d = case[5]
    e0 = _run(case, None, estimator)[1] if estimator == "ekf" else 0.68e-3
    run1, e1 = _run(case, 0.02, estimator)
    print(f"{estimator}: {e1 * 1e3:.3f} mm with the offset state; final {run1.load[-1, 0]:.4f} N")
    assert run1.load_labels == ["offset1"]
    assert abs(run1.load[-1, 0] - d[-1]) < 0.3 * DRIFT
    assert e1 < 0.5 * e0
    assert np.all(run1.status == "ok")


def test_offset_filter_system_against_the_model(case):
    """The filters' system of [q, qdot, d]: f is the model's at the true force u_a + d / g
    (checked against the model's own dynamics), every sigma-point row of f_many equals f, the
    Jacobian's offset column equals central differences of f (M^-1 Ba / g) and
    linearise gives the same J, f and input change; the state block of J is the model's
    linearisation at the true force; the readings do not depend on d."""
    from dataclasses import replace

    from tendoscope.estimation.offset import OffsetAugmentation

    rob = case[0]
    rob = rob.replace(tendons=(replace(rob.tendons[0], load_gain=1.03, load_offset=0.06),))
    m = GVSModel(rob, "ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    sysm = OffsetAugmentation(m, 0.02).filter_system()
    rng = np.random.default_rng(1)
    n2 = 2 * m.n
    x = np.r_[0.3 * rng.standard_normal(m.n), 0.1 * rng.standard_normal(m.n), 0.2]
    ua, ua1 = np.array([-2.0]), np.array([-2.5])
    f = sysm.f(x, ua)
    assert np.allclose(f[:n2], m.system.dynamics(0.0, x[:n2], ua + 0.2 / 1.03), rtol=1e-12, atol=1e-12)
    assert f[n2] == 0.0
    X = x + 0.05 * rng.standard_normal((5, sysm.nx))
    F = sysm.f_many(X, ua)
    assert np.allclose(F, [sysm.f(xi, ua) for xi in X], rtol=1e-10, atol=1e-9)
    J = sysm.jacobian(x, ua)
    eps = 1e-6
    fd = np.array([(sysm.f(x + eps * e, ua) - sysm.f(x - eps * e, ua)) / (2 * eps) for e in np.eye(sysm.nx)]).T
    assert np.allclose(J[:, n2:], fd[:, n2:], rtol=1e-6, atol=1e-6)          # the offset column, exact
    assert np.allclose(J[:n2, :n2], m.system.jacobian(0.0, x[:n2], ua + 0.2 / 1.03), rtol=1e-12, atol=1e-12)
    J2, f0, df = sysm.linearise(x, ua, None, ua1, None)
    assert np.allclose(J2, J) and np.allclose(f0, f, rtol=1e-10, atol=1e-10)
    assert np.allclose(df, sysm.f(x, ua1) - f, rtol=1e-9, atol=1e-9)
    H = sysm.H(x)
    assert H.shape == (1, sysm.nx) and not np.any(H[:, n2:])
    assert np.allclose(sysm.h(x), m.tendons(x[:m.n])[1])


PLANT = pathlib.Path(__file__).parent / "data" / "plant"
PLANT_DRIFT = 0.04   # [N/s]: the cell's offset drifts by 0.4 N over the 10 s recording


@pytest.fixture(scope="module")
def plant_case():
    """The shipped recording of the independent PyElastica plant (prototype, 40 elements, 10 s
    of random pulls 0-7 N, ideal load cell) and the same run read through a cell with the
    issue-18 bench's gain (+3 %) and offset (+0.06 N) whose offset drifts by 0.4 N
    (plant.recordings.load_cell_error); the observer of the drifting cell knows its gain and
    offset (the robot file), not the drift. The default observer basis, built once."""
    import json
    import warnings
    from dataclasses import replace

    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.model.robotfile import load_robot
    from tendoscope.plant.recordings import load_cell_error
    from tendoscope.setups.bases import default_observer_basis
    from tendoscope.simulation.basis_fit import resolve_basis

    robot = load_robot(PLANT / "prototype_random_robot.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(PLANT / "prototype_random.csv", 1, robot_length=robot.rod.L)
    truth = json.loads((PLANT / "prototype_random_truth.json").read_text())
    bench = robot.replace(tendons=(replace(robot.tendons[0], load_gain=1.03, load_offset=0.06),))
    drifting = replace(rec, u_a=load_cell_error(bench, rec.t, rec.u_a, PLANT_DRIFT))
    basis = resolve_basis(default_observer_basis(robot), robot, rec.gravity)
    models = {k: GVSModel(r, basis, Loads(gravity=rec.gravity)) for k, r in (("ideal", robot), ("bench", bench))}
    return {"ideal": (models["ideal"], rec), "bench": (models["bench"], drifting),
            "truth": (np.array(truth["t_mocap"]), np.array(truth["tip_m"]))}


def _plant_run(plant_case, key, estimator, offset_drift):
    m, rec = plant_case[key]
    t_moc, tip = plant_case["truth"]
    obs = build_observer(m.robot, ObserverSettings(estimator=estimator, offset_drift=offset_drift, x0="statics"),
                         model=m, u_a0=rec.u_a[0])
    run = obs.estimator.run(rec.t, rec.y_a, rec.u_a)
    est = run.tip()[np.searchsorted(run.t, t_moc, side="right") - 1]
    return run, float(np.linalg.norm(est - tip, axis=1).mean())


@pytest.mark.parametrize("estimator,intensity", [("ekf", 0.02)])   # the SDRE: 0.372 N (benchmark)
def test_offset_state_on_independent_plant_data(plant_case, estimator, intensity):
    """Physics the estimators did not write. The offset state reads the cell's drift: the final
    estimated drift on the drifting recording minus that on the ideal-cell recording is the
    true 0.4 N (the observer model's own static bias, the same in both runs, cancels; measured
    0.372 N SDRE, 0.381 N EKF), and the absolute estimate is the drift plus that bias (about
    -0.2 N: see docs/friction.md, the offset state cannot tell the model's static tendon-length
    error from a cell offset). The tip errors with and without the state:
    benchmarks/offset_drift_plant.py, docs/friction.md."""
    run_i, e_i = _plant_run(plant_case, "ideal", estimator, intensity)
    run_b, e_b = _plant_run(plant_case, "bench", estimator, intensity)
    d_i = run_i.load[-1, 0]
    d_b = run_b.load[-1, 0] - 0.06            # the drift: estimate minus the calibrated offset
    print(f"{estimator}: mean tip error {e_i * 1e3:.2f} mm (ideal cell), {e_b * 1e3:.2f} mm (drifting cell); "
          f"final drift {d_b:+.4f} N, ideal {d_i:+.4f} N")
    true = PLANT_DRIFT * run_b.t[-1]
    assert abs((d_b - d_i) - true) < 0.15 * true
    assert np.all(run_b.status == "ok") and np.all(np.isfinite(run_b.load))


def test_plant_load_cell_error_and_its_correction():
    """The plant's cell reads T_read = g T + o + r t (u_read = g u - o - r t); the estimators'
    correction with the robot file's g, o gives back u - r t / g: the drift alone is left,
    with the sign the offset state estimates (the cell reads more tension, d > 0)."""
    from dataclasses import replace

    from tendoscope.estimation.tendon_effects import LoadCellCorrection
    from tendoscope.plant.recordings import load_cell_error

    rob = prototype_robot()
    bench = rob.replace(tendons=(replace(rob.tendons[0], load_gain=1.03, load_offset=0.06),))
    t = np.array([0.0, 5.0, 10.0])
    u = np.array([[-1.0], [-3.0], [-7.0]])
    u_read = load_cell_error(bench, t, u, 0.004)
    assert np.allclose(-u_read[:, 0], 1.03 * np.array([1.0, 3.0, 7.0]) + 0.06 + 0.004 * t)
    corr = LoadCellCorrection(np.array([1.03]), np.array([0.06]))
    back = np.array([corr(v) for v in u_read])
    assert np.allclose(back[:, 0], u[:, 0] - 0.004 * t / 1.03)
    assert np.array_equal(load_cell_error(rob, t, u), u)        # ideal cell, no drift
    with pytest.raises(InputError, match="load_drift"):
        load_cell_error(bench, t, u, float("nan"))


@pytest.fixture(scope="module")
def sweep_case():
    """The shipped quasi-static sweep of the issue-18 bench on the independent plant
    (``tests/data/plant/sweep10.csv``: hysteretic friction, 0.5 mm/N tendon, cell gain +3 %
    and offset +0.06 N; 13 s of ramps and holds) with its true robot file, and the same run
    with the cell's offset drifting 0.4 N over the run on top."""
    import warnings
    from dataclasses import replace

    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(PLANT / "sweep10-truth.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(PLANT / "sweep10.csv", 1, robot_length=robot.rod.L)
    drifting = replace(rec, u_a=rec.u_a - 0.4 * (rec.t / rec.t[-1])[:, None])   # T_read + 0.4 t / t_end
    obs = build_observer(robot, ObserverSettings(x0="statics"), rec.gravity, u_a0=rec.u_a[0], recording=rec)
    return obs.model, rec, drifting


def _sweep_run(sweep_case, rec, estimator, offset_drift):
    m = sweep_case[0]
    obs = build_observer(m.robot, ObserverSettings(estimator=estimator, offset_drift=offset_drift, x0="statics"),
                         model=m, u_a0=rec.u_a[0])
    run = obs.estimator.run(rec.t, rec.y_a, rec.u_a)
    return run, float(np.nanmean(np.linalg.norm(run.tip() - rec.tip, axis=1)))


def test_offset_state_on_a_plant_sweep_with_the_true_robot(sweep_case):
    """Physics the estimators did not write, with a model that matches the plant well (slow
    sweep, true robot file): the SDRE's offset state reads the cell's 0.4 N drift (final
    0.436 N measured) and takes the mean tip error from 11.9 mm back to 1.75 mm; on the
    recording without drift it does not make the estimate worse (1.98 -> 1.59 mm measured; the
    EKF: 8.50 -> 2.13 mm and 2.32 -> 1.92 mm, benchmarks/offset_drift_plant.py --sweep)."""
    _m, rec, drifting = sweep_case
    run_d0, e_d0 = _sweep_run(sweep_case, drifting, "sdre", None)
    run_d1, e_d1 = _sweep_run(sweep_case, drifting, "sdre", 1.0)
    _, e_n0 = _sweep_run(sweep_case, rec, "sdre", None)
    _, e_n1 = _sweep_run(sweep_case, rec, "sdre", 1.0)
    d = run_d1.load[-1, 0] - 0.06
    print(f"sweep, SDRE: drifting cell {e_d0 * 1e3:.2f} -> {e_d1 * 1e3:.2f} mm (final drift {d:.3f} N), "
          f"no drift {e_n0 * 1e3:.2f} -> {e_n1 * 1e3:.2f} mm")
    assert abs(d - 0.4) < 0.08     # measured 0.436 N: the model's own bias reads +0.035 N without drift
    assert e_d1 < 0.3 * e_d0
    assert e_n1 < e_n0 + 0.3e-3


def test_plant_record_cli_refuses_a_bad_load_drift(tmp_path, capsys):
    from tendoscope.cli import main

    base = ["plant", "record", "--robot", "paper-1tendon", "--duration", "1", "--out", str(tmp_path / "r.csv")]
    for bad in ("x", "0.1,0.2", "nan"):
        assert main(base + ["--load-drift", bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("tendoscope: error: load-drift"), err
    assert not (tmp_path / "r.csv").exists()
