"""Calibrate how the CRL bench's tendon tensions reach its base force/torque sensor
(docs/fusion.md; the matrix ``CRL_TENSION_FEEDTHROUGH`` of ``setups/crl.py``).

For each development plane run, the tendons-only EKF with the robot (default the shipped
``crl-tdcr`` and its default observer basis) gives the shape; the base wrench the rod alone
puts on the base at that shape (gravity, quasi-static, no tendon term) is subtracted from
the measured wrench, and the rest is fitted by least squares on the active pair's tensions
(with an intercept): ``plane_x`` gives the columns of tendons 1 and 3, ``plane_y`` those of 2
and 4. The circle run is left for checking. Prints the 6 x 4 matrix in the rod-on-base sign
[N/N, N m/N], and the RMS residual of each wrench component on every run with the matrix in
``setups.crl`` and with the new one (at the same tendons-only shapes).

    PYTHONPATH=src python benchmarks/crl_wrench_calibration.py [--robot crl-tdcr] [--work DIR] [--tension-delay auto]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crl_before as cb  # noqa: E402

from tendoscope.experiment.evaluation import estimate_recording  # noqa: E402
from tendoscope.experiment.recording import load_recording, measurement_readings  # noqa: E402
from tendoscope.model.measurement_wrench import BaseWrench  # noqa: E402
from tendoscope.setups import crl as C  # noqa: E402
from tendoscope.setups import resolve_robot  # noqa: E402

RUNS = {"plane_x_angle_150_speed_1": [0, 2], "plane_y_angle_150_speed_1": [1, 3], "circle_angle_150_speed_1": None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="crl-tdcr")
    ap.add_argument("--work", default=None, help="folder for the converted runs (default: a temporary one)")
    ap.add_argument("--tension-delay", default="0", help="convert crl --tension-delay (S or auto; default 0)")
    args = ap.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix="crl-wrench-"))
    work.mkdir(parents=True, exist_ok=True)
    robot = resolve_robot(args.robot)
    G = np.zeros((6, robot.n_tendons))
    data = {}
    for run, cols in RUNS.items():
        csv = work / f"{run}{'' if args.tension_delay == '0' else '-td' + args.tension_delay}.csv"
        if not csv.exists():
            subprocess.run([sys.executable, "-m", "tendoscope", "convert", "crl", str(cb.data_dir() / "20260127" / run),
                            "-o", str(csv), "--tension-delay", args.tension_delay], check=True, capture_output=True)
        rec = load_recording(str(csv), robot.n_tendons, robot_length=robot.rod.L)
        rep = estimate_recording(rec, robot, estimator="ekf")
        m = rep.model
        bw = BaseWrench(m, sign=1, feedthrough=0.0, inertia=False)
        Y = measurement_readings(rec, bw) * C.CRL_BASE_WRENCH_SIGN       # rod-on-base sign
        P = np.array([bw.h(x) for x in np.c_[rep.q, rep.qdot]])
        T = -rec.u_a
        data[run] = (Y, P, T)
        print(f"{run}: tendons-only EKF mean tip error {rep.mean_tip_error * 1e3:.1f} mm", flush=True)
        if cols is None:
            continue
        A = np.c_[np.ones(len(T)), T[:, cols]]
        for j in range(6):
            c = np.linalg.lstsq(A, Y[:, j] - P[:, j], rcond=None)[0]
            G[j, cols] = c[1:]
    np.set_printoptions(suppress=True)
    print(np.round(G, 4))
    print(", ".join(f"{v:.4g}" for v in np.round(G, 4).ravel()))
    old = np.asarray(C.CRL_TENSION_FEEDTHROUGH, dtype=float).reshape(6, -1)
    for run, (Y, P, T) in data.items():
        for name, M in (("setups.crl", old), ("new", G)):
            r = Y - P - T @ M.T
            r -= r[:20].mean(axis=0)               # the offset at rest, as estimate_bias
            print(f"{run} {name:10s} RMS residual F [N] " + " ".join(f"{v:.3f}" for v in np.sqrt((r[:, :3] ** 2).mean(0)))
                  + "  M [N m] " + " ".join(f"{v:.4f}" for v in np.sqrt((r[:, 3:] ** 2).mean(0))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
