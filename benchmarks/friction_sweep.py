"""Hysteretic disk friction: a quasi-static sweep 0 -> 7 -> 0 N, model against plant, and the
cost of the friction-state update (docs/friction.md).

    PYTHONPATH=src python benchmarks/friction_sweep.py [--elements N] [--ramp S] [--hold S] [--json]

Prototype robot (10 disks, mu = 0.1, pre-sliding 0.5 mm, gravity -z). Model: GVS path statics
(:func:`tendoscope.simulation.friction_statics.solve_statics_path`, basis ``ky=5,ex=1``, the
identification basis) with the hysteretic law, and the capstan law for reference. Plant: the
independent PyElastica rod with its own friction states, driven by
:func:`tendoscope.plant.friction.quasi_static_sweep`. Prints tip (x, z) and y_a per sample
and the loading/unloading gaps at 3 N.
"""

import argparse
import json
import time

import numpy as np

from tendoscope.model.friction import FrictionStates
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups.prototype import (
    IDENTIFY_BASIS,
    PROTOTYPE_GRAVITY,
    PROTOTYPE_PRESLIDING,
    prototype_robot,
)
from tendoscope.simulation.friction_statics import solve_statics_path

SWEEP = np.array([0, 1, 2, 3, 4, 5, 6, 7, 6, 5, 4, 3, 2, 1, 0], dtype=float)


def model_sweep(friction):
    pre = PROTOTYPE_PRESLIDING if friction == "hysteretic" else 0.0
    rob = prototype_robot(friction=friction, presliding=pre)
    m = GVSModel(rob, IDENTIFY_BASIS, Loads(gravity=PROTOTYPE_GRAVITY))
    t0 = time.perf_counter()
    res = solve_statics_path(m, -SWEEP[:, None])
    dt = time.perf_counter() - t0
    tips = np.array([m.tip(q)[0] for q in res.q])
    ys = np.array([m.tendons(q)[1] for q in res.q])
    return tips, ys, dt, m


def plant_sweep(n_el, ramp, hold):
    from tendoscope.plant.friction import quasi_static_sweep
    from tendoscope.plant.rod import ElasticaPlant

    rob = prototype_robot(friction="hysteretic", presliding=PROTOTYPE_PRESLIDING)
    p = ElasticaPlant(rob, element_length=rob.rod.L / n_el, gravity=PROTOTYPE_GRAVITY)
    t0 = time.perf_counter()
    p.relax([0.0])
    tips, ys, speed = quasi_static_sweep(p, SWEEP[:, None], ramp_time=ramp, hold_time=hold)
    return tips, ys, time.perf_counter() - t0, speed


def state_update_cost(m, reps=2000):
    """Seconds per friction-state update at one configuration: distal lengths + Dahl update
    (what an observer adds per step when it carries the states), and with the distal
    Jacobian (what a linearising observer adds)."""
    fs = FrictionStates(m)
    q = np.zeros(m.n)
    q[0] = 5.0
    R, r, _ = m._pose_at(q)
    L0 = fs.distal_at(R, r)
    fs.step(L0, L0)
    t0 = time.perf_counter()
    for _ in range(reps):
        L = fs.distal_at(R, r)
        fs.step(L0, L)
    t1 = time.perf_counter()
    for _ in range(reps // 10):
        fs.distal_jacobian(q)
    t2 = time.perf_counter()
    for _ in range(reps // 10):
        m._pose_at(q)
    t3 = time.perf_counter()
    return (t1 - t0) / reps, (t2 - t1) / (reps // 10), (t3 - t2) / (reps // 10)


def gaps(T, tips, ys, at=3.0):
    k = [i for i, t in enumerate(T) if t == at]
    a, b = k[0], k[-1]
    return float(np.linalg.norm(tips[a] - tips[b])), float(ys[a, 0]), float(ys[b, 0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, default=20)
    ap.add_argument("--ramp", type=float, default=1.0)
    ap.add_argument("--hold", type=float, default=1.0)
    ap.add_argument("--no-plant", action="store_true")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    for fr in ("capstan", "hysteretic"):
        tips, ys, dt, m = model_sweep(fr)
        out[f"model_{fr}"] = {"tip_mm": (1e3 * tips).round(2).tolist(), "y_mm": (1e3 * ys[:, 0]).round(2).tolist(),
                              "gap_at_3N_mm": gaps(SWEEP, tips, ys), "seconds": dt}
    upd, jac, pose = state_update_cost(m)
    out["state_update_us"] = 1e6 * upd
    out["distal_jacobian_us"] = 1e6 * jac
    out["pose_us"] = 1e6 * pose
    if not a.no_plant:
        tips, ys, dt, speed = plant_sweep(a.elements, a.ramp, a.hold)
        out["plant"] = {"tip_mm": (1e3 * tips).round(2).tolist(), "y_mm": (1e3 * ys[:, 0]).round(2).tolist(),
                        "gap_at_3N_mm": gaps(SWEEP, tips, ys), "seconds": dt,
                        "elements": a.elements, "max_speed_end_of_hold": float(np.max(speed))}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print(f"friction-state update (poses given) {out['state_update_us']:.1f} us, distal Jacobian "
          f"(incl. poses) {out['distal_jacobian_us']:.1f} us, model poses alone {out['pose_us']:.1f} us")
    keys = [k for k in ("model_capstan", "model_hysteretic", "plant") if k in out]
    print("T [N] | " + " | ".join(f"{k}: tip x, z, y_a [mm]" for k in keys))
    for i, T in enumerate(SWEEP):
        row = []
        for k in keys:
            t, y = out[k]["tip_mm"][i], out[k]["y_mm"][i]
            row.append(f"{t[0]:7.1f} {t[2]:7.1f} {y:7.2f}")
        print(f"{T:4.1f} | " + " | ".join(row))
    for k in keys:
        g, ya, yb = out[k]["gap_at_3N_mm"]
        print(f"{k}: at 3 N tip loading-unloading {1e3 * g:.1f} mm, y_a {1e3 * ya:.2f} vs {1e3 * yb:.2f} mm "
              "(loading vs unloading) "
              f"({out[k]['seconds']:.1f} s)")


if __name__ == "__main__":
    main()
