"""SDRE / EKF / UKF with and without unknown-load estimation (issue 10, docs/estimators.md).

    python benchmarks/bench_estimators.py                 # the comparison table (~1-3 min)
    python benchmarks/bench_estimators.py --plant OUT.csv # also the load-step run on the
        # independent PyElastica plant (tendoscope[plant]; ~10-30 min), saved to OUT.csv
        # (an existing OUT.csv is reused)

Prints markdown tables (mm, N, s, us). Update times are mean wall time per update of one
run; for the robust per-update figure use `tendoscope bench` (estimator_update_us).
"""

from __future__ import annotations

import argparse
import os
import sys


def plant_rows(path: str) -> list[dict]:
    from tendoscope.experiment.recording import load_recording, save_recording
    from tendoscope.studies.estimators import run_case
    from tendoscope.studies.loads import elastica_load_step, observer_model, settled_mask

    if not os.path.exists(path):
        rec = elastica_load_step(progress=lambda f: print(f"plant {100 * f:.0f} %", file=sys.stderr, flush=True))
        save_recording(path, rec)
    rec = load_recording(path, 3)
    case = {"name": "load-step (PyElastica)", "t": rec.t, "y_a": rec.y_a, "u_a": rec.u_a,
            "tip": rec.truth_tip, "model": observer_model(), "x0": None, "force": rec.load_truth,
            "settled": settled_mask(rec.t)}
    return [run_case(case, name, load) for name in ("sdre", "ekf", "ukf") for load in (False, True)]


def main() -> int:
    from tendoscope.studies.estimators import compare, markdown_table

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plant", metavar="CSV", help="also the PyElastica load-step recording (made if missing)")
    ap.add_argument("--plant-only", action="store_true", help="skip the simulated scenarios")
    a = ap.parse_args()
    rows = [] if a.plant_only else compare(log=lambda m: print(m, file=sys.stderr, flush=True))
    if a.plant:
        rows += plant_rows(a.plant)
    print(markdown_table(rows))
    for r in rows:
        if r["mean_load_error_N"] is not None:
            print(f"{r['scenario']} {r['estimator']}: load status {r['load_status']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
