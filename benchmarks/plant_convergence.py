"""Element-count convergence of the independent plant (docs/plant.md).

    PYTHONPATH=src python benchmarks/plant_convergence.py [--json]

Static tip position of the prototype (10 disks, mu = 0.1, gravity -z) and of paper-1tendon
(continuous tendon, gravity -z) at 0, 3 and 7 N, native and linear law, for 20 and 40
elements; prints the tip change between n and 2n elements [mm].
"""

import json
import sys
import time

import numpy as np

from tendoscope.plant.rod import ElasticaPlant
from tendoscope.setups import preset
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot

TENSIONS = (0.0, 3.0, 7.0)
COUNTS = (20, 40)


def tips(robot, law, n):
    p = ElasticaPlant(robot, element_length=robot.rod.L / n, law=law, gravity=PROTOTYPE_GRAVITY)
    out = []
    for T in TENSIONS:
        # continuation in small steps to the next tension
        for Ti in np.linspace(out and TENSIONS[len(out) - 1] or 0.0, T, 4)[1:] if out else [T]:
            p.relax([Ti], max_time=40.0)
        out.append(p.tip().tolist())
    return out


def main():
    res = {}
    for name, robot in (("prototype", prototype_robot()), ("paper-1tendon", preset("paper-1tendon"))):
        for law in ("native", "linear"):
            for n in COUNTS:
                t0 = time.perf_counter()
                res[f"{name}/{law}/{n}"] = tips(robot, law, n)
                print(f"{name} {law} n={n}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    rows = []
    for key in res:
        name, law, n = key.split("/")
        n2 = str(2 * int(n))
        if f"{name}/{law}/{n2}" not in res:
            continue
        a, b = np.array(res[key]), np.array(res[f"{name}/{law}/{n2}"])
        for T, ta, tb in zip(TENSIONS, a, b, strict=True):
            rows.append({"robot": name, "law": law, "n": int(n), "T_N": T,
                         "tip_mm": (tb * 1e3).round(2).tolist(),
                         "change_mm": round(float(np.linalg.norm(tb - ta)) * 1e3, 3)})
    if "--json" in sys.argv:
        print(json.dumps(rows, indent=1))
    else:
        for r in rows:
            print(f"{r['robot']:14s} {r['law']:7s} n={r['n']:3d} -> {2 * r['n']:3d}  T = {r['T_N']:3.0f} N  "
                  f"tip(2n) = {r['tip_mm']} mm  change {r['change_mm']:.3f} mm")


if __name__ == "__main__":
    main()
