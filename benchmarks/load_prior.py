"""The table of docs/estimators.md, "Load estimation that does no harm" (issue 19, item 5):
mean tip error of every estimator with and without ``--load tip`` on the PyElastica
recordings (the shipped example, tests/data/plant/*), default basis and settings.

    PYTHONPATH=src python benchmarks/load_prior.py [--json]

One line per run; about 3-5 min on two cores (each run also fits the run-time POD basis).
"""

from __future__ import annotations

import json
import os
import sys
import warnings

from tendoscope.estimation.setup import ObserverSettings
from tendoscope.experiment.evaluation import estimate_recording
from tendoscope.experiment.recording import load_recording
from tendoscope.experiment.synthetic import example_path
from tendoscope.model.robotfile import load_robot
from tendoscope.setups import preset

PLANT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "plant")


def runs():
    """``name -> (recording path, robot)``."""
    p = lambda f: os.path.join(PLANT, f)  # noqa: E731
    return {
        "example": (example_path("recording"), load_robot(example_path("identified"))),
        "prototype_random": (p("prototype_random.csv"), load_robot(p("prototype_random_robot.toml"))),
        "one_tendon_load_step": (p("one_tendon_load_step.csv"), preset("prototype")),
        "load_step": (p("load_step.csv"), preset("paper-3tendon")),
        "paper3_circle": (p("paper3_circle.csv"), load_robot(p("paper3_circle_robot.toml"))),
    }


def run(name, estimator, load):
    path, robot = runs()[name]
    rec = load_recording(path, robot.n_tendons, robot_length=robot.rod.L, warn=False)
    settings = ObserverSettings(estimator=estimator, load_points=[robot.rod.L] if load else None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = estimate_recording(rec, robot, settings, gravity=rec.gravity, keep=False).summary()
    return {"run": name, "estimator": estimator, "load": load, "mean_tip_error_mm": 1e3 * s["mean_tip_error_m"],
            "max_tip_error_mm": 1e3 * s["max_tip_error_m"], "status": s["status_counts"],
            "mean_load_error_N": s.get("mean_load_error_N")}


def main():
    as_json = "--json" in sys.argv[1:]
    for name in runs():
        for est in ("sdre", "ekf", "ukf"):
            for load in (False, True):
                r = run(name, est, load)
                print(json.dumps(r) if as_json else
                      f"{name:22s} {est:5s} load={int(load)}  mean {r['mean_tip_error_mm']:7.2f} mm  "
                      f"max {r['max_tip_error_mm']:7.1f} mm  {r['status']}", flush=True)


if __name__ == "__main__":
    main()
