"""Calibrate how the CRL bench's tendon tensions reach its base force/torque sensor
(docs/fusion.md; the matrix ``CRL_TENSION_FEEDTHROUGH`` of ``setups/crl.py``).

For each development plane run, the tendons-only EKF (equivalent rod of docs/real-robot.md,
basis ky=2,kz=2,ex=0) gives the shape; the base wrench the rod alone puts on the base at that
shape (gravity, quasi-static, no tendon term) is subtracted from the measured wrench, and the
rest is fitted by least squares on the active pair's tensions (with an intercept):
``plane_x`` gives the columns of tendons 1 and 3, ``plane_y`` those of 2 and 4. The circle run
is left for checking. Prints the 6 x 4 matrix in the rod-on-base sign [N/N, N m/N].

    PYTHONPATH=src python benchmarks/crl_wrench_calibration.py [WORK_DIR]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crl_before as cb  # noqa: E402

from tendoscope.estimation.registry import make_estimator  # noqa: E402
from tendoscope.experiment.recording import load_recording, measurement_readings  # noqa: E402
from tendoscope.model.gvs import GVSModel, Loads  # noqa: E402
from tendoscope.model.measurement_wrench import BaseWrench  # noqa: E402
from tendoscope.model.robotfile import resolve_robot  # noqa: E402
from tendoscope.setups import crl as C  # noqa: E402


def main() -> int:
    work = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="crl-wrench-"))
    work.mkdir(parents=True, exist_ok=True)
    robot_path = work / "crl-eq.toml"
    cb.equivalent_robot(robot_path, C.CRL_AUTHORS_EI, 0.0)
    robot = resolve_robot(str(robot_path))
    G = np.zeros((6, robot.n_tendons))
    for run, cols in (("plane_x_angle_150_speed_1", [0, 2]), ("plane_y_angle_150_speed_1", [1, 3])):
        csv = work / f"{run}.csv"
        subprocess.run([sys.executable, "-m", "tendoscope", "convert", "crl", str(cb.data_dir() / "20260127" / run),
                        "-o", str(csv), "--overwrite", "--mocap-delay", "auto"], check=True, capture_output=True)
        rec = load_recording(str(csv), robot.n_tendons, robot_length=robot.rod.L)
        m = GVSModel(robot, "ky=2,kz=2,ex=0", Loads(gravity=tuple(rec.gravity)))
        bw = BaseWrench(m, sign=1, feedthrough=0.0, inertia=False)
        Y = measurement_readings(rec, bw) * C.CRL_BASE_WRENCH_SIGN       # rod-on-base sign
        r = make_estimator("ekf", m).run(rec.t, rec.y_a, rec.u_a)
        P = np.array([bw.h(x) for x in np.c_[r.q, r.qdot]])
        T = -rec.u_a
        A = np.c_[np.ones(len(T)), T[:, cols]]
        for j in range(6):
            c = np.linalg.lstsq(A, Y[:, j] - P[:, j], rcond=None)[0]
            G[j, cols] = c[1:]
    np.set_printoptions(suppress=True)
    print(np.round(G, 4))
    print(", ".join(f"{v:.4g}" for v in np.round(G, 4).ravel()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
