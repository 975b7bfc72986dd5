"""The load-cell offset drift state (``--offset-drift``) of the SDRE, EKF and UKF on the shipped
recording of the independent PyElastica plant (docs/friction.md, "A drifting offset").

    PYTHONPATH=src python benchmarks/offset_drift_plant.py [--basis SPEC] [--estimators sdre,ekf,ukf]

Recording: ``tests/data/plant/prototype_random.csv`` (the prototype, one disk-guided tendon,
capstan friction, 40 elements, random pulls 0-7 N, 10 s, ideal load cell with 0.01 N noise).
Its force column is read again through the bench's load cell of issue 18 with
:func:`tendoscope.plant.recordings.load_cell_error` (the sensor error alone: under force
control the rod felt the same tension): gain +3 %, offset +0.06 N, offset drifting 0.04 N
over the run; and a cell drifting 10 times faster (0.4 N over the run). The observers' robot
file has the cell's calibration (``load_gain`` 1.03, ``load_offset`` 0.06), not its drift;
on the ideal-cell recording, the ideal robot file. Prints the mean tip error [mm] against the
plant's noise-free tip over the whole run and over its second half, without and with the
offset state, and the final estimated offset against the true one.

Second recording (``--sweep``): ``tests/data/plant/sweep10.csv``, a quasi-static
loading-unloading sweep of the issue-18 bench on the same plant (21 elements, hysteretic
friction, 0.5 mm/N tendon, cell gain +3 % and offset +0.06 N; ramps and holds of 0.5 s,
13 s), observed with its true robot file (``sweep10-truth.toml``), as recorded (no drift)
and with the cell's offset drifting 0.04 N or 0.4 N over the run on top. Tip error against
the recording's mocap tip (0.3 mm noise).
"""

import argparse
import json
import pathlib
import time
import warnings
from dataclasses import replace

import numpy as np

from tendoscope.experiment.recording import RecordingWarning, load_recording
from tendoscope.model.robotfile import load_robot
from tendoscope.plant.recordings import load_cell_error

DATA = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "plant"
GAIN, OFFSET = 1.03, 0.06
"""The issue-18 bench's load cell: +3 % gain, +0.06 N offset."""
DRIFTS = {"ideal cell": None, "bench cell, 0.04 N drift": 0.004, "bench cell, 0.4 N drift": 0.04}
"""Recording -> the cell's offset drift rate [N/s] (None: the ideal cell of the fixture)."""
INTENSITY = {"sdre": 1.0, "ekf": 0.02, "ukf": 0.02}
"""``--offset-drift`` per estimator: a weight for the SDRE (its Q block), a physical random-walk
intensity [N/sqrt(s)] for the filters (0.02 N/sqrt(s): 0.06 N of wander in 10 s)."""


def recordings():
    robot = load_robot(DATA / "prototype_random_robot.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(DATA / "prototype_random.csv", robot.n_tendons, robot_length=robot.rod.L)
    truth = json.loads((DATA / "prototype_random_truth.json").read_text())
    bench = robot.replace(tendons=tuple(replace(td, load_gain=GAIN, load_offset=OFFSET) for td in robot.tendons))
    out = {}
    for name, rate in DRIFTS.items():
        if rate is None:
            out[name] = (robot, rec, 0.0)
        else:
            r = replace(rec, u_a=load_cell_error(bench, rec.t, rec.u_a, rate))
            out[name] = (bench, r, rate * rec.t[-1])
    return out, np.array(truth["t_mocap"]), np.array(truth["tip_m"])


SWEEP_DRIFTS = {"sweep, no drift": 0.0, "sweep, 0.04 N drift": 0.04, "sweep, 0.4 N drift": 0.4}
"""Sweep recording -> the drift of the cell's offset over the run [N]."""


def sweep_recordings():
    robot = load_robot(DATA / "sweep10-truth.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(DATA / "sweep10.csv", robot.n_tendons, robot_length=robot.rod.L)
    ideal = robot.replace(tendons=tuple(replace(td, load_gain=1.0, load_offset=0.0) for td in robot.tendons))
    out = {}
    for name, d_end in SWEEP_DRIFTS.items():
        # the recorded column already holds g T + o; the drift adds r t (load_cell_error of an ideal cell)
        rate = d_end / rec.t[-1]
        out[name] = (robot, replace(rec, u_a=load_cell_error(ideal, rec.t, rec.u_a, rate)), d_end)
    return out


def tip_errors(run, t_moc, tip):
    """Mean tip error [m] over the run and over its second half, at the mocap times."""
    est = run.tip()
    e = np.array([np.linalg.norm(est[np.searchsorted(run.t, t, side="right") - 1] - p)
                  for t, p in zip(t_moc, tip, strict=True)])
    return float(e.mean()), float(e[t_moc > t_moc[-1] / 2].mean())


def main():
    from tendoscope.estimation.setup import ObserverSettings, build_observer

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--basis", default=None, help="observer basis (default: the default observer basis)")
    ap.add_argument("--estimators", default="sdre,ekf,ukf")
    ap.add_argument("--sweep", action="store_true", help="the sweep recording instead of the random pulls")
    a = ap.parse_args()
    if a.sweep:
        recs = sweep_recordings()
    else:
        recs, t_moc, tip = recordings()
    print(f"{'recording':28s} {'est':5s} {'off: mean/2nd half':>19s} {'on: mean/2nd half':>18s}  final offset (true)")
    for name, (robot, rec, d_end) in recs.items():
        if a.sweep:
            t_moc, tip = rec.t, rec.tip
        for est in a.estimators.split(","):
            res = []
            for od in (None, INTENSITY[est]):
                s = ObserverSettings(estimator=est, basis=a.basis, x0="statics", offset_drift=od)
                obs = build_observer(robot, s, rec.gravity, u_a0=rec.u_a[0], recording=rec)
                w0 = time.perf_counter()
                run = obs.estimator.run(rec.t, rec.y_a, rec.u_a)
                res.append((tip_errors(run, t_moc, tip), run, time.perf_counter() - w0))
            (e0, h0), _, _ = res[0]
            (e1, h1), run1, w1 = res[1]
            print(f"{name:28s} {est:5s} {e0 * 1e3:8.2f} /{h0 * 1e3:6.2f} mm {e1 * 1e3:7.2f} /{h1 * 1e3:6.2f} mm"
                  f"  {run1.load[-1, 0] - (OFFSET if robot.tendons[0].load_offset else 0.0):+.4f} N ({d_end:.4f})"
                  f"  [{w1:.1f} s]", flush=True)


if __name__ == "__main__":
    main()
