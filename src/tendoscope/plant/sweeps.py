"""Recordings of slow loading-unloading sweeps of the independent plant (issue 18): the bench
experiment that ``tendoscope identify --sweep`` calibrates friction, tendon compliance and the
load cell from (:mod:`tendoscope.experiment.identify_sweep`).

The plant is driven through tension levels with a linear ramp to each level and a hold at it
(:func:`tendoscope.plant.friction.quasi_static_sweep`'s protocol, with its extra velocity
damping so that the holds settle), and sampled throughout at the sensors' actuator rate: the
encoder reads the motor side (``y_path - c T``, elastic tendons), the load cell ``g T + o``
(gain and offset of the robot's tendons), motion capture the markers and the tip at the same
instants (one clock: a sweep is slow, the mocap rate does not matter).
"""

from __future__ import annotations

import time

import numpy as np

from tendoscope.errors import InputError, TendoscopeError, check_finite
from tendoscope.experiment.recording import Recording
from tendoscope.model.robot import Robot


def sweep_tensions(levels, ramp_time: float, hold_time: float, rate: float):
    """Sample times (K,) [s] and tensions (K, n) [N] of a ramp-and-hold sweep through
    ``levels`` (J, n) [N] from zero at ``t = 0``, sampled at ``rate`` [Hz]."""
    lv = np.asarray(levels, dtype=float)
    lv = lv.reshape(len(lv), -1)
    if len(lv) < 1 or not np.all(np.isfinite(lv)) or np.any(lv < 0):
        raise InputError("levels", lv.tolist()[:4], "tension levels >= 0 [N], one row per level")
    check_finite("ramp_time", ramp_time, positive=True, unit="s")
    check_finite("hold_time", hold_time, positive=True, unit="s")
    check_finite("rate", rate, positive=True, unit="Hz")
    knots_t, knots_T = [0.0], [np.zeros(lv.shape[1])]
    for row in lv:
        knots_t += [knots_t[-1] + ramp_time, knots_t[-1] + ramp_time + hold_time]
        knots_T += [row, row]
    n = int(round(knots_t[-1] * rate))
    t = np.arange(n + 1) / rate
    T = np.stack([np.interp(t, knots_t, np.array(knots_T)[:, j]) for j in range(lv.shape[1])], axis=1)
    return t, T


def record_sweep(robot: Robot, levels, ramp_time: float = 1.0, hold_time: float = 1.0,
                 element_length: float | None = None, gravity=(0.0, 0.0, -9.81), sensors=None,
                 seed: int = 0, marker_fractions=(0.5, 0.75, 1.0), vdamp: float | None = None,
                 progress=None, load_drift=0.0):
    """Simulate the plant of ``robot`` from rest (unloaded) through the tension ``levels``
    (J, n_tendons) [N], each reached by a ``ramp_time`` [s] ramp and held ``hold_time`` [s],
    and sample it with ``sensors`` (default :class:`~tendoscope.experiment.sensors.Sensors`).
    ``vdamp`` [1/s]: extra velocity damping (default
    :data:`~tendoscope.plant.friction.QUASI_STATIC_DAMPING` times the relaxation damping).

    Returns ``(Recording, truth)``: the recording has the motor-side encoder readings, the
    load-cell readings (``u_read = g u - o - load_drift t``, ``load_drift`` [N/s] an offset
    drifting from t = 0: :func:`~tendoscope.plant.recordings.load_cell_error`), markers at ``marker_fractions`` of L (the last
    the tip); ``truth`` the noise-free ``t``, ``y`` (path changes), ``y_motor``, ``u`` [N],
    ``tip``, ``markers`` [m] and ``wall_time_s``."""
    from tendoscope.experiment.sensors import Sensors
    from tendoscope.plant.friction import QUASI_STATIC_DAMPING
    from tendoscope.plant.recordings import load_cell_error
    from tendoscope.plant.rod import ElasticaPlant

    load_cell_error(robot, [0.0], np.zeros(robot.n_tendons), load_drift)   # checked before the run
    sensors = Sensors() if sensors is None else sensors
    t, T = sweep_tensions(levels, ramp_time, hold_time, sensors.actuator_rate)
    if T.shape[1] != robot.n_tendons:
        raise InputError("levels", T.shape[1], f"{robot.n_tendons} tension(s) per level")
    L = robot.rod.L
    mX = tuple(float(f) * L for f in marker_fractions)
    kw = {} if element_length is None else {"element_length": element_length}
    plant = ElasticaPlant(robot, gravity=gravity, extra_points=mX, **kw)
    vd = QUASI_STATIC_DAMPING * plant.relaxation_damping() if vdamp is None else float(vdamp)
    w0 = time.perf_counter()
    plant.relax(np.zeros(robot.n_tendons))
    ys, pos = [plant.y_a()], [[plant.point(X) for X in mX]]
    for k in range(1, len(t)):
        plant.advance(t[k] - t[k - 1], T[k - 1], T[k], vdamp=vd)
        ys.append(plant.y_a())
        pos.append([plant.point(X) for X in mX])
        if progress is not None and k % 100 == 0:
            progress(k / (len(t) - 1))
    y, pos = np.array(ys), np.array(pos)
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(pos))):
        raise TendoscopeError("plant sweep: non-finite results")
    u = -T
    c = np.array([float(getattr(td, "compliance", 0.0)) for td in robot.tendons])
    y_motor = y - c[None, :] * T
    rng = np.random.default_rng(seed)
    rec = Recording(
        t=t, y_a=sensors.length(y_motor), u_a=sensors.force(load_cell_error(robot, t, u, load_drift), rng),
        mocap_t=t.copy(), tip=sensors.position(pos[:, -1], rng), marker_X=mX[:-1],
        markers=sensors.position(pos[:, :-1], rng),
        metadata={"robot": robot.name, "gravity": ", ".join(f"{v:g}" for v in gravity),
                  "source": (f"tendoscope.plant sweep (PyElastica Cosserat rod, {plant.n} elements, "
                             f"ramps {ramp_time:g} s, holds {hold_time:g} s), synthetic")})
    truth = {"t": t, "y": y, "y_motor": y_motor, "u": u, "tip": pos[:, -1], "markers": pos,
             "wall_time_s": time.perf_counter() - w0, "n_elements": plant.n}
    return rec, truth
