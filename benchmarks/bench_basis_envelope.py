"""Worst-case static tip error of candidate observer bases over the whole loading envelope
(issue 19 item 6; docs/bases.md "The multi-tendon default over the whole envelope").

    PYTHONPATH=src python benchmarks/bench_basis_envelope.py [--robots paper-3tendon,crl-tdcr]
        [--bases pod:dof=4,pod:dof=5,...] [--cache /tmp/envref.json] [--json out.json]

For each robot: the converged reference (:func:`tendoscope.setups.bases.reference_basis`)
is solved along every test direction of
:func:`tendoscope.studies.bases.envelope_test_rays` (the grid ``{0, 1/3, 2/3, 1}^n`` for up
to three tendons, ``{0, 1/2, 1}^n`` for four, with largest component 1 -- every tendon subset
and ratio -- plus 12 seeded random directions) at 25/50/75/100 % of 7 N, with continuation, under
the robot's gravity (paper-3tendon: (0, 0, -9.81), crl-tdcr hanging: (9.81, 0, 0)). Each
candidate basis is solved the same way; the table gives the worst and the mean tip error,
the direction of the worst case, the run-time fit time (``pod:`` bases) and the update
cost: ``GVSModel.evaluate`` and one SDRE update (paper weights) [us], median over a
quasi-static 100 Hz recording of the candidate's own statics (circle input).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import resolve_robot
from tendoscope.setups.bases import reference_basis
from tendoscope.simulation.basis_fit import resolve_basis
from tendoscope.simulation.statics import solve_statics
from tendoscope.studies.bases import envelope_errors, envelope_test_rays, envelope_tips

GRAVITY = {"paper-3tendon": (0.0, 0.0, -9.81), "crl-tdcr": (9.81, 0.0, 0.0)}
MAX_TENSION = 7.0
BASES = ("pod:dof=4", "pod:dof=5", "pod:dof=6", "compliance:ky=2,kz=2,ex=0", "compliance:ky=3,kz=3,ex=0")


def update_cost(model, samples: int = 40, repeats: int = 3) -> dict:
    """``evaluate`` and SDRE update [us] of ``model`` on a quasi-static circle recording."""
    from tendoscope.estimation.setup import ObserverSettings, build_observer

    n_a = model.n_a
    t = np.arange(samples) / 100.0
    ph = 2 * np.pi * np.arange(n_a) / n_a
    u = np.array([1.5 * (1 + np.cos(2.0 * tk - ph)) for tk in t])   # 0-3 N circle
    q = np.zeros(model.n)
    ys = []
    for uk in u:
        q = solve_statics(model, -uk, q0=q, raise_on_fail=True).q
        ys.append(model.tendons(q)[1])
    y = np.array(ys)
    x = np.concatenate([q, np.zeros(model.n)])
    model.evaluate(q, x[model.n:])
    ev = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(200):
            model.evaluate(q, x[model.n:])
        ev.append((time.perf_counter() - t0) / 200)
    times = np.empty((repeats, samples))
    for r in range(repeats):
        est = build_observer(model.robot, ObserverSettings(estimator="sdre"), model=model).estimator
        est.warmup()
        for k in range(samples):
            t0 = time.perf_counter()
            est.update(t[k], y[k], u[k])
            times[r, k] = time.perf_counter() - t0
    return {"evaluate_us": 1e6 * min(ev), "sdre_update_us": float(np.median(times.min(axis=0)[5:]) * 1e6)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", default="paper-3tendon,crl-tdcr")
    ap.add_argument("--bases", default=";".join(BASES), help="';'-separated basis specs")
    ap.add_argument("--sampling", default="envelope", help="POD loading directions: envelope | rays")
    ap.add_argument("--levels", type=int, default=None, help="tension levels of the run-time fit (default "
                    "tendoscope.setups.bases.pod_runtime_levels)")
    ap.add_argument("--cache", default=None, help="reference tips cache (JSON)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    bases = [b for b in a.bases.split(";") if b]
    if a.levels is not None:
        from tendoscope.simulation import basis_fit

        basis_fit.pod_runtime_levels = lambda robot: a.levels
    cache = {}
    if a.cache and os.path.exists(a.cache):
        with open(a.cache) as f:
            cache = json.load(f)
    out = {}
    for name in a.robots.split(","):
        robot = resolve_robot(name)
        g = GRAVITY.get(name, (0.0, 0.0, -9.81))
        rays = envelope_test_rays(robot.n_tendons, grid=4 if robot.n_tendons <= 3 else 3)
        ref_spec = reference_basis(robot, g)
        key = f"{name}|{ref_spec}|{len(rays)}"
        if key in cache:
            ref = np.array(cache[key])
        else:
            t0 = time.perf_counter()
            ref = envelope_tips(robot, ref_spec, rays, MAX_TENSION, g,
                                log=lambda i, n, name=name, t0=t0: print(
                                    f"  ref {name} {i}/{n} {time.perf_counter() - t0:.0f} s", file=sys.stderr,
                                    flush=True))
            cache[key] = ref.tolist()
            if a.cache:
                with open(a.cache, "w") as f:
                    json.dump(cache, f)
        rows = []
        for spec in bases:
            t0 = time.perf_counter()
            b = resolve_basis(spec, robot, g, sampling=a.sampling)
            fit_s = time.perf_counter() - t0
            tips = envelope_tips(robot, b, rays, MAX_TENSION, g)
            err = envelope_errors(tips, ref)
            m = GVSModel(robot, b, Loads(gravity=g))
            cost = update_cost(m)
            row = {"spec": spec, "sampling": a.sampling if spec.startswith("pod:") else None, "dof": m.n, "fit_s": fit_s if spec.startswith("pod:") else None, **cost,
                   "max_tip_error_m": err["max_tip_error_m"], "mean_tip_error_m": err["mean_tip_error_m"],
                   "worst_ray": rays[err["worst_ray"]].tolist(),
                   "worst_T_N": MAX_TENSION * (err["worst_level"] + 1) / 4}
            rows.append(row)
            print(f"{name:14s} {spec:28s} {row['sampling'] or '':8s} {m.n:3d} DoF  worst {1e3 * row['max_tip_error_m']:6.2f} mm "
                  f"mean {1e3 * row['mean_tip_error_m']:5.2f} mm at {np.round(row['worst_ray'], 2)} x "
                  f"{row['worst_T_N']:.2f} N  fit {fit_s:5.1f} s  eval {row['evaluate_us']:5.1f} us  "
                  f"sdre {row['sdre_update_us']:6.0f} us", flush=True)
        out[name] = {"reference": ref_spec, "gravity": g, "rays": len(rays), "rows": rows}
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
