"""Plant registry of the sweep: who simulates the "true" robot of a task.

``PLANTS[kind](robot, settings, sensors) -> truth`` simulates ``robot`` (the plant's
robot, tendon subset applied, true parameters) under the task's scenario and returns the
noise-free truth at the sensors' sample times, in the format of
:func:`tendoscope.experiment.synthetic.plant_truth` (``t_act``, ``y``, ``u``, ``t_mocap``,
``tip``, ``markers``, ``robot``, ``basis``, ``gravity``, ``marker_X``). ``settings`` is the
task's flat settings dict (:mod:`tendoscope.sweep.spec`).

- ``"gvs"``: tendoscope's own GVS model in basis ``plant.basis``, stiff integrator at
  ``plant.rtol``, from rest at the static equilibrium under the first forces.
- ``"elastica"``: the independent PyElastica Cosserat rod (:mod:`tendoscope.plant`, extra
  ``tendoscope[plant]``; registered only when PyElastica is installed), through
  :func:`tendoscope.plant.recordings.record` with its default discretisation and law;
  ``plant.basis`` and ``plant.rtol`` do not apply, and it takes no tip load. It shares no
  code with the GVS model, so observer errors against it contain no inverse crime; it is
  explicit and slow (about 17 s of CPU per simulated second for the paper rod).
"""

from __future__ import annotations

import importlib.util

from tendoscope.model.robot import Robot


def scenario_input(settings: dict, n_tendons: int):
    """The task's tension input ``t -> u_a`` [N] (a :class:`~tendoscope.simulation.inputs.Waveform`;
    ``scenario.seed`` seeds a random input unless its string gives ``seed=``)."""
    import dataclasses

    from tendoscope.simulation.inputs import parse_input

    text = settings["scenario.input"]
    w = parse_input(text, n_tendons)
    if w.kind == "random" and "seed=" not in text:
        w = dataclasses.replace(w, seed=int(settings["scenario.seed"]))
    return w


def gvs_plant(robot: Robot, settings: dict, sensors) -> dict:
    """The GVS plant (see the module docstring). With ``estimator.sensors`` beyond the
    tendons, also (both, whichever is asked) the plant's own noise-free base wrench (the rod on the base, its momentum
    balance with the inertial terms, tendons internal: ``truth["base_wrench"]``) and tip
    IMU (``truth["imu"]``), (K, 6) at the actuator times."""
    import numpy as np

    from tendoscope.experiment.synthetic import plant_model, plant_truth

    u = scenario_input(settings, robot.n_tendons)
    g = tuple(settings["plant.gravity"])
    tip_mass = settings["load.tip_mass"]
    truth = plant_truth(robot, u, settings["scenario.duration"], sensors, settings["plant.basis"],
                        g, rtol=settings["plant.rtol"], tip_mass=tip_mass)
    if settings.get("estimator.sensors", "tendons") == "tendons":
        return truth
    from tendoscope.model.measurement_imu import TipIMU
    from tendoscope.model.measurement_wrench import BaseWrench

    sim = truth["sim"]
    m = plant_model(robot, settings["plant.basis"], tip_load=tip_mass > 0, gravity=g)
    ue = np.array([1.0, float(tip_mass)]) if tip_mass > 0 else None
    idx = np.searchsorted(sim.t, truth["t_act"] - 1e-9)
    bw = BaseWrench(m, inertia=True)
    imu = TipIMU(m, gravity=g) if any(v != 0 for v in g) else None
    W, A = [], []
    for i, ua in zip(idx, truth["u"], strict=True):
        x = np.concatenate([sim.q[i], sim.qdot[i]])
        W.append(bw.wrench(x, ua, ue))
        if imu is not None:
            A.append(imu.h(x))
    truth["base_wrench"] = np.array(W)
    truth["imu"] = np.array(A) if imu is not None else None
    return truth


def elastica_plant(robot: Robot, settings: dict, sensors) -> dict:
    """The PyElastica plant (see the module docstring)."""
    from tendoscope.plant.recordings import record
    from tendoscope.setups.prototype import MARKER_FRACTIONS

    g = tuple(settings["plant.gravity"])
    u = scenario_input(settings, robot.n_tendons)
    imu = settings.get("estimator.sensors", "tendons") != "tendons"
    _, truth = record(robot, u, settings["scenario.duration"], sensors, gravity=g,
                      marker_fractions=MARKER_FRACTIONS, imu=imu)
    truth.update(robot=robot.name, basis="elastica", gravity=g,
                 marker_X=tuple(f * robot.rod.L for f in MARKER_FRACTIONS))
    return truth


PLANTS = {"gvs": gvs_plant}
"""Plant simulators by ``plant.kind``."""

if importlib.util.find_spec("elastica") is not None:
    PLANTS["elastica"] = elastica_plant
