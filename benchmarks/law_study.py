"""Constitutive-law study (docs/constitutive-law.md): how far each law moves the tip.

For each robot (``prototype``: one disk-guided tendon; ``paper-3tendon``: tendon 1 pulled)
under gravity ``-z`` and tensions of 1, 3 and 7 N, the GVS statics with ``law = "linear"`` and
``law = "incompressible"``, and, when the optional plant is installed (``tendoscope[plant]``),
the independent PyElastica plant relaxed to equilibrium with its native law (``n/e``,
``m/e^3``) and with its linear option. Prints a table (mm) and writes JSON with ``--json``.

    PYTHONPATH=src python benchmarks/law_study.py [--json out.json] [--no-plant]

Takes ~1 s without the plant and ~10 min with it (12 dynamic relaxations on 2 cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

from tendoscope.errors import TendoscopeError
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.simulation.statics import solve_statics

TENSIONS = (1.0, 3.0, 7.0)
GRAVITY = (0.0, 0.0, -9.81)
#: high-degree reference bases (the disk robot's curvature jumps at the disks: see issue 8)
BASES = {"prototype": "ky=8,ex=6,sz=6", "paper-3tendon": "ky=8,ex=6"}
#: longest dynamic relaxation of the plant per case [s of simulated time]
RELAX_MAX_S = 40.0


def _with_law(robot, law):
    return dataclasses.replace(robot, rod=dataclasses.replace(robot.rod, law=law))


def model_tips(name: str) -> dict:
    rob = preset(name)
    out = {}
    for law in ("linear", "incompressible"):
        m = GVSModel(_with_law(rob, law), BASES[name], Loads(gravity=GRAVITY))
        q = None
        tips = []
        for T in TENSIONS:
            u = np.zeros(m.n_a)
            u[0] = -T
            st = solve_statics(m, u, q0=q)
            if not st.converged:
                raise SystemExit(f"{name} {law} {T} N: statics did not converge")
            q = st.q
            tips.append(m.tip(q)[0].tolist())
        out[law] = tips
    return out


def plant_tips(name: str) -> dict:
    from tendoscope.plant.rod import ElasticaPlant

    rob = preset(name)
    out = {}
    for law in ("native", "linear"):
        p = ElasticaPlant(rob, law=law, gravity=GRAVITY)
        tips = []
        for T in TENSIONS:
            Tv = np.zeros(rob.n_tendons)
            Tv[0] = T
            try:
                p.relax(Tv, max_time=RELAX_MAX_S)
            except TendoscopeError as e:  # not settled: no plant figure for this case
                print(f"  plant {name} {law} {T:g} N: {e}", file=sys.stderr)
                tips.append(None)
                continue
            tips.append(p.tip().tolist())
            print(f"  plant {name} {law} {T:g} N: {np.round(p.tip() * 1e3, 2)} mm", file=sys.stderr)
        out[law] = tips
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--no-plant", action="store_true", help="skip the PyElastica plant")
    args = ap.parse_args(argv)
    res = {"tensions_N": TENSIONS, "gravity_m_s2": GRAVITY, "bases": BASES, "robots": {}}
    t0 = time.perf_counter()
    for name in BASES:
        r = {"model": model_tips(name)}
        if not args.no_plant:
            try:
                r["plant"] = plant_tips(name)
            except ImportError:
                print("plant not installed (tendoscope[plant]); model only", file=sys.stderr)
        res["robots"][name] = r
    res["wall_s"] = time.perf_counter() - t0
    def mm(a, b):
        return float("nan") if a is None or b is None else 1e3 * float(np.linalg.norm(np.subtract(a, b)))

    print(f"{'robot':14s} {'T [N]':>5s} {'tip lin [mm]':>26s} {'tip inc [mm]':>26s} {'|lin-inc|':>9s}"
          f" {'lin-plant':>9s} {'inc-plant':>9s} {'lin-plantlin':>12s}")
    for name, r in res["robots"].items():
        for i, T in enumerate(TENSIONS):
            a, b = r["model"]["linear"][i], r["model"]["incompressible"][i]
            row = (f"{name:14s} {T:5g} {str(np.round(np.array(a) * 1e3, 1)):>26s} "
                   f"{str(np.round(np.array(b) * 1e3, 1)):>26s} {mm(a, b):9.2f}")
            if "plant" in r:
                pn, pl = r["plant"]["native"][i], r["plant"]["linear"][i]
                row += f" {mm(a, pn):9.2f} {mm(b, pn):9.2f} {mm(a, pl):12.2f}"
            print(row)
    if args.json:
        from tendoscope.fileio import atomic_write_text

        atomic_write_text(args.json, json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
