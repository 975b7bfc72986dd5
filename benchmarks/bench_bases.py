"""Strain-basis study (issue 8): static tip error against DoF (1-12) for every basis family,
against the converged reference, at 0, 1, 3 and 7 N with gravity, for the prototype and the
paper-3tendon robots; the default observer basis is the fewest DoF within 3 mm.

Writes the tables (markdown) to stdout and, with ``--json FILE``, everything as JSON.
Takes a few minutes (hundreds of continuation statics; the fitted family first fits a
12-mode POD basis per robot).

Run:  PYTHONPATH=src python benchmarks/bench_bases.py [--json out.json] [--robots prototype,paper-3tendon]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from tendoscope.setups import preset
from tendoscope.simulation.basis_fit import fit_pod_basis
from tendoscope.studies.bases import GRAVITY, TENSIONS_N, fewest_dof_within, static_study

LIMIT_M = 3e-3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--robots", default="prototype,paper-3tendon")
    ap.add_argument("--max-tension", type=float, default=max(TENSIONS_N))
    args = ap.parse_args(argv)
    out = {}
    for name in args.robots.split(","):
        t0 = time.perf_counter()
        fb = fit_pod_basis(preset(name), 12, args.max_tension, GRAVITY)
        st = static_study(name, fitted=fb, log=lambda s: print(s, file=sys.stderr, flush=True))
        st["fitted_energy_fraction"] = fb.energy_fraction.tolist()
        st["choice_any"] = fewest_dof_within(st, LIMIT_M)
        st["choice_spec_families"] = fewest_dof_within(st, LIMIT_M, [f for f in st["families"] if f != "fitted"])
        st["seconds"] = time.perf_counter() - t0
        out[name] = st
        print(f"\n### {name} (reference {st['reference']}), tip error [mm] at "
              + ", ".join(f"{T:g}" for T in TENSIONS_N) + " N with gravity\n")
        print("| family | basis | DoF | " + " | ".join(f"{T:g} N" for T in TENSIONS_N) + " | max |")
        print("|---|---|---|" + "---|" * (len(TENSIONS_N) + 1))
        for fam, rows in st["families"].items():
            for r in rows:
                print(f"| {fam} | `{r['spec']}` | {r['dof']} | "
                      + " | ".join(f"{1e3 * e:.2f}" for e in r["tip_error_m"])
                      + f" | {1e3 * r['max_tip_error_m']:.2f} |")
        for k in ("choice_any", "choice_spec_families"):
            c = st[k]
            print(f"\n{k}: " + ("none within 3 mm" if c is None else
                                 f"{c['family']} `{c['spec']}` ({c['dof']} DoF, max {1e3 * c['max_tip_error_m']:.2f} mm)"))
        print(f"\nPOD energy fractions: {np.array2string(np.array(fb.energy_fraction[:6]), precision=3)}; "
              f"{st['seconds']:.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
