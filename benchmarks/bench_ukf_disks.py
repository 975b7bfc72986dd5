"""Issue 17/19 (speed): the UKF on the CRL robot (``crl-tdcr``: four disk tendons with capstan
friction, spacer disks), update time per sample.

    tendoscope convert crl /work/shared/data/crl-tdcr/20260127/plane_x_angle_150_speed_1 \\
        -o /tmp/plane_x.csv --mocap-delay auto
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_ukf_disks.py /tmp/plane_x.csv [--samples 500]

Builds the estimator as ``tendoscope estimate RUN --robot crl-tdcr --estimator ukf`` does
(its defaults: ``pod:dof=4``, simplex sigma points), runs 20 warm-up updates, then times
``--samples`` updates: the CPU time per update (``time.process_time``; real-time ratio at
the run's 100 Hz = CPU time x 100) and the minimum and median wall time per update. The
sigma points go through one compiled call for ``f`` and one for ``h``
(:mod:`tendoscope.model._batch_kernels`); compare runs made back to back and note ``uptime``
(the converted run is not part of the repository: the dataset has no licence).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("recording", help="a converted CRL run (.csv, `tendoscope convert crl`)")
    ap.add_argument("--samples", type=int, default=500)
    a = ap.parse_args()
    import numpy as np

    from tendoscope.estimation.setup import build_observer
    from tendoscope.experiment.evaluation import _settings
    from tendoscope.experiment.recording import load_recording
    from tendoscope.setups import resolve_robot

    robot = resolve_robot("crl-tdcr")
    rec = load_recording(a.recording, robot.n_tendons, robot_length=robot.rod.L)
    obs = build_observer(robot, _settings(None, {"estimator": "ukf"}), rec.gravity,
                         u_a0=rec.u_a[0], recording=rec).estimator
    t, y, u = rec.t, rec.y_a, rec.u_a
    K = min(a.samples, len(t) - 20)
    for k in range(20):
        obs.update(t[k], y[k], u[k])
    wall = np.empty(K)
    c0 = time.process_time()
    for k in range(20, 20 + K):
        t0 = time.perf_counter()
        obs.update(t[k], y[k], u[k])
        wall[k - 20] = time.perf_counter() - t0
    cpu = (time.process_time() - c0) / K
    rate = 1.0 / float(np.median(np.diff(t)))
    print(f"crl-tdcr UKF ({obs.model.basis.spec}, {obs.nx} states), {K} updates: CPU {1e6 * cpu:.0f} us/update "
          f"(real-time ratio {cpu * rate:.3f} at {rate:.0f} Hz); wall min {1e6 * wall.min():.0f} us, "
          f"median {1e6 * np.median(wall):.0f} us")


if __name__ == "__main__":
    main()
