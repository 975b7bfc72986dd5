"""Plant recordings: run the independent PyElastica plant under a tension input and sample it
with the paper's sensor model (:class:`tendoscope.experiment.synthetic.Sensors`)."""

from __future__ import annotations

import math

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.experiment.recording import Recording
from tendoscope.model.robot import DiskTendon, Robot

DYNAMIC_ELEMENT_LENGTH = 0.25 / 40
"""Element length [m] of the plant in recordings (40 elements on the 0.25 m rods): the tip
moves by 0.2-0.35 mm between 40 and 80 elements under 3 N (docs/plant.md). The explicit
Kelvin-Voigt step limit scales with its square: about 35 s of one core per simulated second
for the prototype (7 s at 20 elements, whose tip is 0.1-1.9 mm off)."""


def disk_guided(robot: Robot, n_disks: int = 20, mu: float = 0.1) -> Robot:
    """``robot`` with every continuous tendon replaced by a disk-guided one: ``n_disks``
    evenly spaced disks (``X_i = i X_end / n_disks``) with the holes at the continuous
    routing's offset, base hole at its offset at X = 0, capstan friction ``mu``."""
    from tendoscope.model.tendon_kinds import CONTINUOUS, kind_of

    tendons = []
    L = robot.rod.L
    for t in robot.tendons:
        if kind_of(t) is CONTINUOUS:
            a, b = t.span(L)
            X = np.array([b * (i + 1) / n_disks for i in range(n_disks)])
            y, z, _, _ = t.offset(X, robot.rod)
            y0, z0, _, _ = t.offset(np.array([0.0]), robot.rod)
            tendons.append(DiskTendon(tuple(X), tuple(zip(y, z, strict=True)), mu=mu,
                                      base_offset=(float(y0[0]), float(z0[0])), name=t.name))
        else:
            tendons.append(t)
    return robot.replace(tendons=tuple(tendons), name=f"{robot.name}-disks{n_disks}")


def load_cell_error(robot: Robot, t, u, drift=0.0) -> np.ndarray:
    """What the plant's load cells read, ``u_read`` (K, n) [N], for the true actuator forces
    ``u`` (K, n) [N] (``u = -T``) at the times ``t`` (K,) [s]: a cell with the ``load_gain`` g
    and ``load_offset`` o of its tendon in ``robot`` and an offset that drifts linearly at
    ``drift`` [N/s] (scalar or one per tendon, default 0) from ``t = 0`` reads
    ``T_read = g T + o + drift t``, i.e. ``u_read = g u - o - drift t`` (before the cell's
    noise). The plant's own bookkeeping of the sensor error (the estimators' correction is
    :class:`~tendoscope.estimation.tendon_effects.LoadCellCorrection`).

    The error is in the sensor only (under force control the rod feels ``T`` whatever the cell
    reads), so applying it to the force column of a recording made with ideal cells gives the
    recording of the same run with this cell, except that the noise already in the column is
    scaled by ``g`` too."""
    n = robot.n_tendons
    g = np.array([float(getattr(td, "load_gain", 1.0)) for td in robot.tendons])
    o = np.array([float(getattr(td, "load_offset", 0.0)) for td in robot.tendons])
    r = np.broadcast_to(np.asarray(drift, dtype=float), (n,))
    if not np.all(np.isfinite(r)):
        raise InputError("load_drift", np.asarray(drift).tolist(), "a finite offset drift rate [N/s] (one, or one per tendon)")
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    return g[None, :] * np.asarray(u, dtype=float).reshape(-1, n) - o[None, :] - r[None, :] * t


def record(robot: Robot, u_fun, duration: float, sensors=None, seed: int = 0,
           law: str = "native", gravity=(0.0, 0.0, -9.81), marker_fractions=(0.5, 0.75, 1.0),
           element_length: float = DYNAMIC_ELEMENT_LENGTH, progress=None, rng=None,
           imu: bool = False, load_drift=0.0):
    """Simulate the plant of ``robot`` under ``u_fun`` (``t [s] -> u_a [N]``, ``u = -T``)
    for ``duration`` [s], from rest at its static equilibrium under ``u_fun(0)`` (reached by
    :func:`start_up`: hysteretic benches are loaded from rest), and sample
    it with ``sensors`` (default :class:`~tendoscope.experiment.synthetic.Sensors`: actuators
    at 100 Hz, encoder-quantised ``y_a``, load-cell noise; mocap at 90 Hz with 0.3 mm noise
    on the markers at ``marker_fractions`` of L, the last one the tip). Noise seeded by
    ``seed`` (or drawn from the generator ``rng`` if given). The tension is linear between the samples of the 900 Hz base clock.

    Elastic tendons (``compliance`` c [m/N] of a tendon): the encoder reads the motor side,
    ``y_motor = y_path - c T`` (the stretch under the tension ``T`` reeled in on top of the
    plant's path change). Load cells with ``load_gain`` g and ``load_offset`` o read
    ``g T + o``, plus ``load_drift * t`` (``load_drift`` [N/s], scalar or per tendon: an
    offset drifting linearly from t = 0; :func:`load_cell_error`).

    Returns ``(Recording, truth)``; ``truth`` holds the noise-free arrays ``t_act``, ``y``
    (K, n) [m] (path changes through the plant), ``y_motor`` (what the encoder reads), ``u``
    (K, n) [N], ``t_mocap``, ``tip`` (M, 3) [m], ``markers`` (M, m, 3) [m]
    (spatial frame) and ``wall_time_s``. ``imu``: also a tip IMU at the actuator times,
    from the plant's own tip element (:func:`plant_imu`): ``truth["imu"]`` (K, 6) and the
    recording's sensor columns ``imu_gx..imu_wz`` with the noise of
    :mod:`tendoscope.setups.sensors`.
    """
    import time

    from tendoscope.experiment.sensors import Sensors
    from tendoscope.plant.rod import ElasticaPlant

    sensors = Sensors() if sensors is None else sensors
    check_finite("duration", duration, positive=True, unit="s")
    load_cell_error(robot, [0.0], np.zeros(robot.n_tendons), load_drift)   # checked before the run
    L = robot.rod.L
    mX = tuple(float(f) * L for f in marker_fractions)
    plant = ElasticaPlant(robot, element_length=element_length, law=law, gravity=gravity,
                          extra_points=mX)
    fa, fm = sensors.actuator_rate, sensors.mocap_rate
    if abs(fa - round(fa)) > 1e-9 or abs(fm - round(fm)) > 1e-9:
        raise InputError("sensors", (fa, fm), "integer sample rates [Hz]")
    base = math.lcm(int(round(fa)), int(round(fm)))
    ka, km = base // int(round(fa)), base // int(round(fm))
    nb = int(round(duration * base))

    def tension(t):
        u = np.asarray(u_fun(t), dtype=float).reshape(robot.n_tendons)
        return np.maximum(-u, 0.0)

    w0 = time.perf_counter()
    start_up(plant, tension(0.0))
    plant.t = 0.0
    t_act, y, u, t_moc, pos, imu_rows = [], [], [], [], [], []
    for i in range(nb + 1):
        t = i / base
        if i % ka == 0:
            t_act.append(t)
            y.append(plant.y_a())
            u.append(np.asarray(u_fun(t), dtype=float).reshape(robot.n_tendons))
            if imu:
                imu_rows.append(plant_imu(plant, gravity))
        if i % km == 0:
            t_moc.append(t)
            pos.append([plant.point(X) for X in mX])
        if i < nb:
            plant.advance(1.0 / base, tension(t), tension((i + 1) / base))
        if progress is not None and i % 90 == 0:
            progress(i / nb)
    wall = time.perf_counter() - w0
    t_act, y, u = np.array(t_act), np.array(y), np.array(u)
    t_moc, pos = np.array(t_moc), np.array(pos)
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(pos))):
        from tendoscope.errors import TendoscopeError
        raise TendoscopeError("plant recording: non-finite results")
    # elastic tendons (the plant's own bookkeeping): the encoder is on the motor side, which
    # has reeled in the tendon's stretch c T on top of the path change through the rod
    c = np.array([float(getattr(td, "compliance", 0.0)) for td in robot.tendons])
    y_motor = y - c[None, :] * np.maximum(-u, 0.0)
    # load cells with a gain, an offset and its drift: T_read = g T + o + drift t
    u_read = load_cell_error(robot, t_act, u, load_drift)
    rng = np.random.default_rng(seed) if rng is None else rng
    rec = Recording(
        t=t_act, y_a=sensors.length(y_motor), u_a=sensors.force(u_read, rng), mocap_t=t_moc,
        tip=sensors.position(pos[:, -1], rng), marker_X=mX[:-1],
        markers=sensors.position(pos[:, :-1], rng),
        metadata={"robot": robot.name, "gravity": ", ".join(f"{g:g}" for g in gravity),
                  "source": (f"tendoscope.plant (PyElastica Cosserat rod, {plant.n} elements, "
                             f"law {law}, dt {plant.dt:.3g} s), synthetic"),
                  "sensors": (f"encoder {sensors.encoder_counts} counts/rev on r = "
                              f"{sensors.pulley_radius * 1e3:g} mm; load cell noise "
                              f"{sensors.force_noise:g} N{_drift_note(load_drift)}; mocap {fm:g} Hz, noise "
                              f"{sensors.mocap_noise * 1e3:g} mm")})
    if imu:
        from tendoscope.experiment.sensors import noisy_sensor_columns

        A = np.array(imu_rows)
        rec.sensors = noisy_sensor_columns({"imu": A}, ("imu",), rng)
    truth = {"t_act": t_act, "y": y, "y_motor": y_motor, "u": u, "t_mocap": t_moc, "tip": pos[:, -1],
             "markers": pos, "wall_time_s": wall, "n_elements": plant.n, "dt": plant.dt}
    if imu:
        truth["imu"] = A
    return rec, truth


def _drift_note(drift) -> str:
    """The recording header's note of a load-cell offset drift ("" without)."""
    r = np.atleast_1d(np.asarray(drift, dtype=float))
    return "" if not np.any(r) else ", offset drift " + ", ".join(f"{v:g}" for v in r) + " N/s"


START_RAMP_TIME = 1.0
"""[s] quasi-static loading ramp from rest to the first sample's tension of a recording of a
plant with hysteretic friction (:func:`start_up`). Our choice: 1 s, as the sweeps' ramps
(:data:`~tendoscope.plant.friction.QUASI_STATIC_DAMPING`)."""


def start_up(plant, T0) -> float:
    """Bring ``plant`` to rest under the tensions ``T0`` [N] before a recording; returns the
    simulated time used [s]. Capstan tendons: one :meth:`~ElasticaPlant.relax` from the
    straight rod. Hysteretic tendons (a pre-sliding length > 0): the friction state depends
    on the path, and a relaxation that jumps to ``T0`` swings the rod through it, sliding the
    tendon both ways at every disk; without the Kelvin-Voigt damping (the first attempt of
    :meth:`~ElasticaPlant.relax`) the tensioned rod flutters, the friction states flipping
    at every disk (the 20-element prototype at 2 N did not settle, docs/friction.md). The
    bench is loaded from rest instead: relax at zero tension, a :data:`START_RAMP_TIME` ramp
    to ``T0`` with the physical (Kelvin-Voigt) and the quasi-static velocity damping, then
    the damped relaxation only. The friction states are then the loading states (+1 wherever
    the tendon slid in)."""
    from tendoscope.plant.friction import QUASI_STATIC_DAMPING

    T0 = np.asarray(T0, dtype=float)
    if not np.any(plant.t_delta > 0) or not np.any(T0 > 0):
        return plant.relax(T0)
    zero = np.zeros_like(T0)
    used = plant.relax(zero)
    plant.advance(START_RAMP_TIME, zero, T0, vdamp=QUASI_STATIC_DAMPING * plant.relaxation_damping())
    return used + START_RAMP_TIME + plant.relax(T0, undamped_first=False)


def plant_imu(plant, gravity) -> np.ndarray:
    """A tip IMU from the plant's own state (6,): the gravity direction and the angular
    velocity [rad/s] in the tip cross-section's frame (X = L,
    :meth:`~tendoscope.plant.rod.ElasticaPlant.tip_frame`, not the last element's, which is
    the frame half an element before the tip), expressed on the model's cross-section axes
    (``Q0^T Q_tip``: the plant's directors ``Q`` map spatial vectors to material
    components; ``Q0`` is the straight rod's, the model's local frame at rest is the
    spatial frame)."""
    g = np.asarray(gravity, dtype=float)
    gh = g / np.linalg.norm(g)
    Qt = plant.tip_frame()
    return np.concatenate([plant.Q0.T @ (Qt @ gh), plant.Q0.T @ plant.tip_angular_velocity()])


def static_tests(robot: Robot, masses, tensions, sensors, rng, gravity, marker_fractions=(0.5, 0.75, 1.0),
                 law: str = "native", element_length: float = DYNAMIC_ELEMENT_LENGTH):
    """Plant version of :func:`tendoscope.experiment.synthetic.static_tests`: noisy marker
    readings (n_tests, m, 3) [m] of static equilibria with ``masses`` [kg] hung at the tip
    (force ``mass * gravity``) and tendon ``tensions`` [N] (all tendons), and the noise-free
    positions."""
    from tendoscope.plant.rod import ElasticaPlant

    L = robot.rod.L
    mX = tuple(float(f) * L for f in marker_fractions)
    g = np.asarray(gravity, dtype=float)
    clean = []
    state = None
    for mass, T in zip(masses, tensions, strict=True):
        plant = ElasticaPlant(robot, element_length=element_length, law=law, gravity=gravity,
                              point_loads=[(L, tuple(float(mass) * g), (0.0, 0.0, 0.0))],
                              extra_points=mX)
        if state is not None:
            plant.set_state(state)
        plant.relax([float(T)] * robot.n_tendons)
        state = plant.state()
        clean.append([plant.point(X) for X in mX])
    clean = np.array(clean)
    return sensors.position(clean, rng, averaged=sensors.static_samples), clean


def free_response(robot: Robot, release_mass: float, duration: float, sensors, rng, gravity,
                  law: str = "native", element_length: float = DYNAMIC_ELEMENT_LENGTH):
    """Plant version of :func:`tendoscope.experiment.synthetic.free_response`: tip positions
    at the mocap rate after a tip weight ``release_mass`` [kg] is released at t = 0 from
    static equilibrium (tendons slack): ``(t, noisy, clean)``."""
    from tendoscope.plant.rod import ElasticaPlant

    L = robot.rod.L
    g = np.asarray(gravity, dtype=float)
    zero = [0.0] * robot.n_tendons
    loaded = ElasticaPlant(robot, element_length=element_length, law=law, gravity=gravity,
                           point_loads=[(L, tuple(float(release_mass) * g), (0.0, 0.0, 0.0))])
    loaded.relax(zero)
    plant = ElasticaPlant(robot, element_length=element_length, law=law, gravity=gravity)
    s = loaded.state()
    s.t = 0.0
    plant.set_state(s)
    fm = sensors.mocap_rate
    n = int(round(duration * fm))
    t, tip = [], []
    for i in range(n + 1):
        t.append(i / fm)
        tip.append(plant.tip())
        if i < n:
            plant.advance(1.0 / fm, zero)
    t, tip = np.array(t), np.array(tip)
    return t, sensors.position(tip, rng), tip


def example_plant(element_length: float | None = None):
    """This plant as the example generator's
    :class:`~tendoscope.experiment.synthetic.ExamplePlant` (``tendoscope example generate
    --plant elastica``): native law, elements of ``element_length`` [m] (default the robot's
    length over :data:`~tendoscope.setups.prototype.EXAMPLE_PLANT_ELEMENTS`), markers at
    :data:`~tendoscope.setups.prototype.MARKER_FRACTIONS` of L."""
    from tendoscope.experiment.synthetic import ExamplePlant
    from tendoscope.setups.prototype import EXAMPLE_PLANT_ELEMENTS, MARKER_FRACTIONS

    def h(robot):
        return robot.rod.L / EXAMPLE_PLANT_ELEMENTS if element_length is None else element_length

    def rec(robot, u_fun, duration, sensors, rng, gravity, progress=None):
        return record(robot, u_fun, duration, sensors, gravity=gravity, rng=rng,
                      marker_fractions=MARKER_FRACTIONS, progress=progress, element_length=h(robot))[0]

    def tests(robot, masses, tensions, sensors, rng, gravity):
        return static_tests(robot, masses, tensions, sensors, rng, gravity, element_length=h(robot))

    def free(robot, mass, duration, sensors, rng, gravity):
        return free_response(robot, mass, duration, sensors, rng, gravity, element_length=h(robot))

    return ExamplePlant("elastica", rec, tests, free)
