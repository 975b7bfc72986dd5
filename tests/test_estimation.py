"""Estimation over a recording: a short synthetic recording made here with a small plant
(tendoscope.simulation.simulate, its own basis), written and read back through the CSV format, then
estimated with a smaller observer started from the straight rod. Checked against the
plant's own trajectory: finite estimates, the documented JSON keys, an error that falls
after convergence; plus CSV output, plots, and the shipped example."""

import argparse
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tendoscope.cli import experiment as cli_experiment
from tendoscope.experiment.evaluation import convergence_time, estimate_recording, write_estimates
from tendoscope.experiment.recording import (
    Recording,
    RecordingWarning,
    load_recording,
    save_recording,
)
from tendoscope.experiment.synthetic import EXAMPLE_FILES, data_path, example_path
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robotfile import save_robot
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics

ROBOT = prototype_robot(n_disks=5)
PLANT = "ky=3,ex=0"
OBS = "ky=2,ex=0"
DURATION = 3.0
JSON_KEYS = {"samples", "skipped_samples", "mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m",
             "convergence_time_s", "real_time_ratio"}


def tension(t):
    return 1.5 + 0.6 * np.sin(2.5 * t)


@pytest.fixture(scope="module")
def recording_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("est")
    m = GVSModel(ROBOT, PLANT, Loads(gravity=PROTOTYPE_GRAVITY))
    u = lambda t: np.array([-tension(t)])  # noqa: E731
    q0 = solve_statics(m, u(0.0)).q
    sim = simulate(m, DURATION, u_a=u, x0=np.concatenate([q0, 0 * q0]), dt_out=1 / 900)
    assert sim.success
    ia, im = np.arange(0, len(sim.t), 9), np.arange(0, len(sim.t), 10)     # 100 Hz, 90 Hz
    rng = np.random.default_rng(3)
    rec = Recording(ia / 900, sim.y_a[ia], sim.u_a[ia] + rng.normal(0, 0.01, (len(ia), 1)),
                    im / 900, sim.tip[im] + rng.normal(0, 3e-4, (len(im), 3)),
                    metadata={"gravity": "0, 0, -9.81"})
    p = d / "rec.csv"
    save_recording(p, rec)
    save_robot(ROBOT, d / "robot.toml")
    return p, sim


@pytest.fixture(scope="module")
def report(recording_file):
    p, _ = recording_file
    rec = load_recording(p, 1, robot_length=ROBOT.rod.L)
    model = GVSModel(ROBOT, OBS, Loads(gravity=rec.gravity))
    return estimate_recording(rec, model)


def own_tip_errors(report, path):
    """The tip errors recomputed here from the report's per-sample estimates and the
    recording's ground truth (read again from the file), with a hand-written linear
    interpolation in time: ``(truth_t, e)``."""
    rec = load_recording(path, 1, robot_length=ROBOT.rod.L)
    t, tip = report.t, report.tip
    tt, meas = rec.truth_t, rec.truth_tip
    keep = (tt >= t[0]) & (tt <= t[-1])
    tt, meas = tt[keep], meas[keep]
    e = np.empty(len(tt))
    for j, tj in enumerate(tt):
        i = min(int(np.searchsorted(t, tj, side="right")) - 1, len(t) - 2)
        w = (tj - t[i]) / (t[i + 1] - t[i])
        p_hat = (1.0 - w) * tip[i] + w * tip[i + 1]
        e[j] = np.sqrt(np.sum((p_hat - meas[j]) ** 2))
    return tt, e


def test_estimates_are_finite_and_converge(report, recording_file):
    p, sim = recording_file
    assert report.samples == int(round(DURATION * 100)) + 1
    assert np.all(np.isfinite(report.q)) and np.all(np.isfinite(report.qdot))
    assert np.all(np.isfinite(report.tip))
    assert set(report.status) == {"ok"}
    # error against the plant's noise-free tip (independent of the recording's mocap)
    est = np.stack([np.interp(sim.t, report.t, report.tip[:, k]) for k in range(3)], axis=1)
    e = np.linalg.norm(est - sim.tip, axis=1)
    assert e[0] > 0.03                       # the observer starts straight, the robot is bent
    late = sim.t > DURATION - 1.0
    # measured: mean 8.0 mm, max 11.8 mm over the last second (observer ky=2 vs plant ky=3)
    assert e[late].mean() < 0.02 and e[late].max() < 0.03
    # the report's metrics against the errors recomputed here
    tt, e_own = own_tip_errors(report, p)
    assert len(report.tip_error) == len(tt) == 271        # 90 Hz over 3 s
    np.testing.assert_allclose(report.truth_t, tt)
    np.testing.assert_allclose(report.tip_error, e_own, rtol=1e-9, atol=1e-12)
    assert report.mean_tip_error == pytest.approx(float(np.mean(e_own)), rel=1e-9)
    assert report.rms_tip_error == pytest.approx(float(np.sqrt(np.mean(e_own**2))), rel=1e-9)
    assert report.max_tip_error == pytest.approx(float(np.max(e_own)), rel=1e-9)
    assert report.initial_tip_error == pytest.approx(float(np.max(e_own[tt <= 0.2 + 1e-12])), rel=1e-9)
    assert report.initial_tip_error > 0.03
    # measured: converged at 0.93 s below a 11.4 mm threshold (twice the late level 5.7 mm)
    tc = report.convergence_time
    assert tc is not None and 0.2 < tc < 2.0
    assert report.convergence_threshold == pytest.approx(max(2 * np.median(e_own[tt >= 1.5]), 1e-3), rel=1e-9)
    after = tt >= tc - 1e-12
    assert np.all(e_own[after & (tt < tc + 0.5)] <= report.convergence_threshold)
    assert report.mean_tip_error_converged == pytest.approx(float(np.mean(e_own[after])), rel=1e-9)
    assert report.mean_tip_error_converged < 0.015
    assert 0 < report.real_time_ratio < 5


def test_convergence_time_definition():
    t = np.arange(0, 10, 0.1)
    e = np.where(t < 1.0, 0.05, 0.002)
    e[40] = 0.02                              # one later spike does not move it
    tc, thr = convergence_time(t, e, hold=0.5)
    assert thr == pytest.approx(0.004) and tc == pytest.approx(1.0)
    e2 = e.copy()
    e2[12] = 0.05                              # a relapse shortly after: converged after it
    assert convergence_time(t, e2, hold=0.5)[0] == pytest.approx(1.3)
    # an error that does not fall does not converge
    assert convergence_time(t, np.full_like(t, 0.01))[0] is None            # constant 10 mm
    rng = np.random.default_rng(0)
    noisy = 0.01 + rng.normal(0, 3e-4, len(t))
    assert convergence_time(t, noisy)[0] is None                            # constant + noise
    assert convergence_time(t, 0.001 + 0.002 * t)[0] is None                # growing 1 -> 21 mm
    assert convergence_time(t, np.where(t < 5, 0.002, 0.03))[0] is None     # diverging
    # a final run below the threshold shorter than the hold does not count ...
    e3 = np.where(t < 1.0, 0.05, 0.002)
    k = np.arange(len(t))
    e3[(k >= 10) & ((k - 10) % 4 == 3)] = 0.02               # spikes every 0.4 s: runs of 0.3 s
    assert np.round(t[e3 == 0.02][-2:], 6).tolist() == [9.3, 9.7]   # final run 9.8 .. 9.9 s
    assert convergence_time(t, e3, hold=0.5) == (None, pytest.approx(0.004))
    # ... one that lasts the full hold does
    e4 = e3.copy()
    e4[np.isclose(t, 9.7)] = 0.002                             # final run 9.4 .. 9.9 s: 0.5 s
    assert convergence_time(t, e4, hold=0.5)[0] == pytest.approx(9.4)
    assert convergence_time(t[:0], e[:0]) == (None, None)


def test_write_estimates_csv_and_atomicity(report, tmp_path, monkeypatch):
    p = tmp_path / "est.csv"
    write_estimates(p, report)
    lines = [ln.split(",") for ln in p.read_text().splitlines() if not ln.startswith("#")]
    head, body = lines[0], lines[1:]
    n = report.model.n
    assert head == ["t", "status", *[f"q{j + 1}" for j in range(n)], *[f"qd{j + 1}" for j in range(n)],
                    "tip_x", "tip_y", "tip_z"]
    assert len(body) == report.samples
    col = {c: np.array([r[i] for r in body]) for i, c in enumerate(head)}
    np.testing.assert_allclose(col["t"].astype(float), report.t, atol=1e-6)
    np.testing.assert_allclose(col["tip_z"].astype(float), report.tip[:, 2], rtol=1e-6, atol=1e-9)
    assert set(col["status"]) == {"ok"}
    before = p.read_text()
    monkeypatch.setattr(os, "replace", lambda a, b: (_ for _ in ()).throw(OSError("no space")))
    with pytest.raises(OSError):
        write_estimates(p, report)
    assert p.read_text() == before and os.listdir(tmp_path) == ["est.csv"]


def run_cli(argv, capsys):
    parser = argparse.ArgumentParser(prog="tendoscope")
    sub = parser.add_subparsers(dest="command", required=True)
    cli_experiment.register(sub)
    args = parser.parse_args(argv)
    code = args.func(args)
    return code, capsys.readouterr()


def test_cli_estimate_json_and_plot(recording_file, report, tmp_path, capsys):
    p, _ = recording_file
    png = tmp_path / "fig.png"
    robot = str(p.parent / "robot.toml")
    code, out = run_cli(["estimate", str(p), "--robot", robot, "--basis", OBS, "--json",
                         "--no-progress", "--plot", str(png)], capsys)
    assert code == 0
    d = json.loads(out.out)
    assert JSON_KEYS <= set(d)
    assert d["samples"] == report.samples and d["skipped_samples"] == 0
    assert d["mean_tip_error_m"] == pytest.approx(report.mean_tip_error, rel=1e-9)
    assert d["basis"] == OBS and d["robot"] == "prototype"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # human output, with units
    code, out = run_cli(["estimate", str(p), "--robot", robot, "--basis", OBS, "--no-progress"], capsys)
    assert code == 0 and "mm" in out.out and "real-time ratio" in out.out


def test_no_ground_truth_gives_null_errors(recording_file, tmp_path, capsys):
    _, sim = recording_file
    rec = Recording(sim.t[::9], sim.y_a[::9], sim.u_a[::9])
    p = tmp_path / "notruth.csv"
    save_recording(p, rec)
    code, out = run_cli(["estimate", str(p), "--basis", OBS, "--json", "--no-progress"], capsys)
    d = json.loads(out.out)
    assert code == 0 and d["mean_tip_error_m"] is None and d["max_tip_error_m"] is None
    assert d["convergence_time_s"] is None and d["samples"] == len(rec.t)


def test_wrong_tendon_count_is_an_input_error(recording_file):
    from tendoscope.errors import InputError
    from tendoscope.setups import preset

    p, _ = recording_file
    rec = load_recording(p, 1)
    with pytest.raises(InputError, match="tendon"):
        estimate_recording(rec, GVSModel(preset("paper-3tendon"), "ky=1"))


def test_physics_modules_do_not_import_matplotlib():
    code = ("import sys; import tendoscope.experiment.recording, tendoscope.experiment.evaluation, tendoscope.experiment.identify, "
            "tendoscope.experiment.synthetic, tendoscope.cli.experiment; "
            "sys.exit('matplotlib' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    assert subprocess.run([sys.executable, "-c", code], env=env).returncode == 0


def test_shipped_example_is_small_and_loads():
    total = sum(os.path.getsize(data_path(n)) for n in EXAMPLE_FILES.values())
    assert total < 1_000_000
    # the example pulls over the prototype's full range 0-7 N: near 0 N the load-cell noise
    # gives a few readings just above zero, which the reader reports and reads as slack
    with pytest.warns(RecordingWarning, match="read as zero tension"):
        rec = load_recording(example_path("recording"), 1, robot_length=0.25)
    assert rec.n_samples == 3501 and rec.sample_rate == pytest.approx(100.0)
    assert len(rec.truth_t) == 3151 and rec.marker_X == (0.125, 0.1875)
    assert rec.skipped == [] and rec.gravity == PROTOTYPE_GRAVITY
    assert np.all(rec.u_a <= 0) and rec.clipped_forces < 10
    assert -rec.u_a.min() > 6.5
