"""SDRE with and without ``--load tip`` on several observer bases (issue 19 item 5: load
augmentation must not degrade the shape estimate on an unloaded run, for any basis).

    PYTHONPATH=src python benchmarks/sdre_load_bases.py [--runs example,...] [--bases B;B;...]
        [--jobs 2] [--json FILE]

For every (run, basis, load) the mean tip error over the whole run, the status counts
(``gain_fallback`` / ``no_gain`` = Riccati failures) and the observer's CPU time per sample.
The runs are independent PyElastica recordings (the shipped example with its identified
robot; tests/data/plant/* with their robot files, as ``benchmarks/load_prior.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

BASES = ("default", "ky=3,ex=0", "ky=3,ex=1", "compliance:ky=5,ex=1", "pod:dof=4", "ky=4,ex=4")
"""Part (e) of benchmarks/issue19_table.py, the default basis and ``ky=3,ex=0``."""

RUNS = ("example", "prototype_random", "paper3_circle", "load_step", "one_tendon_load_step")


def _runs():
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import load_robot
    from tendoscope.setups import preset

    p = lambda f: os.path.join(ROOT, "tests", "data", "plant", f)  # noqa: E731
    extra = {}
    d = os.environ.get("SDRE_LOAD_BASES_EXTRA")   # --extra DIR: every RUN.csv with RUN_robot.toml
    if d:
        for f in sorted(os.listdir(d)):
            r = os.path.join(d, f[:-4] + "_robot.toml")
            if f.endswith(".csv") and os.path.exists(r):
                extra[f[:-4]] = (os.path.join(d, f), lambda r=r: load_robot(r))
    return {
        **extra,
        "example": (example_path("recording"), lambda: load_robot(example_path("identified"))),
        "prototype_random": (p("prototype_random.csv"), lambda: load_robot(p("prototype_random_robot.toml"))),
        "paper3_circle": (p("paper3_circle.csv"), lambda: load_robot(p("paper3_circle_robot.toml"))),
        "load_step": (p("load_step.csv"), lambda: preset("paper-3tendon")),
        "one_tendon_load_step": (p("one_tendon_load_step.csv"), lambda: preset("prototype")),
    }


def run(case):
    name, basis, load = case
    from tendoscope.estimation.setup import ObserverSettings
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording

    path, mk = _runs()[name]
    robot = mk()
    rec = load_recording(path, robot.n_tendons, robot_length=robot.rod.L, warn=False)
    kw = {} if basis == "default" else {"basis": basis}
    settings = ObserverSettings(estimator="sdre", load_points=[robot.rod.L] if load else None, **kw)
    t0 = time.process_time()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            s = estimate_recording(rec, robot, settings, gravity=rec.gravity, keep=False).summary()
    except Exception as exc:  # noqa: BLE001 -- a traceback is a result here
        return {"run": name, "basis": basis, "load": load, "error": f"{type(exc).__name__}: {exc}"}
    cpu = time.process_time() - t0
    counts = s["status_counts"]
    n = sum(counts.values())
    return {"run": name, "basis": basis, "load": load, "mean_mm": 1e3 * s["mean_tip_error_m"],
            "max_mm": 1e3 * s["max_tip_error_m"], "status": counts,
            "fail": counts.get("gain_fallback", 0) + counts.get("no_gain", 0),
            "load_err_N": s.get("mean_load_error_N"), "cpu_us_per_sample": 1e6 * cpu / max(n, 1)}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--bases", default=";".join(BASES), help="';'-separated basis specs")
    ap.add_argument("--load-only", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--extra", default=None, help="a folder of further runs RUN.csv + RUN_robot.toml")
    a = ap.parse_args(argv)
    if a.extra:
        os.environ["SDRE_LOAD_BASES_EXTRA"] = os.path.abspath(a.extra)
    cases = [(r, b, ld) for r in a.runs.split(",") for b in a.bases.split(";")
             for ld in ((True,) if a.load_only else (False, True))]
    if a.json:   # refused before the runs, not after them
        from tendoscope.fileio import check_output_file

        check_output_file(a.json, "--json", force=True)
    rows = []
    with ProcessPoolExecutor(a.jobs) as pool:
        for r in pool.map(run, cases):
            rows.append(r)
            if "error" in r:
                print(f"{r['run']:21s} {r['basis']:22s} load={int(r['load'])}  ERROR {r['error']}", flush=True)
                continue
            bad = {k: v for k, v in r["status"].items() if k != "ok"}
            le = "" if r["load_err_N"] is None else f"  load err {r['load_err_N']:.3f} N"
            print(f"{r['run']:21s} {r['basis']:22s} load={int(r['load'])}  mean {r['mean_mm']:7.2f} mm  "
                  f"max {r['max_mm']:7.1f}  fail {r['fail']:4d}  {bad or 'ok'}  "
                  f"{r['cpu_us_per_sample']:6.0f} us/sample{le}", flush=True)
    if a.json:
        from tendoscope.fileio import atomic_write_text

        atomic_write_text(a.json, json.dumps(rows, indent=1, default=float) + "\n")


if __name__ == "__main__":
    main()
