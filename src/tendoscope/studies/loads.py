"""The unknown-load scenario of issue 10 (load estimation, EKF/UKF comparison).

A simulated three-tendon run (the paper's rod and Table I tendons, gravity) with a constant
tip force, unknown to the observer, switched on and off: off on ``[0, t_on)``, on on
``[t_on, t_off)``, off after. The plant has a richer basis (``LOAD_PLANT_BASIS``, 13 DoF)
than the observers (the 7-DoF ``FIG3_BASIS``), so the estimators never see their own model
(no inverse crime). Choices made here (the issue leaves them open), in one place:
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import preset
from tendoscope.setups.paper import FIG3_BASIS, GRAVITY, PLANT_ATOL, PLANT_RTOL, SAMPLE_RATE_HZ
from tendoscope.simulation.inputs import Waveform
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics

LOAD_PLANT_BASIS = "ky=3,kz=3,ex=2"
"""Plant basis of the load-step run (13 DoF; the observers use ``FIG3_BASIS``, 7 DoF)."""
LOAD_STEP_FORCE = (0.0, 0.12, -0.1)
"""[N] spatial frame, at the tip: the unknown load (|F| = 0.156 N)."""
LOAD_STEP_WINDOW = (2.0, 5.0)
"""[s] the load is on over ``[t_on, t_off)``; the run lasts ``LOAD_STEP_DURATION``."""
LOAD_STEP_DURATION = 8.0
LOAD_SETTLING_S = 1.0
"""[s] settling time after each switch before the load error is judged."""
LOAD_STEP_INPUT = Waveform("circle", 3, 2.0, 2.0)
"""Tensions of the load-step run: the circle input, 2 N at 2 rad/s (slow, moderate
bending, so the load and the actuation are of similar size)."""


@dataclass
class LoadStepRun:
    """Plant samples at ``SAMPLE_RATE_HZ``: ``t``, ``y_a``, ``u_a``, true ``tip`` (K, 3) [m]
    and the true tip force ``force`` (K, 3) [N, spatial]."""

    t: np.ndarray
    y_a: np.ndarray
    u_a: np.ndarray
    tip: np.ndarray
    force: np.ndarray
    plant: GVSModel


def load_step_run(duration: float = LOAD_STEP_DURATION, force=LOAD_STEP_FORCE,
                  window=LOAD_STEP_WINDOW, basis: str = LOAD_PLANT_BASIS) -> LoadStepRun:
    """Simulate the load-step run (module docstring)."""
    robot = preset("paper-3tendon")
    L = robot.rod.L
    plant = GVSModel(robot, basis, Loads(GRAVITY, (PointLoad(L, tuple(force)),)))
    t0, t1 = window

    def u_e(t):
        return np.array([1.0, 1.0 if t0 <= t < t1 else 0.0])

    q0 = solve_statics(plant, np.zeros(3), u_e(-1.0), raise_on_fail=True).q
    sim = simulate(plant, duration, LOAD_STEP_INPUT, u_e, x0=np.concatenate([q0, np.zeros(plant.n)]),
                   dt_out=1.0 / SAMPLE_RATE_HZ, rtol=PLANT_RTOL, atol=PLANT_ATOL)
    if not sim.success:
        raise RuntimeError(f"plant simulation failed: {sim.message}")
    F = np.array([u_e(t)[1] * np.asarray(force) for t in sim.t])
    return LoadStepRun(sim.t, sim.y_a, sim.u_a, sim.tip, F, plant)


def observer_model() -> GVSModel:
    """The observers' model of the load-step run (7 DoF, gravity known)."""
    return GVSModel(preset("paper-3tendon"), FIG3_BASIS, Loads(GRAVITY))


def settled_mask(t, window=LOAD_STEP_WINDOW, settling: float = LOAD_SETTLING_S):
    """Samples at least ``settling`` seconds after the start and after each switch."""
    t = np.asarray(t)
    t0, t1 = window
    return ((t >= settling) & (t < t0)) | ((t >= t0 + settling) & (t < t1)) | (t >= t1 + settling)


def as_recording(run: LoadStepRun):
    """The run as a :class:`~tendoscope.experiment.recording.Recording` with the true tip
    and the true tip force (``Fext_*``) as ground truth at every sample."""
    from tendoscope.experiment.recording import Recording

    return Recording(run.t, run.y_a, run.u_a, mocap_t=run.t, tip=run.tip, fext=run.force,
                     metadata={"gravity": ", ".join(f"{g:g}" for g in GRAVITY),
                               "source": f"tendoscope load-step run, plant {run.plant.basis.spec}"})


def elastica_load_step(duration: float = LOAD_STEP_DURATION, force=LOAD_STEP_FORCE, window=LOAD_STEP_WINDOW,
                       seed: int = 0, progress=None):
    """The load-step run on the independent PyElastica plant (:mod:`tendoscope.plant`,
    optional extra ``plant``): same robot, input, gravity and tip force as
    :func:`load_step_run`, the force added to the plant's tip node over ``window``. Sampled
    at 100 Hz with the paper's sensors (:class:`~tendoscope.experiment.synthetic.Sensors`:
    quantised encoder, load-cell noise); ground truth (noise-free) tip and tip force at the
    same times. Returns a :class:`~tendoscope.experiment.recording.Recording`."""
    from tendoscope.plant.recordings import DYNAMIC_ELEMENT_LENGTH

    return _elastica_step(preset("paper-3tendon"), lambda t: np.asarray(LOAD_STEP_INPUT(t), dtype=float),
                          force, window, duration, DYNAMIC_ELEMENT_LENGTH, seed, progress,
                          "tendoscope.plant (PyElastica) load-step run")


ONE_TENDON_STEP_FORCE = (0.0, 0.0, -0.1)
"""[N] spatial frame, at the tip: the unknown load of :func:`elastica_one_tendon_load_step`
(a 10 g weight)."""
ONE_TENDON_STEP_ELEMENTS = 20
"""Elements of the plant rod of :func:`elastica_one_tendon_load_step` (7 s of one core per
simulated second; its tip is 0.1-1.9 mm off the 40-element rod's, docs/plant.md)."""


def one_tendon_step_input(t: float) -> np.ndarray:
    """``u_a`` [N] (``-T``) of :func:`elastica_one_tendon_load_step`: ``T = 2.5 + 1.5 sin(2 t)``
    (1-4 N, slow against the first mode)."""
    return np.array([-(2.5 + 1.5 * np.sin(2.0 * t))])


def elastica_one_tendon_load_step(duration: float = LOAD_STEP_DURATION, force=ONE_TENDON_STEP_FORCE,
                                  window=LOAD_STEP_WINDOW, seed: int = 0, progress=None):
    """A one-tendon load-step run on the PyElastica plant: the ``prototype`` preset (disk
    tendon with friction), :data:`ONE_TENDON_STEP_ELEMENTS` elements, gravity, the input
    :func:`one_tendon_step_input`, ``force`` at the tip over ``window`` (issue 19, item 5: what the
    few-readings load prior costs where a load is really applied; tests/data/plant/one_tendon_load_step.csv)."""
    robot = preset("prototype")
    return _elastica_step(robot, one_tendon_step_input, force, window, duration,
                          robot.rod.L / ONE_TENDON_STEP_ELEMENTS, seed, progress,
                          f"tendoscope.plant (PyElastica) one-tendon load-step run, {ONE_TENDON_STEP_ELEMENTS} elements",
                          robot_name="prototype")


def _elastica_step(robot, u_fun, force, window, duration, element_length, seed, progress, source, robot_name=None):
    """The plant run of :func:`elastica_load_step` for ``robot`` under ``u_fun(t)`` = ``u_a`` [N]."""
    from tendoscope.experiment.recording import Recording
    from tendoscope.experiment.synthetic import Sensors
    from tendoscope.plant.rod import ElasticaPlant

    L = robot.rod.L
    plant = ElasticaPlant(robot, element_length=element_length, gravity=GRAVITY)
    k_tip = plant.node_index(L)
    F = np.asarray(force, dtype=float)
    h = 1.0 / SAMPLE_RATE_HZ
    K = int(round(duration / h)) + 1

    def tension(t):
        return -np.asarray(u_fun(t), dtype=float)

    plant.relax(tension(0.0))
    plant.t = 0.0
    t0, t1 = window
    on = False
    ts, ys, us, tips, Fs = [], [], [], [], []
    for k in range(K):
        t = k * h
        want = t0 <= t + 1e-12 < t1
        if want != on:
            plant.Fext[:, k_tip] += F if want else -F
            on = want
        ts.append(t)
        ys.append(plant.y_a())
        us.append(np.asarray(u_fun(t), dtype=float))
        tips.append(plant.tip())
        Fs.append(F if on else np.zeros(3))
        if k < K - 1:
            plant.advance(h, tension(t), tension(t + h))
        if progress is not None and k % 50 == 0:
            progress(k / K)
    s = Sensors()
    rng = np.random.default_rng(seed)
    ts = np.array(ts)
    meta = {"gravity": ", ".join(f"{g:g}" for g in GRAVITY), "source": source}
    if robot_name is not None:
        meta["robot"] = robot_name
    return Recording(ts, s.length(np.array(ys)), s.force(np.array(us), rng), mocap_t=ts, tip=np.array(tips),
                     fext=np.array(Fs), metadata=meta)
