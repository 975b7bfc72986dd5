"""The estimators with the identified robot ``crl-tdcr`` on the CRL development runs (issue 17,
'after' tables of docs/real-robot.md), and, with ``--plot PATH``, the plot of estimate
against motion capture.

The CRL dataset (Continuum Robotics Laboratory, University of Toronto, github
aGotelli/dataset_CR_dynamics) has NO licence: this script reads it from
../shared/data/crl-tdcr (or $TENDOSCOPE_CRL_DATA), writes converted runs and estimates only
to --work (default a temporary folder; never commit them) and commits nothing. The plot
draws the dataset's motion capture: write it to a path of your own outside the repository
(atomically; the path is checked before the runs) and never commit it.

    python benchmarks/crl_after.py [--robot crl-tdcr] [--basis pod:dof=4] [--estimators sdre,ekf,ukf]
        [--filter-robot FILE] [--slack-tension auto] [--work DIR] [--plot PATH.png]
    python benchmarks/crl_after.py --plot-only --work DIR --plot PATH.png [--estimators ...]

Each estimator's basis (docs/real-robot.md, phase 3): run the script once per basis into one
``--work DIR`` (``--estimators sdre --basis pod:dof=5``, then ``--estimators ekf,ukf --basis
pod:dof=4``), then ``--plot-only``.

``--filter-robot`` gives the EKF/UKF another robot file (e.g. the same robot with eta = 0
while their prediction step cannot take the stiff damped model; docs/real-robot.md).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from crl_before import RUNS, data_dir, estimate_json  # noqa: E402


def read_estimates(path: Path):
    with open(path) as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    head, body = rows[0], rows[1:]
    i = head.index("tip_x")
    t = np.array([float(r[0]) for r in body])
    tip = np.array([[float(v) for v in r[i:i + 3]] for r in body])
    return t, tip


def plot(work: Path, runs, estimators, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tendoscope.experiment.recording import load_recording

    fig, axes = plt.subplots(len(runs), 2, figsize=(12, 3.0 * len(runs)), squeeze=False)
    colours = {"sdre": "tab:orange", "ekf": "tab:blue", "ukf": "tab:green"}
    for r, run in enumerate(runs):
        rec = load_recording(work / f"{run}.csv")
        g = np.all(np.isfinite(rec.tip), axis=1)     # mocap rows (the others are actuator-only)
        for c, (axis, label) in enumerate(((1, "tip y [mm]"), (2, "tip z [mm]"))):
            ax = axes[r, c]
            ax.plot(rec.mocap_t[g], rec.tip[g, axis] * 1e3, color="k", lw=1.8, label="motion capture")
            for est in estimators:
                f = work / f"est_{est}_{run}.csv"
                if f.exists():
                    t, tip = read_estimates(f)
                    ax.plot(t, tip[:, axis] * 1e3, color=colours.get(est), lw=0.9, label=est.upper())
            ax.set_ylabel(label)
            ax.set_title(run, fontsize=9)
            ax.grid(alpha=0.3)
        axes[r, 0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("crl-tdcr: tip estimated from tendon readings vs motion capture (base frame)", fontsize=10)
    fig.tight_layout()
    from tendoscope.plots.figures import save_figure

    save_figure(fig, out, dpi=80)   # atomically (tendoscope.fileio)
    print(f"wrote {out}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="crl-tdcr")
    ap.add_argument("--filter-robot", default=None, help="robot for the EKF/UKF (default --robot)")
    ap.add_argument("--basis", default="pod:dof=4")
    ap.add_argument("--estimators", default="sdre,ekf,ukf")
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--slack-tension", default=None)
    ap.add_argument("--mocap-delay", default="auto")
    ap.add_argument("--work", default=None, help="folder for the converted runs and estimates (not committed)")
    ap.add_argument("--plot", default=None, help="PNG of estimate vs motion capture")
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--plot-only", action="store_true", help="only redraw the plot from --work")
    a = ap.parse_args()
    if a.plot_only and not (a.work and a.plot):
        ap.error("--plot-only needs --work DIR (a folder of an earlier run) and --plot PATH")
    if a.plot:   # before the runs (minutes): a path tendoscope.fileio would refuse fails now
        from tendoscope.errors import InputError
        from tendoscope.fileio import check_output_file

        try:
            check_output_file(a.plot, "plot")
        except InputError as e:
            ap.error(str(e))
    if a.plot_only:
        plot(Path(a.work), a.runs.split(","), a.estimators.split(","), Path(a.plot))
        return 0
    work = Path(a.work or tempfile.mkdtemp(prefix="crl-after-"))
    work.mkdir(parents=True, exist_ok=True)
    D = data_dir() / "20260127"
    runs, ests = a.runs.split(","), a.estimators.split(",")
    rows = []
    for run in runs:
        rec = work / f"{run}.csv"
        if not rec.exists():
            subprocess.run([sys.executable, "-m", "tendoscope", "convert", "crl", str(D / run), "-o", str(rec),
                            "--overwrite", "--mocap-delay", a.mocap_delay], check=True)
        for est in ests:
            robot = a.filter_robot if (est != "sdre" and a.filter_robot) else a.robot
            cmd = [sys.executable, "-m", "tendoscope", "estimate", str(rec), "--robot", robot, "--basis", a.basis,
                   "--estimator", est, "--json", "--no-progress", "--out", str(work / f"est_{est}_{run}.csv"),
                   "--force"]
            if a.slack_tension:
                cmd += ["--slack-tension", a.slack_tension]
            res = estimate_json(cmd, a.timeout)
            rows.append({"run": run, "estimator": est, "robot": robot, **res})
            if "error" in res:
                print(f"| {run} | {est} | FAILED {res['error']!r} |", flush=True)
            else:
                mk = ", ".join(f"{m['mean_error_m'] * 1e3:.1f}" for m in res["marker_errors"])
                print(f"| {run} | {est.upper()} | {res['mean_tip_error_m'] * 1e3:.1f} | {res['rms_tip_error_m'] * 1e3:.1f} | "
                      f"{res['max_tip_error_m'] * 1e3:.1f} | {mk} | {res['real_time_ratio']:.3f} |", flush=True)
    (work / "after.json").write_text(json.dumps(rows))
    if a.plot:
        plot(work, runs, ests, Path(a.plot))
    return 0


if __name__ == "__main__":
    sys.exit(main())
