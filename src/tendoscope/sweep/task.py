"""One sweep task: simulate the plant, estimate, and compute the metrics (one result row).

:func:`run_batch` runs a list of tasks in one process; the plants and the observer models
are kept in small per-process caches (:data:`CACHE_SIZE` each), so tasks that share a plant
run (same robot, plant basis, scenario, sensor rates, tip load, tendon subset) simulate it
once per process, and numba's kernels are loaded once per worker process. On a cluster the
engine runs each plant once with :func:`run_plant` and hands it to every batch that needs it.

Result row (tidy: one row per task; SI units)
--------------------------------------------
- ``key`` (task hash), ``status`` (``"ok"`` or ``"failed"``), ``error`` (the exception of a
  failed task, ``""`` otherwise);
- the task's grid coordinates, one column per axis named like the setting
  (``estimator.basis``, ``mismatch.E``, ...; a tendon subset as ``"[1,2]"``, ``"all"``
  for ``[]``), and ``observer_ndof``, ``n_tendons``, ``plant_ndof``;
- :data:`METRICS`: the errors of :mod:`tendoscope.experiment.evaluation` (tip error against
  the ground truth at the mocap times, including the initial transient; convergence time
  by its rules), the observability margin and detectability (PBH test,
  :mod:`tendoscope.estimation.observability`, at :data:`OBSERVABILITY_STATES` estimated
  states evenly spread over the run: the smallest margin and whether every one is
  detectable / observable), the status counts of the estimator's samples and the unknown
  tip load [N];
- :data:`TIMING`: ``wall_time_s`` (the whole task), ``cpu_time_s`` (its CPU time in the
  worker process: what the task costs on an unloaded core), ``plant_time_s`` (0 when the plant run
  came from the cache: ``plant_cached``), ``estimate_time_s`` (the estimator's updates),
  ``real_time_ratio`` (estimate time / duration), ``worker`` (host:pid). Timing columns
  differ between runs; every other column is reproducible.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import time
import warnings
from collections import OrderedDict

import numpy as np

from tendoscope.estimation.base import STATUSES
from tendoscope.sweep.spec import DERIVED

CACHE_SIZE = 8
"""Plant runs and observer models kept per worker process (least recently used dropped)."""

OBSERVABILITY_STATES = 5
"""Estimated states (evenly spread over the run) at which the PBH test is evaluated."""

METRICS = ("mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m", "initial_tip_error_m",
           "late_tip_error_m", "convergence_time_s", "tip_load_N",
           "observability_margin", "detectable", "observable") + tuple(f"n_{s}" for s in STATUSES)
"""Metric columns of a result row (see the module docstring)."""

TIMING = ("wall_time_s", "cpu_time_s", "plant_time_s", "plant_cached", "estimate_time_s", "real_time_ratio", "worker")
"""Columns that depend on the machine and the run (excluded when comparing runs)."""

_PLANT_KEYS = ("plant.", "scenario.", "sensors.rate", "sensors.mocap_rate", "load.")


class _LRU(OrderedDict):
    def get_or(self, key, make):
        if key in self:
            self.move_to_end(key)
            return self[key], True
        v = make()
        self[key] = v
        while len(self) > CACHE_SIZE:
            self.popitem(last=False)
        return v, False


_plants = _LRU()
_models = _LRU()


def plant_key(settings: dict) -> str:
    """The settings that determine the plant run (JSON text): tasks with equal keys share it
    (a run for sensors beyond the tendons carries their readings too, :func:`wants_sensors`)."""
    d = {k: v for k, v in settings.items() if k.startswith(_PLANT_KEYS)}
    if wants_sensors(settings):
        d["sensor_readings"] = True
    return json.dumps(d, sort_keys=True)


def wants_sensors(settings: dict) -> bool:
    """Whether the task's observer reads sensors beyond the tendons (the plant run then
    records the base wrench and the tip IMU)."""
    return settings.get("estimator.sensors", "tendons") != "tendons"


def format_coord(name: str, value) -> object:
    """A grid coordinate as a table cell (a list as text in brackets, ``"[1,2]"``, which
    never reads back as a number; ``"all"`` for the empty tendon subset)."""
    if isinstance(value, list):
        if name == "plant.tendons" and not value:
            return "all"
        return "[" + ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value) + "]"
    return value


def task_robots(settings: dict):
    """``(plant robot, observer robot)``: the robot file's robot with the tendon subset, and
    the same with the ``mismatch.*`` scale factors applied to E, rho, eta and disk mu."""
    from tendoscope.model.robotfile import loads_robot
    from tendoscope.model.tendon_kinds import kind_of

    robot = loads_robot(settings["plant.robot_toml"], "plant.robot", settings["plant.robot"])
    sub = settings["plant.tendons"]
    if sub:
        robot = robot.replace(tendons=tuple(robot.tendons[k - 1] for k in sub))
    rod = robot.rod
    obs_rod = dataclasses.replace(rod, E=rod.E * settings["mismatch.E"], rho=rod.rho * settings["mismatch.rho"],
                                  eta=rod.eta * settings["mismatch.eta"])
    mu = settings["mismatch.mu"]
    tendons = tuple(t if kind_of(t).friction(t) is None else kind_of(t).with_friction(t, kind_of(t).friction(t) * mu)
                    for t in robot.tendons)
    return robot, robot.replace(rod=obs_rod, tendons=tendons)


def task_sensors(settings: dict):
    """The task's :class:`~tendoscope.experiment.synthetic.Sensors` (no output rounding)."""
    from tendoscope.experiment.synthetic import Sensors

    return Sensors.from_noise(settings["sensors.encoder_step"], settings["sensors.load_cell_sigma"],
                              settings["sensors.mocap_sigma"], actuator_rate=settings["sensors.rate"],
                              mocap_rate=settings["sensors.mocap_rate"], force_step=0.0, mocap_step=0.0)


def task_observer(settings: dict):
    """The task's :class:`~tendoscope.estimation.setup.ObserverSettings` (the SDRE weights
    only for an estimator that takes them: not for the Kalman filters)."""
    from tendoscope.estimation.registry import FILTERS
    from tendoscope.estimation.setup import ObserverSettings

    kw = {"estimator": settings["estimator.type"], "basis": settings["estimator.basis"],
          "x0": settings["estimator.x0"],
          "sensors": tuple(settings.get("estimator.sensors", "tendons").split(","))}
    if kw["estimator"] not in FILTERS:
        kw.update({k: settings[f"estimator.{k}"] for k in ("Q", "R", "alpha", "substeps")})
    if settings.get("estimator.tendon_std") is not None:
        kw["tendon_std"] = settings["estimator.tendon_std"]
    if settings.get("estimator.wrench_inertia"):
        kw["wrench_inertia"] = True
    return ObserverSettings(**kw)


def sensor_readings(truth: dict, names: str, rng) -> dict | None:
    """The recording columns of the sensors beyond the tendons (``names`` as
    ``estimator.sensors``): the plant's noise-free readings (``truth["base_wrench"]``,
    ``truth["imu"]``, (K, 6) at the actuator times) plus Gaussian noise of the default
    standard deviations (:func:`tendoscope.experiment.sensors.noisy_sensor_columns`), drawn
    from ``rng`` after the tendon readings' noise. ``None`` for the tendons alone."""
    from tendoscope.experiment.sensors import noisy_sensor_columns

    return noisy_sensor_columns(truth, names, rng)


def _finite_or_none(v):
    return None if v is None else float(v)


def run_task(task: dict) -> dict:
    """Run one task (``{"key", "coords", "settings"}``, :meth:`SweepSpec.task`) and return
    its result row; an exception is recorded in the row (``status "failed"``), never raised."""
    from tendoscope.sweep.plants import PLANTS

    t0 = time.perf_counter()
    c0 = time.process_time()
    s = task["settings"]
    row = {"key": task["key"], "status": "ok", "error": ""}
    row.update({k: format_coord(k, v) for k, v in task["coords"].items()})
    row.update({k: None for k in DERIVED + METRICS})
    row.update({"plant_time_s": 0.0, "plant_cached": False, "estimate_time_s": None,
                "real_time_ratio": None, "worker": f"{socket.gethostname()}:{os.getpid()}"})
    try:
        _run(s, row, PLANTS)
    except Exception as e:  # noqa: BLE001  (a failed task is recorded, never raised)
        row["status"] = "failed"
        row["error"] = f"{type(e).__name__}: {e}".splitlines()[0][:500]
    row["wall_time_s"] = time.perf_counter() - t0
    row["cpu_time_s"] = time.process_time() - c0
    return row


def _run(s: dict, row: dict, plants: dict) -> None:
    from tendoscope.estimation.observability import observability_at
    from tendoscope.estimation.setup import observer_model, parse_basis
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.synthetic import sense
    from tendoscope.model.basis import StrainBasis

    plant_robot, obs_robot = task_robots(s)
    row["n_tendons"] = plant_robot.n_tendons
    settings = task_observer(s)
    ob = parse_basis(s["estimator.basis"], "estimator.basis")
    row["observer_ndof"] = ob.ndof if hasattr(ob, "ndof") else ob.dof     # a PodSpec has dof modes
    row["observer_family"] = getattr(ob, "family", "pod")
    row["plant_ndof"] = StrainBasis.parse(s["plant.basis"]).ndof
    sensors = task_sensors(s)
    g = tuple(s["plant.gravity"])
    tp = time.perf_counter()
    truth, cached = _plants.get_or(plant_key(s), lambda: plants[s["plant.kind"]](plant_robot, s, sensors))
    row["plant_cached"] = cached
    row["plant_time_s"] = 0.0 if cached else time.perf_counter() - tp
    rng = np.random.default_rng(s["scenario.seed"])
    rec = sense(truth, sensors, rng)
    rec.sensors = sensor_readings(truth, s.get("estimator.sensors", "tendons"), rng)
    mkey = json.dumps([s["plant.robot_toml"], s["plant.tendons"], s["estimator.basis"], g,
                       [s[f"mismatch.{p}"] for p in ("E", "rho", "mu", "eta")]])
    model, _ = _models.get_or(mkey, lambda: observer_model(obs_robot, settings, g))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # counted in the status columns
        rep = estimate_recording(rec, model, settings.estimator_only())
    row["estimate_time_s"] = rep.wall_time
    row["real_time_ratio"] = rep.real_time_ratio
    for k, v in (("mean_tip_error_m", rep.mean_tip_error), ("rms_tip_error_m", rep.rms_tip_error),
                 ("max_tip_error_m", rep.max_tip_error), ("initial_tip_error_m", rep.initial_tip_error),
                 ("late_tip_error_m", rep.late_tip_error), ("convergence_time_s", rep.convergence_time)):
        row[k] = _finite_or_none(v)
    counts = rep.status_counts()
    for st in STATUSES:
        row[f"n_{st}"] = int(counts.get(st, 0))
    mass = s["load.tip_mass"]
    row["tip_load_N"] = mass * math.sqrt(sum(v * v for v in g))
    idx = np.unique(np.linspace(0, rep.samples - 1, OBSERVABILITY_STATES).round().astype(int))
    pbh = [observability_at(model, np.concatenate([rep.q[i], rep.qdot[i]]), s["estimator.alpha"]) for i in idx]
    row["observability_margin"] = float(min(r.margin for r in pbh))
    row["detectable"] = bool(all(r.detectable for r in pbh))
    row["observable"] = bool(all(r.observable for r in pbh))
    bad = [k for k in ("mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m") if row[k] is None
           or not math.isfinite(row[k])]
    if bad or counts.get("diverged", 0):
        raise FloatingPointError(f"non-finite estimate ({', '.join(bad) or 'diverged samples'})")


def failed_row(task: dict, error: str) -> dict:
    """The row of a task that could not run (its coordinates, ``status "failed"``)."""
    return {"key": task["key"], "status": "failed", "error": error.splitlines()[0][:500],
            **{k: format_coord(k, v) for k, v in task["coords"].items()}}


def run_plant(task: dict) -> dict:
    """The plant run of ``task`` on its own (for an engine that shares it between workers):
    ``{"key": plant_key, "truth", "error", "wall_s", "cpu_s", "first": task key}``; an
    exception is returned in ``error``, never raised."""
    from tendoscope.sweep.plants import PLANTS

    s = task["settings"]
    t0, c0 = time.perf_counter(), time.process_time()
    out = {"key": plant_key(s), "truth": None, "error": "", "first": task["key"]}
    try:
        robot, _ = task_robots(s)
        truth = PLANTS[s["plant.kind"]](robot, s, task_sensors(s))
        out["truth"] = {k: v for k, v in truth.items() if k != "sim"}
    except Exception as e:  # noqa: BLE001  (recorded in the rows of the plant's tasks)
        out["error"] = f"plant: {type(e).__name__}: {e}"
    out["wall_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0
    return out


def run_batch(tasks: list[dict], plant: dict | None = None) -> list[dict]:
    """Run tasks in order in this process (sharing its caches); one row per task.
    ``plant``: the :func:`run_plant` result the tasks share, computed elsewhere (its cost is
    booked on the row of the task it was run for, as if that task had run it)."""
    if plant is not None:
        if plant["error"]:
            return [failed_row(t, plant["error"]) for t in tasks]
        _plants[plant["key"]] = plant["truth"]
        _plants.move_to_end(plant["key"])
    rows = [run_task(t) for t in tasks]
    if plant is not None:
        for r in rows:
            if r["key"] == plant["first"] and r["status"] == "ok":
                r.update(plant_time_s=plant["wall_s"], plant_cached=False,
                         wall_time_s=r["wall_time_s"] + plant["wall_s"], cpu_time_s=r["cpu_time_s"] + plant["cpu_s"])
    return rows
