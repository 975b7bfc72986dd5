"""Every accuracy and speed figure of issue 19's closing note, one Markdown table per part.

    PYTHONPATH=src python benchmarks/issue19_table.py [--quick] [--json FILE] [--jobs 2]

Accuracy comes only from independent PyElastica plant recordings (never tendoscope's own
GVS plant): the shipped example (``tendoscope estimate example``: a 41-element PyElastica
recording, estimated with the identified robot shipped with it, as a user would),
``tests/data/plant/prototype_random.csv`` and ``paper3_circle.csv`` with their
``*_robot.toml`` (as tests/test_bases_plant.py loads them) and ``load_step.csv`` with
``--robot paper-3tendon`` (as tests/test_load_estimation.py). Every case is one
``python -m tendoscope estimate RUN --robot R --estimator E [--basis B] [--load tip] --json
--out TMP`` subprocess, the way a user runs it; at most ``--jobs`` (<= 2) at once.

(a) EKF and UKF (SDRE for reference) on the stiff bases ``ky=3,ex=1``,
    ``compliance:ky=5,ex=1``, ``pod:dof=4``, ``ky=4,ex=4`` and the default basis, on the
    example and prototype_random.
(b) sdre, ekf, ukf with and without ``--load tip`` (default basis) on the unloaded runs
    (example, prototype_random, paper3_circle) and the loaded one (load_step).
(c) the default multi-tendon basis (``default_observer_basis``) with its worst static tip
    error over the loading envelope: ``benchmarks/bench_basis_envelope.py`` as it is.
(e) sdre, ekf, ukf with ``--load tip`` on ``ky=3,ex=0`` and the stiff bases, on the example
    (unloaded; issue 19 item 5: never a traceback, for any basis). Printed after (b).
(d) run-time ``pod:`` fit, ``basis fit`` and 10-DoF ``evaluate`` times:
    ``benchmarks/bench_model_speed.py`` as it is, and (not with ``--quick``) the estimator
    update times ``estimator_update_us`` of ``tendoscope bench --quick --json``. Part (d)
    runs alone after the others, so its timers do not share the machine with this script.

Columns: ``status`` is the estimator's own status (``status_counts`` of the CLI's JSON, its
exit code where not 0 and the CLI's one-line message, or "TRACEBACK" and the traceback's last
line); ``mean`` is the CLI's ``mean_tip_error_m`` over the whole run (from the straight
start), ``mean conv`` its mean after the convergence time ``conv``; ``mean late`` / ``max
late`` are over the ground-truth samples at t >= ``LATE_S`` (2 s), each against the latest
estimate at or before it (``--out`` file), against the noise-free tip of the recording's
``*_truth.json`` where it has one (prototype_random, paper3_circle) and the recording's
motion capture otherwise (example, load_step; 0.3 mm sensor noise in the example). ``load
err`` is the CLI's ``mean_load_error_N`` (runs with force ground truth). Child processes get
``OPENBLAS_NUM_THREADS=1`` unless it is set.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
PLANT = ROOT / "tests" / "data" / "plant"
EXAMPLE_CSV = ROOT / "src" / "tendoscope" / "data" / "example_recording.csv"

LATE_S = 2.0
"""Start [s] of the 'late' window of the tip error (after every estimator's transient)."""

STIFF_BASES = ("ky=3,ex=1", "compliance:ky=5,ex=1", "pod:dof=4", "ky=4,ex=4")
"""The stiff bases of issue 19 item 1."""

# name -> (RUN argument, --robot argument or None for the CLI's default, CSV, truth json)
RUNS = {
    "example": ("example", None, EXAMPLE_CSV, None),
    "prototype_random": (str(PLANT / "prototype_random.csv"), str(PLANT / "prototype_random_robot.toml"),
                         PLANT / "prototype_random.csv", PLANT / "prototype_random_truth.json"),
    "paper3_circle": (str(PLANT / "paper3_circle.csv"), str(PLANT / "paper3_circle_robot.toml"),
                      PLANT / "paper3_circle.csv", PLANT / "paper3_circle_truth.json"),
    "load_step": (str(PLANT / "load_step.csv"), "paper-3tendon", PLANT / "load_step.csv", None),
}
ESTIMATORS = ("sdre", "ekf", "ukf")
LOAD_BASES = ("ky=3,ex=0", *STIFF_BASES)
"""Part (e): ``--load tip`` on these bases (issue 19 item 5: ``ky=3,ex=0 --load tip`` ended in a
traceback; "it must never end in a traceback, for any basis")."""


def plan(quick: bool) -> dict:
    """``{(run, estimator, basis, load): set of parts}``; basis/load ``None`` = default/off."""
    cases: dict[tuple, set] = {}

    def add(part, *key):
        cases.setdefault(key, set()).add(part)

    for run in ("example",) if quick else ("example", "prototype_random"):
        for basis in (None, *STIFF_BASES):
            for est in ("ekf", "ukf") if quick and basis else ("ekf", "ukf", "sdre"):
                add("a", run, est, basis, None)
    for run in ("example", "load_step") if quick else ("example", "prototype_random", "paper3_circle", "load_step"):
        for est in ESTIMATORS:
            for load in (None, "tip"):
                add("b", run, est, None, load)
    for basis in LOAD_BASES[:1] if quick else LOAD_BASES:
        for est in ESTIMATORS:
            add("e", "example", est, basis, "tip")
    return cases


def child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


def status_of(rc: int, stderr: str, summary: dict | None) -> tuple[str, str]:
    """``(short status, full message)`` of one ``estimate`` run."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if "Traceback (most recent call last)" in stderr:
        return "TRACEBACK", lines[-1] if lines else ""
    msg = next((ln for ln in reversed(lines) if ln.startswith("tendoscope: error")), "")
    if summary is None:
        return f"error (rc {rc})", msg or (lines[-1] if lines else "")
    counts = summary.get("status_counts") or {}
    n = summary.get("samples") or sum(counts.values())
    bad = {k: v for k, v in counts.items() if k != "ok"}
    short = "ok" if not bad else ", ".join(f"{k} {v}/{n}" for k, v in sorted(bad.items()))
    if rc:
        short += f" (rc {rc})"
    if not msg and summary.get("observer_messages"):
        msg = "; ".join(str(m) for m in summary["observer_messages"][:2])
    return short, msg


def read_tips(path) -> tuple[np.ndarray, np.ndarray]:
    """``(t (K,), tip (K, 3))`` of an estimates CSV (``estimate --out``); NaN for empty cells."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    head, body = rows[0], rows[1:]
    cols = [head.index(c) for c in ("t", "tip_x", "tip_y", "tip_z")]

    def num(s):
        try:
            return float(s)
        except ValueError:
            return float("nan")

    a = np.array([[num(r[c]) if c < len(r) else np.nan for c in cols] for r in body]).reshape(-1, 4)
    return a[:, 0], a[:, 1:]


_TRUTH: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def truth(run: str) -> tuple[np.ndarray, np.ndarray, str]:
    """``(t, tip, source)`` the late errors are taken against."""
    _, _, path, tj = RUNS[run]
    if run not in _TRUTH:
        if tj is not None:
            d = json.loads(Path(tj).read_text(encoding="utf-8"))
            _TRUTH[run] = (np.asarray(d["t_mocap"], float), np.asarray(d["tip_m"], float).reshape(-1, 3))
        else:
            from tendoscope.experiment.recording import load_recording

            rec = load_recording(path, warn=False)
            _TRUTH[run] = (rec.truth_t, rec.truth_tip)
    return (*_TRUTH[run], "truth json" if tj is not None else "mocap")


def late_errors(run: str, out_csv) -> dict:
    t_ref, tip_ref, src = truth(run)
    t, tip = read_tips(out_csv)
    k = np.searchsorted(t, t_ref, side="right") - 1
    keep = (k >= 0) & (t_ref >= LATE_S)
    e = np.linalg.norm(tip[k[keep]] - tip_ref[keep], axis=1)
    finite = np.isfinite(e)
    return {"late_reference": src, "late_samples": int(keep.sum()), "late_nonfinite": int((~finite).sum()),
            "mean_late_m": float(np.mean(e[finite])) if finite.any() else None,
            "max_late_m": float(np.max(e[finite])) if finite.any() else None}


def run_case(key: tuple, tmpdir: str) -> dict:
    run, est, basis, load = key
    arg, robot, _, _ = RUNS[run]
    out = os.path.join(tmpdir, "-".join(str(x) for x in key).replace(":", "_").replace(",", "_").replace("=", "") + ".csv")
    cmd = [sys.executable, "-m", "tendoscope", "estimate", arg, "--estimator", est, "--json", "--no-progress",
           "--out", out, "--force"]
    if robot:
        cmd += ["--robot", robot]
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
    row = {"run": run, "estimator": est, "basis_arg": basis, "load": load, "rc": p.returncode, "status": short,
           "message": msg, "wall_s": wall,
           "command": " ".join(c for c in cmd[2:] if c not in (out, "--out", "--json", "--no-progress", "--force"))}
    if summary is not None:
        for k in ("basis", "n_dof", "mean_tip_error_m", "max_tip_error_m", "mean_tip_error_after_convergence_m",
                  "convergence_time_s", "real_time_ratio", "mean_load_error_N", "status_counts", "load_status"):
            row[k] = summary.get(k)
        if os.path.exists(out):
            try:
                row.update(late_errors(run, out))
            except (ValueError, IndexError, KeyError) as exc:   # an unreadable file is a result too
                row["late_error"] = f"{type(exc).__name__}: {exc}"
    return row


def envelope(robot: str, tmpdir: str) -> dict:
    """Part (c): bench_basis_envelope.py on ``robot`` with its default observer basis."""
    from tendoscope.setups import resolve_robot
    from tendoscope.setups.bases import default_observer_basis

    spec = default_observer_basis(resolve_robot(robot))
    out = os.path.join(tmpdir, f"envelope-{robot}.json")
    cmd = [sys.executable, str(ROOT / "benchmarks" / "bench_basis_envelope.py"), "--robots", robot, "--bases", spec,
           "--json", out]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=child_env(), cwd=ROOT)
    res = {"robot": robot, "spec": spec, "rc": p.returncode, "wall_s": time.perf_counter() - t0}
    if p.returncode == 0 and os.path.exists(out):
        d = json.loads(Path(out).read_text(encoding="utf-8"))[robot]
        res.update(reference=d["reference"], rays=d["rays"], gravity=d["gravity"], **d["rows"][0])
    else:
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        res["message"] = lines[-1] if lines else ""
    return res


_FIT = re.compile(r"^(\S+)\s+(\S+)\s+run-time POD fit: first call\s+([\d.]+) s .*numba-warm\s+([\d.]+) s")
_BFIT = re.compile(r"^(\S+)\s+basis fit --dof (\d+).*:\s+([\d.]+) s")
_EVAL = re.compile(r"^(\S+)\s+evaluate: 1 DoF\s+([\d.]+) us, 10 DoF\s+([\d.]+) us")


def speed(quick: bool) -> dict:
    """Part (d): bench_model_speed.py's lines, parsed; and ``tendoscope bench --quick --json``'s
    ``estimator_update_us`` / ``model_eval_us`` (not with ``quick``)."""
    res: dict = {"pod_fit": [], "basis_fit": [], "evaluate": []}
    cmd = [sys.executable, str(ROOT / "benchmarks" / "bench_model_speed.py"), "--repeat", "1" if quick else "3"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=child_env(), cwd=ROOT)
    res["model_speed_rc"], res["model_speed_lines"] = p.returncode, p.stdout.splitlines()
    if p.returncode:
        res["model_speed_message"] = (p.stderr.strip().splitlines() or [""])[-1]
    for ln in p.stdout.splitlines():
        if m := _FIT.match(ln):
            res["pod_fit"].append({"robot": m[1], "spec": m[2], "first_call_s": float(m[3]), "warm_s": float(m[4])})
        elif m := _BFIT.match(ln):
            res["basis_fit"].append({"robot": m[1], "dof": int(m[2]), "s": float(m[3])})
        elif m := _EVAL.match(ln):
            res["evaluate"].append({"robot": m[1], "dof1_us": float(m[2]), "dof10_us": float(m[3])})
    if not quick:
        p = subprocess.run([sys.executable, "-m", "tendoscope", "bench", "--quick", "--json"], capture_output=True,
                           text=True, env=child_env(), cwd=ROOT)
        res["bench_rc"] = p.returncode
        try:
            b = json.loads(p.stdout)
            res["estimator_update_us"] = b.get("estimator_update_us")
            res["bench_model_eval_us_10"] = (b.get("model_eval_us") or {}).get("10")
            res["bench_load"] = (b.get("machine") or {}).get("load_average")
        except ValueError:
            res["bench_message"] = (p.stderr.strip().splitlines() or [""])[-1]
    return res


def mm(v) -> str:
    return "-" if v is None else f"{1e3 * v:.2f}"


def case_table(rows: list[dict]) -> list[str]:
    L = ["| run | estimator | basis | load | DoF | status | mean [mm] | mean conv [mm] | conv [s] | "
         "mean late [mm] | max late [mm] | late ref | load err [N] | wall [s] |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        conv = r.get("convergence_time_s")
        le = r.get("mean_load_error_N")
        L.append(f"| {r['run']} | {r['estimator']} | `{r.get('basis') or r['basis_arg'] or 'default'}` | "
                 f"{r['load'] or '-'} | {r.get('n_dof') or '-'} | {r['status']} | {mm(r.get('mean_tip_error_m'))} | "
                 f"{mm(r.get('mean_tip_error_after_convergence_m'))} | "
                 f"{'not conv.' if conv is None else f'{conv:.2f}'} | {mm(r.get('mean_late_m'))} | "
                 f"{mm(r.get('max_late_m'))} | {r.get('late_reference', '-')} | "
                 f"{'-' if le is None else f'{le:.3f}'} | {r['wall_s']:.0f} |")
    return L


def report(cases: dict, rows: dict, env_rows: list, sp: dict | None) -> str:
    L = [f"# Issue 19 figures (`benchmarks/issue19_table.py`), {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
         "", f"nproc {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}, late window t >= {LATE_S:g} s", ""]
    for part, title in (("a", "(a) EKF / UKF on stiff bases (SDRE for reference)"),
                        ("b", "(b) every estimator with and without `--load tip`"),
                        ("e", "(e) `--load tip` on other bases, unloaded example (no traceback, no harm)")):
        sel = [rows[k] for k in cases if part in cases[k] and k in rows]
        L += [f"## {title}", ""] + case_table(sel) + [""]
    msgs = [(k, r) for k, r in rows.items() if r["message"]]
    if msgs:
        L += ["Messages (exact, one per case):", ""]
        L += [f"- `{r['command']}`: {r['status']}: {r['message']}" for _, r in msgs] + [""]
    L += ["## (c) default multi-tendon basis over the loading envelope (`bench_basis_envelope.py`)", "",
          "| robot | basis | DoF | reference | directions | worst [mm] | mean [mm] | worst direction x T | fit [s] |",
          "|---|---|---|---|---|---|---|---|---|"]
    for e in env_rows:
        if e["rc"] or "max_tip_error_m" not in e:
            L.append(f"| {e['robot']} | `{e['spec']}` | failed (rc {e['rc']}): {e.get('message', '')} ||||||")
            continue
        ray = ", ".join(f"{x:.2f}" for x in e["worst_ray"])
        L.append(f"| {e['robot']} | `{e['spec']}` | {e['dof']} | `{e['reference']}` | {e['rays']} x 4 levels | "
                 f"{mm(e['max_tip_error_m'])} | {mm(e['mean_tip_error_m'])} | ({ray}) x {e['worst_T_N']:.2f} N | "
                 f"{'-' if e.get('fit_s') is None else format(e['fit_s'], '.2f')} |")
    L.append("")
    if sp is not None:
        L += ["## (d) speed (`bench_model_speed.py`, `tendoscope bench --quick`), run alone", "",
              "| figure | value |", "|---|---|"]
        for f in sp["pod_fit"]:
            L.append(f"| run-time `{f['spec']}` fit, {f['robot']}: first call / numba warm | "
                     f"{f['first_call_s']:.2f} s / {f['warm_s']:.2f} s |")
        for f in sp["basis_fit"]:
            L.append(f"| `basis fit --robot {f['robot']} --dof {f['dof']}` | {f['s']:.2f} s |")
        for f in sp["evaluate"]:
            L.append(f"| `GVSModel.evaluate` {f['robot']}: 1 DoF / 10 DoF | {f['dof1_us']:.1f} us / {f['dof10_us']:.1f} us |")
        if sp.get("bench_model_eval_us_10") is not None:
            L.append(f"| `tendoscope bench` model_eval_us 10 DoF | {sp['bench_model_eval_us_10']:.1f} us |")
        for name, us in (sp.get("estimator_update_us") or {}).items():
            L.append(f"| `estimator_update_us` {name} (3tendon-7dof, tip load) | {us:.1f} us |")
        if sp["model_speed_rc"]:
            L.append(f"| bench_model_speed.py failed (rc {sp['model_speed_rc']}) | {sp.get('model_speed_message', '')} |")
        if sp.get("bench_message"):
            L.append(f"| tendoscope bench failed (rc {sp['bench_rc']}) | {sp['bench_message']} |")
        L.append("")
    return "\n".join(L)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a subset: the example only in (a), example and "
                    "load_step in (b), ky=3,ex=0 only in (e), paper-3tendon in (c), one repeat in (d), "
                    "no `tendoscope bench`")
    ap.add_argument("--json", metavar="FILE", default=None, help="also write every figure as JSON (atomically)")
    ap.add_argument("--jobs", type=int, default=2, choices=(1, 2), help="parallel processes (default 2)")
    ap.add_argument("--no-speed", action="store_true", help="skip part (d)")
    a = ap.parse_args(argv)
    if a.json:
        from tendoscope.fileio import check_output_file

        check_output_file(a.json, "--json", force=True)
    cases = plan(a.quick)
    robots = ("paper-3tendon",) if a.quick else ("paper-3tendon", "crl-tdcr")
    jobs = [("case", k) for k in cases] + [("envelope", r) for r in robots]
    t_start = time.perf_counter()
    rows, env_rows = {}, []
    with tempfile.TemporaryDirectory(prefix="issue19-") as tmp, ThreadPoolExecutor(a.jobs) as pool:
        futs = {pool.submit(run_case if kind == "case" else envelope, key, tmp): (kind, key) for kind, key in jobs}
        for i, fut in enumerate(as_completed(futs), 1):
            kind, key = futs[fut]
            el = time.perf_counter() - t_start
            if kind == "case":
                r = rows[key] = fut.result()
                print(f"[{i}/{len(jobs)} {el:5.0f} s] {r['run']} {r['estimator']} {r['basis_arg'] or 'default'} "
                      f"load={r['load'] or '-'}: {r['status']}, mean {mm(r.get('mean_tip_error_m'))} mm, "
                      f"max late {mm(r.get('max_late_m'))} mm ({r['wall_s']:.0f} s)", file=sys.stderr, flush=True)
            else:
                e = fut.result()
                env_rows.append(e)
                print(f"[{i}/{len(jobs)} {el:5.0f} s] envelope {e['robot']} {e['spec']}: worst "
                      f"{mm(e.get('max_tip_error_m'))} mm ({e['wall_s']:.0f} s)", file=sys.stderr, flush=True)
    env_rows.sort(key=lambda e: robots.index(e["robot"]))
    sp = None
    if not a.no_speed:
        print(f"[{time.perf_counter() - t_start:5.0f} s] speed (alone) ...", file=sys.stderr, flush=True)
        sp = speed(a.quick)
    total = time.perf_counter() - t_start
    text = report(cases, rows, env_rows, sp) + f"\nTotal run time {total:.0f} s ({'quick' if a.quick else 'full'}).\n"
    print(text)
    if a.json:
        from tendoscope.fileio import atomic_write_text

        blob = {"cases": [dict(r, parts=sorted(cases[k])) for k, r in rows.items()], "envelope": env_rows,
                "speed": sp, "total_s": total, "quick": a.quick, "late_s": LATE_S}
        atomic_write_text(a.json, json.dumps(blob, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
