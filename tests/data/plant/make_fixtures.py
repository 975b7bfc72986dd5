"""Generator of the shipped plant recordings (independent PyElastica plant, tendoscope.plant).

    PYTHONPATH=src python tests/data/plant/make_fixtures.py [a|b ...]

(a) ``prototype_random.csv``: the ``prototype`` robot (one disk-guided tendon, 10 disks,
    mu = 0.1), gravity -z, random pulls 0-7 N (RandomPull seed 1, 1 N start), 10 s.
(b) ``paper3_circle.csv``: ``paper-3tendon`` made disk-guided (20 disks per tendon, holes on
    the body surface, mu = 0.1; robot file ``paper3_circle_robot.toml``), gravity -z, the
    circle input 0-7 N per tendon (omega 5 rad/s), 6 s (about 25 min of one core).

Both: native law (PyElastica's n/e, m/e^3; the robot files say ``law = "incompressible"``,
the same law), the paper's sensors (tendoscope.experiment.synthetic.Sensors), noise seed 0,
40 elements (the default). At 20 elements fixture (b)'s tip was 3.5 mm (3 N) to 7.6 mm (7 N)
from the converged statics, at 40 elements 0.75-1.3 mm, at 80 elements 0.2 mm (tendon 1
pulled; benchmarks/plant_convergence.py, docs/plant.md), so 40 is the least that tests the
observer rather than the plant's discretisation. ``<name>_truth.json``: noise-free tip and
markers at the mocap times, and the settings.
"""

import json
import os
import sys

import numpy as np

from tendoscope.experiment.recording import save_recording
from tendoscope.experiment.synthetic import RandomPull
from tendoscope.model.robotfile import dump_robot
from tendoscope.plant import disk_guided, record
from tendoscope.setups import preset
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot
from tendoscope.simulation.inputs import Waveform

HERE = os.path.dirname(os.path.abspath(__file__))
DURATION = {"prototype_random": 10.0, "paper3_circle": 6.0}
"""Recording length [s] per fixture."""


def write(name, robot, u_fun, gravity, settings, **kw):
    rec, truth = record(robot, u_fun, DURATION[name], seed=0, gravity=gravity, **kw)
    save_recording(os.path.join(HERE, name + ".csv"), rec, t_decimals=5, y_decimals=7,
                   force_decimals=3, position_decimals=5)
    with open(os.path.join(HERE, name + "_robot.toml"), "w") as f:
        f.write(dump_robot(robot))
    out = {"robot": robot.name, "gravity_m_s2": list(gravity), "duration_s": DURATION[name],
           "law": "native", "n_elements": truth["n_elements"], "dt_s": truth["dt"],
           "wall_time_s": truth["wall_time_s"], **settings,
           "t_mocap": np.round(truth["t_mocap"], 6).tolist(),
           "tip_m": np.round(truth["tip"], 7).tolist(),
           "markers_m": np.round(truth["markers"], 7).tolist()}
    with open(os.path.join(HERE, name + "_truth.json"), "w") as f:
        json.dump(out, f)
    print(name, "wall", truth["wall_time_s"], "s")


def main(which):
    if "a" in which:
        pull = RandomPull(seed=1, duration=DURATION["prototype_random"], T_min=0.0, T_max=7.0, T_start=1.0)
        write("prototype_random", prototype_robot(), pull, PROTOTYPE_GRAVITY,
              {"input": "RandomPull(seed=1, T_min=0, T_max=7, T_start=1)"})
    if "b" in which:
        robot = disk_guided(preset("paper-3tendon"), n_disks=20, mu=0.1)
        w = Waveform("circle", 3, amplitude=7.0, omega=5.0)
        write("paper3_circle", robot, w, (0.0, 0.0, -9.81),
              {"input": "Waveform('circle', amplitude=7, omega=5)"})


if __name__ == "__main__":
    main(sys.argv[1:] or ["a", "b"])
