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
    """The GVS plant (see the module docstring)."""
    from tendoscope.experiment.synthetic import plant_truth

    u = scenario_input(settings, robot.n_tendons)
    return plant_truth(robot, u, settings["scenario.duration"], sensors, settings["plant.basis"],
                       tuple(settings["plant.gravity"]), rtol=settings["plant.rtol"],
                       tip_mass=settings["load.tip_mass"])


def elastica_plant(robot: Robot, settings: dict, sensors) -> dict:
    """The PyElastica plant (see the module docstring)."""
    from tendoscope.plant.recordings import record
    from tendoscope.setups.prototype import MARKER_FRACTIONS

    g = tuple(settings["plant.gravity"])
    u = scenario_input(settings, robot.n_tendons)
    _, truth = record(robot, u, settings["scenario.duration"], sensors, gravity=g,
                      marker_fractions=MARKER_FRACTIONS)
    truth.update(robot=robot.name, basis="elastica", gravity=g,
                 marker_X=tuple(f * robot.rod.L for f in MARKER_FRACTIONS))
    return truth


PLANTS = {"gvs": gvs_plant}
"""Plant simulators by ``plant.kind``."""

if importlib.util.find_spec("elastica") is not None:
    PLANTS["elastica"] = elastica_plant
