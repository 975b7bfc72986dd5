"""Estimation over a recording: a short synthetic recording made here with a small plant
(tendoscope.simulate, its own basis), written and read back through the CSV format, then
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

from tendoscope import cli_experiment
from tendoscope.estimation import convergence_time, estimate_recording, write_estimates
from tendoscope.experiment import EXAMPLE_FILES, PROTOTYPE_GRAVITY, data_path, example_path
from tendoscope.model import GVSModel, Loads
from tendoscope.recording import Recording, load_recording, save_recording
from tendoscope.robot import prototype_robot
from tendoscope.robotfile import save_robot
from tendoscope.simulate import simulate
from tendoscope.statics import solve_statics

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


def test_estimates_are_finite_and_converge(report, recording_file):
    _, sim = recording_file
    assert report.samples == int(round(DURATION * 100)) + 1
    assert np.all(np.isfinite(report.q)) and np.all(np.isfinite(report.qdot))
    assert np.all(np.isfinite(report.tip))
    assert set(report.status) == {"ok"}
    # error against the plant's noise-free tip (independent of the recording's mocap)
    est = np.stack([np.interp(sim.t, report.t, report.tip[:, k]) for k in range(3)], axis=1)
    e = np.linalg.norm(est - sim.tip, axis=1)
    assert e[0] > 0.03                       # the observer starts straight, the robot is bent
    late = sim.t > DURATION - 1.0
    assert e[late].mean() < 0.3 * e[0]
    # the report's own metrics agree
    assert report.tip_error[0] > 0.03
    assert report.convergence_time is not None and report.convergence_time < 2.0
    assert report.mean_tip_error_converged < report.tip_error[0]
    assert report.mean_tip_error <= report.max_tip_error
    assert report.rms_tip_error >= report.mean_tip_error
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
    assert convergence_time(t, np.full_like(t, 0.01))[0] == pytest.approx(0.0)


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
    from tendoscope.robot import preset

    p, _ = recording_file
    rec = load_recording(p, 1)
    with pytest.raises(InputError, match="tendon"):
        estimate_recording(rec, GVSModel(preset("paper-3tendon"), "ky=1"))


def test_physics_modules_do_not_import_matplotlib():
    code = ("import sys; import tendoscope.recording, tendoscope.estimation, tendoscope.identify, "
            "tendoscope.experiment, tendoscope.cli_experiment; "
            "sys.exit('matplotlib' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    assert subprocess.run([sys.executable, "-c", code], env=env).returncode == 0


def test_shipped_example_is_small_and_loads():
    total = sum(os.path.getsize(data_path(n)) for n in EXAMPLE_FILES.values())
    assert total < 1_000_000
    rec = load_recording(example_path("recording"), 1, robot_length=0.25)
    assert rec.n_samples == 3501 and rec.sample_rate == pytest.approx(100.0)
    assert len(rec.truth_t) == 3151 and rec.marker_X == (0.125, 0.1875)
    assert rec.skipped == [] and rec.gravity == PROTOTYPE_GRAVITY
    assert np.all(rec.u_a < 0)
