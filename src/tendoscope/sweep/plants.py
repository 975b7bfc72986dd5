"""Plant registry of the sweep: who simulates the "true" robot of a task.

``PLANTS[kind](robot, settings, sensors) -> truth`` simulates ``robot`` (the plant's
robot, tendon subset applied, true parameters) under the task's scenario and returns the
noise-free truth at the sensors' sample times, in the format of
:func:`tendoscope.experiment.synthetic.plant_truth` (``t_act``, ``y``, ``u``, ``t_mocap``,
``tip``, ``markers``, ``robot``, ``basis``, ``gravity``, ``marker_X``). ``settings`` is the
task's flat settings dict (:mod:`tendoscope.sweep.spec`).

- ``"gvs"``: tendoscope's own GVS model in basis ``plant.basis``, stiff integrator at
  ``plant.rtol``, from rest at the static equilibrium under the first forces.
- ``"elastica"``: the key reserved for an independent PyElastica Cosserat plant; it is not
  part of this version, so a spec asking for it is an input error. A plant module
  registers itself with ``PLANTS["elastica"] = fn`` (same signature).
"""

from __future__ import annotations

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


PLANTS = {"gvs": gvs_plant}
"""Plant simulators by ``plant.kind``."""
