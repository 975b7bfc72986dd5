"""Static pull of the prototype bench: the plant's tip and tendon length change against the
GVS model, plant element count 10/20/40/80 and model basis (docs/friction.md, "Calibration
from one sweep": where the model-plant tendon-length difference comes from).

    PYTHONPATH=src python benchmarks/plant_tendon_convergence.py [--counts 10 20 40 80]
        [--tensions 1 2.2] [--bases ky=5,ex=1 ky=8,ex=6] [--json OUT]

Capstan friction mu = 0.1 (the hysteretic law's state when loaded from rest), 10 disks,
gravity as the prototype's; statics by dynamic relaxation (plant) and Newton (model),
continuation in tension.
"""

import argparse
import json
import time

import numpy as np

from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot


def plant_static(robot, n, tensions, law="native"):
    from tendoscope.plant.rod import ElasticaPlant

    p = ElasticaPlant(robot, element_length=robot.rod.L / n, law=law, gravity=PROTOTYPE_GRAVITY)
    out, prev = [], 0.0
    t0 = time.perf_counter()
    for T in tensions:
        for Ti in np.linspace(prev, T, 4)[1:]:
            p.relax([Ti], max_time=40.0)
        prev = T
        out.append({"T": T, "tip": p.tip().tolist(), "y": float(p.y_a()[0])})
    return {"elements": p.n, "wall_s": time.perf_counter() - t0, "rows": out}


def model_static(robot, basis, tensions):
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.simulation.statics import solve_statics

    m = GVSModel(robot, basis, Loads(gravity=tuple(PROTOTYPE_GRAVITY)))
    out, q = [], None
    for T in tensions:
        st = solve_statics(m, [-T], q0=q, raise_on_fail=True)
        q = st.q
        out.append({"T": T, "tip": m.tip(q)[0].tolist(), "y": float(m.tendons(q)[1][0])})
    return {"basis": basis, "rows": out}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--counts", type=int, nargs="*", default=[10, 20, 40, 80])
    ap.add_argument("--tensions", type=float, nargs="*", default=[1.0, 2.2])
    ap.add_argument("--bases", nargs="*", default=["ky=5,ex=1", "ky=8,ex=6", "ky=10,ex=8"])
    ap.add_argument("--law", default="native")
    ap.add_argument("--disks", type=int, default=10)
    ap.add_argument("--json")
    a = ap.parse_args()
    robot = prototype_robot(n_disks=a.disks)
    if a.law == "linear":
        robot = robot.with_law("linear")
    res = {"models": [model_static(robot, b, a.tensions) for b in a.bases], "plants": []}
    ref = res["models"][-1]["rows"]
    for m in res["models"]:
        for r, rr in zip(m["rows"], ref, strict=True):
            print(f"model {m['basis']:14s} T {r['T']:4.1f} N: tip {np.round(1e3 * np.array(r['tip']), 2)} mm, "
                  f"y {1e3 * r['y']:8.3f} mm; vs {res['models'][-1]['basis']}: tip "
                  f"{1e3 * np.linalg.norm(np.subtract(r['tip'], rr['tip'])):.3f} mm, y {1e3 * (r['y'] - rr['y']):+.3f} mm",
                  flush=True)
    for n in a.counts:
        p = plant_static(robot, n, a.tensions, a.law)
        res["plants"].append(p)
        for r, rr in zip(p["rows"], ref, strict=True):
            print(f"plant {p['elements']:3d} el T {r['T']:4.1f} N: tip {np.round(1e3 * np.array(r['tip']), 2)} mm, "
                  f"y {1e3 * r['y']:8.3f} mm; vs model: tip {1e3 * np.linalg.norm(np.subtract(r['tip'], rr['tip'])):.3f}"
                  f" mm, y {1e3 * (r['y'] - rr['y']):+.3f} mm ({p['wall_s']:.0f} s)", flush=True)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
