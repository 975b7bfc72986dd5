"""Every estimator with and without ``--load tip`` on the held-out runs of a directory.

    PYTHONPATH=src python benchmarks/heldout_eval.py DIR [--jobs 2] [--estimators sdre,ekf,ukf]
        [--basis SPEC] [--json FILE]

``DIR`` holds runs ``NAME.csv`` with ``NAME_robot.toml`` and ``NAME_truth.json``
(``benchmarks/heldout_runs.py DIR`` writes them). Every case is one ``python -m tendoscope
estimate DIR/NAME.csv --robot DIR/NAME_robot.toml --estimator E [--basis B] [--load tip]
--json --out TMP`` subprocess, the way a user runs it; at most ``--jobs`` (<= 2) at once,
``OPENBLAS_NUM_THREADS=1`` unless set.

Columns: ``status`` is the estimator's own (``status_counts`` of the CLI's JSON; the exit code
and the CLI's one-line message where it failed; "TRACEBACK" and its last line); ``mean`` is
the CLI's ``mean_tip_error_m`` (against the recording's noisy 90 Hz mocap, whole run);
``mean truth`` / ``mean late`` / ``max late`` are against the noise-free plant tip of
``NAME_truth.json``, each truth sample against the latest estimate at or before it (``--out``
file), over the whole run / at t >= ``LATE_S``; ``mean settled``: late samples, less the
``SETTLING_S`` after each switch of the load (``load_windows_s`` of the truth); ``load err`` is the CLI's
``mean_load_error_N`` (runs with a true force). ``harm`` (second table): ``mean late`` with
``--load tip`` over ``mean late`` without, per run and estimator.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

# one way to run a case and read its status, shared with the issue 19 table (a sibling script)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from issue19_table import child_env, read_tips, status_of  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LATE_S = 2.0
"""Start [s] of the 'late' window of the tip error."""
SETTLING_S = 1.0
"""[s] after each load switch excluded from ``mean settled`` (as ``studies.loads.LOAD_SETTLING_S``)."""
ESTIMATORS = ("sdre", "ekf", "ukf")


def runs_in(d: Path) -> list[str]:
    """Names of the complete runs (csv, robot, truth) in ``d``, sorted."""
    return sorted(p.stem for p in d.glob("*.csv")
                  if (d / f"{p.stem}_robot.toml").is_file() and (d / f"{p.stem}_truth.json").is_file())


def truth_errors(truth_json: Path, out_csv) -> dict:
    d = json.loads(truth_json.read_text(encoding="utf-8"))
    t_ref, tip_ref = np.asarray(d["t_mocap"], float), np.asarray(d["tip_m"], float).reshape(-1, 3)
    t, tip = read_tips(out_csv)
    k = np.searchsorted(t, t_ref, side="right") - 1
    late = (k >= 0) & (t_ref >= LATE_S)
    settled = late.copy()
    for sw in (x for w in d.get("load_windows_s", ()) for x in w):
        settled &= ~((t_ref >= sw) & (t_ref < sw + SETTLING_S))
    res = {}
    for key, keep in (("truth", k >= 0), ("late", late), ("settled", settled)):
        e = np.linalg.norm(tip[k[keep]] - tip_ref[keep], axis=1)
        fin = np.isfinite(e)
        res[f"{key}_nonfinite"] = int((~fin).sum())
        res[f"mean_{key}_m"] = float(np.mean(e[fin])) if fin.any() else None
        res[f"max_{key}_m"] = float(np.max(e[fin])) if fin.any() else None
    return res


def run_case(d: Path, key: tuple, basis: str | None, tmp: str) -> dict:
    run, est, load = key
    out = os.path.join(tmp, f"{run}-{est}-{load or 'none'}.csv")
    cmd = [sys.executable, "-m", "tendoscope", "estimate", str(d / f"{run}.csv"), "--robot",
           str(d / f"{run}_robot.toml"), "--estimator", est, "--json", "--no-progress", "--out", out, "--force"]
    if basis:
        cmd += ["--basis", basis]
    if load:
        cmd += ["--load", load]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=child_env(), cwd=ROOT)
    wall = time.perf_counter() - t0
    try:
        summary = json.loads(p.stdout)
    except ValueError:
        summary = None
    short, msg = status_of(p.returncode, p.stderr, summary)
    row = {"run": run, "estimator": est, "load": load, "rc": p.returncode, "status": short, "message": msg,
           "wall_s": wall, "command": " ".join(c for c in cmd[2:] if c not in (out, "--out", "--json",
                                                                              "--no-progress", "--force"))}
    if summary is not None:
        for k in ("basis", "n_dof", "mean_tip_error_m", "max_tip_error_m", "mean_load_error_N", "status_counts",
                  "load_status"):
            row[k] = summary.get(k)
        if os.path.exists(out):
            try:
                row.update(truth_errors(d / f"{run}_truth.json", out))
            except (ValueError, IndexError, KeyError) as exc:
                row["late_error"] = f"{type(exc).__name__}: {exc}"
    return row


def mm(v) -> str:
    return "-" if v is None else f"{1e3 * v:.2f}"


def report(rows: list[dict], runs: list[str], ests: tuple, basis: str | None) -> str:
    L = [f"# Held-out runs (`benchmarks/heldout_eval.py`), {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}", "",
         f"basis {basis or 'default'}, late window t >= {LATE_S:g} s, errors in mm against the noise-free plant tip "
         "except `mean mocap`", "",
         "| run | estimator | load | basis | DoF | status | mean mocap | mean truth | mean late | max late | "
         "mean settled | max settled | load err [N] | wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        le = r.get("mean_load_error_N")
        L.append(f"| {r['run']} | {r['estimator']} | {r['load'] or '-'} | `{r.get('basis') or basis or 'default'}` | "
                 f"{r.get('n_dof') or '-'} | {r['status']} | {mm(r.get('mean_tip_error_m'))} | "
                 f"{mm(r.get('mean_truth_m'))} | {mm(r.get('mean_late_m'))} | {mm(r.get('max_late_m'))} | "
                 f"{mm(r.get('mean_settled_m'))} | {mm(r.get('max_settled_m'))} | "
                 f"{'-' if le is None else f'{le:.3f}'} | {r['wall_s']:.0f} |")
    by = {(r["run"], r["estimator"], r["load"]): r for r in rows}
    L += ["", "`--load tip` against no load: mean late [mm] (ratio)", "",
          "| run | " + " | ".join(ests) + " |", "|---|" + "---|" * len(ests)]
    for run in runs:
        cells = []
        for e in ests:
            a, b = by.get((run, e, None), {}).get("mean_late_m"), by.get((run, e, "tip"), {}).get("mean_late_m")
            cells.append("-" if a is None or b is None else f"{1e3 * a:.2f} -> {1e3 * b:.2f} ({b / a:.2f}x)")
        L.append(f"| {run} | " + " | ".join(cells) + " |")
    msgs = [r for r in rows if r["message"]]
    if msgs:
        L += ["", "Messages:", ""] + [f"- `{r['command']}`: {r['status']}: {r['message']}" for r in msgs]
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="directory of held-out runs (benchmarks/heldout_runs.py)")
    ap.add_argument("--jobs", type=int, default=2, choices=(1, 2), help="parallel processes (default 2)")
    ap.add_argument("--estimators", default=",".join(ESTIMATORS), help="comma-separated (default sdre,ekf,ukf)")
    ap.add_argument("--runs", default=None, help="comma-separated subset of the runs in DIR")
    ap.add_argument("--basis", default=None, help="observer basis for every case (default: the CLI's)")
    ap.add_argument("--json", metavar="FILE", default=None, help="also write the rows as JSON (atomically)")
    a = ap.parse_args(argv)
    d = Path(a.dir)
    runs = runs_in(d) if d.is_dir() else []
    if a.runs:
        want = [r for r in a.runs.split(",") if r]
        missing = [r for r in want if r not in runs]
        if missing:
            raise SystemExit(f"heldout_eval: no complete run {missing} in {d}")
        runs = want
    if not runs:
        raise SystemExit(f"heldout_eval: no complete runs (NAME.csv, NAME_robot.toml, NAME_truth.json) in {d}")
    ests = tuple(e for e in a.estimators.split(",") if e)
    if a.json:
        sys.path.insert(0, str(ROOT / "src"))
        from tendoscope.fileio import check_output_file

        check_output_file(a.json, "--json", force=True)
    keys = [(r, e, ld) for r in runs for e in ests for ld in (None, "tip")]
    rows = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="heldout-") as tmp, ThreadPoolExecutor(a.jobs) as pool:
        futs = {pool.submit(run_case, d, k, a.basis, tmp): k for k in keys}
        for i, fut in enumerate(as_completed(futs), 1):
            r = rows[futs[fut]] = fut.result()
            print(f"[{i}/{len(keys)} {time.perf_counter() - t0:5.0f} s] {r['run']} {r['estimator']} "
                  f"load={r['load'] or '-'}: {r['status']}, mean late {mm(r.get('mean_late_m'))} mm, "
                  f"max late {mm(r.get('max_late_m'))} mm ({r['wall_s']:.0f} s)", file=sys.stderr, flush=True)
    ordered = [rows[k] for k in keys]
    text = report(ordered, runs, ests, a.basis) + f"\nTotal run time {time.perf_counter() - t0:.0f} s.\n"
    print(text)
    if a.json:
        from tendoscope.fileio import atomic_write_text

        atomic_write_text(a.json, json.dumps(ordered, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
