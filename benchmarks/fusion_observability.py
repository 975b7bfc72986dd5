"""Observability maps of the sensor sets (docs/fusion.md): for each robot, at the statics of
a pull, the modes of ``A + alpha I`` each sensor set makes observable (PBH test, of 2n) and
the shape coordinates the readings fix at rest (rank of dh/dq, of n). Writes
docs/fusion/observability.png and prints a Markdown table.

    PYTHONPATH=src python benchmarks/fusion_observability.py [OUT.png]
"""

from __future__ import annotations

import sys

import numpy as np

from tendoscope.estimation.observability import sensor_observability
from tendoscope.estimation.sensors import sensor_measurement
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import resolve_robot
from tendoscope.simulation.statics import solve_statics

SETS = ("tendons", "base-wrench", "imu", "tendons,base-wrench", "tendons,imu", "tendons,base-wrench,imu")
CASES = (("paper-1tendon", "ky=2,kz=2,ex=0", (0.0, 0.0, -9.81), [-2.0]),
         ("paper-3tendon", "ky=2,kz=2,ex=1", (0.0, 0.0, -9.81), [-2.0, 0.0, 0.0]),
         ("prototype", "ky=2,kz=2,ex=0", (0.0, 0.0, -9.81), [-1.0]),
         ("crl-tdcr", "ky=2,kz=2,ex=0", (9.81, 0.0, 0.0), [-2.0, 0.0, 0.0, 0.0]))


def main() -> int:
    out = sys.argv[1] if len(sys.argv) > 1 else "docs/fusion/observability.png"
    rows = []
    for name, basis, g, u in CASES:
        m = GVSModel(resolve_robot(name), basis, Loads(gravity=g))
        x = np.r_[solve_statics(m, u).q, np.zeros(m.n)]
        parts = {}
        for s in SETS:
            meas = sensor_measurement(m, s)
            parts[s] = m.system.measurement if meas is None else meas
        res = sensor_observability(m, x, parts)
        rows.append((name, basis, m.n, res))
    print("| robot (basis, 2n) | " + " | ".join(SETS) + " |")
    print("| --- " * (len(SETS) + 1) + "|")
    for name, basis, n, res in rows:
        print(f"| {name} ({basis}, {2 * n}) | " + " | ".join(
            f"{res[s]['modes_seen']} / {res[s]['static_rank']}" for s in SETS) + " |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(4.2 * len(rows), 3.8), sharey=False)
    for ax, (name, basis, n, res) in zip(axes, rows, strict=True):
        i = np.arange(len(SETS))
        ax.bar(i - 0.2, [res[s]["modes_seen"] for s in SETS], 0.4, label="modes seen (PBH, of 2n)")
        ax.bar(i + 0.2, [res[s]["static_rank"] for s in SETS], 0.4, label="shape coords fixed at rest (of n)")
        ax.axhline(2 * n, color="k", lw=0.8, ls="--")
        ax.axhline(n, color="grey", lw=0.8, ls=":")
        ax.set_xticks(i)
        ax.set_xticklabels([s.replace("tendons", "T").replace("base-wrench", "W").replace("imu", "I").replace(",", "+")
                            for s in SETS])
        ax.set_title(f"{name}\n{basis}, 2n = {2 * n}", fontsize=9)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Observability by sensor set (T tendons, W base wrench, I tip IMU), statics of a pull")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
