"""Inertial against quasi-static base-wrench prediction in the observers (issue 21).

A GVS plant recording (paper-3tendon, plant basis ``ky=4,kz=4,ex=2``, gravity, a random
three-tendon input) with the plant's own base wrench (momentum balance with the inertial
terms, default noises), estimated with ``--sensors tendons,base-wrench`` by the SDRE, EKF
and UKF, once with the observers' prediction quasi-static (the default,
``setups.sensors.BASE_WRENCH_INERTIA = False``) and once with the inertial terms (exact
``H``, ``model._inertial_wrench_kernels``), and with the tendons alone. Prints mean / RMS /
max tip error [mm] and the real-time ratio per row. Usage::

    python benchmarks/fusion_inertia.py [--duration 4] [--amp 3] [--bandwidth 1.5]
        [--estimators sdre,ekf,ukf] [--basis SPEC]

The plant is a GVS model with another basis than the observer's, so this compares the two
predictions against the plant's own (inertial) balance; it is not an independent-plant test
(the PyElastica plant gives no base reaction).
"""

from __future__ import annotations

import argparse

from tendoscope.sweep.spec import parse_spec
from tendoscope.sweep.task import run_task


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--amp", type=float, default=3.0)
    ap.add_argument("--bandwidth", type=float, default=1.5)
    ap.add_argument("--estimators", default="sdre,ekf,ukf")
    ap.add_argument("--basis", default=None)
    ap.add_argument("--robot", default="paper-3tendon")
    ap.add_argument("--plant-basis", default="ky=4,kz=4,ex=2")
    a = ap.parse_args()
    data = {"sweep": {"name": "fusion-inertia"},
            "plant": {"basis": a.plant_basis, "robot": a.robot, "gravity": [0.0, 0.0, -9.81]},
            "scenario": {"input": f"random:amp={a.amp:g},bandwidth={a.bandwidth:g}", "duration": a.duration,
                         "seed": 0},
            "estimator": {"x0": "statics"},
            "grid": {"estimator.type": a.estimators.split(","),
                     "estimator.sensors": ["tendons", "tendons,base-wrench"]}}
    if a.basis:
        data["estimator"]["basis"] = a.basis
    spec = parse_spec(data)
    print("| estimator | sensors | prediction | mean / RMS / max [mm] | real-time ratio |")
    print("| --- | --- | --- | --- | --- |")
    for task in spec.tasks():
        c = task["coords"]
        modes = [False, True] if "base-wrench" in c["estimator.sensors"] else [None]
        for inertia in modes:
            if inertia is not None:   # estimator.wrench_inertia (sweep --wrench-inertia)
                task = {**task, "settings": {**task["settings"], "estimator.wrench_inertia": inertia}}
            row = run_task(task)
            label = "-" if inertia is None else ("inertial" if inertia else "quasi-static")
            if row["status"] != "ok":
                print(f"| {c['estimator.type']} | {c['estimator.sensors']} | {label} | failed: {row['error']} | |")
                continue
            e = [1e3 * row[k] for k in ("mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m")]
            print(f"| {c['estimator.type']} | {c['estimator.sensors']} | {label} | "
                  f"{e[0]:.2f} / {e[1]:.2f} / {e[2]:.2f} | {row['real_time_ratio']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
