"""The prototype experiment (paper Section V) and the generator of the shipped example.

Set-up (our choices where the paper is silent)
----------------------------------------------
- Robot: the ``prototype`` preset (:func:`tendoscope.setups.prototype.prototype_robot`): the paper's
  tapered rod (L = 0.25 m, r = 12.5 -> 3 mm, E = 2 MPa, rho = 1121 kg/m^3, nu = 0.5,
  eta = 3.3 kPa*s) with one disk-guided tendon on +z (actuator 1 of Table I), mu = 0.1;
  10 guide disks, holes 2 mm outside the body surface.
- Orientation: :data:`PROTOTYPE_GRAVITY` -- the rod is clamped horizontally along +x with
  the tendon on top (+z); gravity points to -z, so pulling the tendon lifts the tip.
- Sensors (:class:`Sensors`): actuators sampled at 100 Hz; the tendon length change is
  the pulley rotation read by a 4096 counts/rev magnetic encoder on a 6 mm-radius pulley
  (resolution 2 pi 6 mm / 4096 = 9.2 um, quantised, zeroed on the straight rod); the force is
  a 20 N load cell with 0.05 % F.S. accuracy, modelled as Gaussian noise of std 0.01 N
  (written to 1 mN); motion capture at 90 Hz on the same clock, markers on the centre line at
  L/2, 3L/4 and L (the tip), Gaussian noise of std 0.3 mm per coordinate (written to 10 um);
  a static-test reading is the mean of 1 s of motion capture (noise 0.3 mm / sqrt(90)).

The shipped example (``tendoscope/data``, :func:`generate_example`)
-------------------------------------------------------------------
An *independent plant* -- for the shipped files the PyElastica discrete Cosserat
rod of :mod:`tendoscope.plant` (``tendoscope example generate``'s default; handed in as an
:class:`ExamplePlant`, :func:`tendoscope.plant.recordings.example_plant`; native law,
:data:`EXAMPLE_PLANT_ELEMENTS` = 40 elements, Kelvin-Voigt damping, capstan friction at the
disks; docs/plant.md), or (``--plant gvs``, :func:`gvs_example_plant`) tendoscope's own model at
:data:`PLANT_BASIS` (``ky=5,ex=2``, 9 DoF, the stiff integrator at rtol 1e-6) -- produces

``example_recording.csv``
    35 s under a random pulling input (:class:`RandomPull`): the ``Waveform("random")``
    signal (seeded, 2 Hz bandwidth, below the first bending mode at about 4 Hz) mapped
    affinely onto tensions over :data:`EXAMPLE_PULL_RANGE_N`: the prototype's full pulling
    range 0-7 N on the elastica plant (0.2-2.5 N on the GVS plant, where a 2.5 N pull already
    bends the tip through about 170 deg). The recording starts with the
    robot at rest in its equilibrium under gravity and a 2 N pull,
    blending into the random input over the first 2 s; the observer starts from the
    straight rod, so the recording shows the initial convergence (paper Fig. 6, first zoom).
    Recording format: :mod:`tendoscope.experiment.recording`.
``example_static_weights.csv``
    static tests with weights of 0, 5, 10, 20 and 30 g hung at the tip, unactuated; markers
    at L/2, 3L/4, L (identification of E and rho).
``example_static_tensions.csv``
    static tests at tensions 0.25 .. 2.5 N, no weight (identification of mu).
``example_free_response.csv``
    the tip at 90 Hz for 3 s after a 10 g tip weight is released at t = 0 (identification
    of eta).
``example_truth.json``
    the true parameters and every generator setting.
``prototype-identified.toml``
    the robot identified from the three identification files above, exactly as
    ``tendoscope identify example`` does it (:func:`~tendoscope.experiment.identify.identify` with its
    default bases and starting values; geometry and ``nu`` of the prototype): a robot file
    (:mod:`tendoscope.model.robotfile`) named ``prototype-identified``. ``tendoscope estimate
    example`` uses it by default, so the shipped job estimates the recording *with the
    identified model*, as on the real prototype (``--robot prototype`` for the true values).

Formats of the identification files: :mod:`tendoscope.experiment.identify`. Everything is seeded and
deterministic (``numpy.random.default_rng(seed)``).

Results on the shipped example (``tendoscope estimate example``: the identified robot, paper
Q, R, alpha, observer started straight; elastica plant, 0-7 N; the default incompressible law
and the default basis ``pod:dof=3``): mean tip error 2.32 mm, 2.16 mm after convergence at
1.09 s. The previous version (``compliance:ky=5,ex=1``, linear law) gave 4.5 mm.
``tendoscope identify example`` (incompressible law) recovers E, rho and eta with errors of
-0.64 %, +0.50 % and -1.0 %, and mu = 0.109 for a true 0.1 (+9 %; 0.154 under the linear
law, where the friction absorbed the law's error).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass
from importlib import resources

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, check_finite
from tendoscope.experiment.recording import Recording, atomic_write_text, save_recording
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import Robot
from tendoscope.setups.prototype import (  # noqa: F401  (re-exported)
    EXAMPLE_PLANT_ELEMENTS,
    EXAMPLE_PLANTS,
    EXAMPLE_PULL_RANGE_N,
    FREE_RESPONSE_S,
    IDENTIFIED_ROBOT_NAME,
    IDENTIFY_BASIS,
    IDENTIFY_DYNAMIC_BASIS,
    MARKER_FRACTIONS,
    OBSERVER_BASIS,
    PAPER_OBSERVER_BASIS,
    PLANT_BASIS,
    PROTOTYPE_GRAVITY,
    RELEASE_MASS_KG,
    TENSION_TESTS_N,
    WEIGHT_MASSES_KG,
    prototype_robot,
)

EXAMPLE_FILES = {
    "recording": "example_recording.csv",
    "weights": "example_static_weights.csv",
    "tensions": "example_static_tensions.csv",
    "free": "example_free_response.csv",
    "truth": "example_truth.json",
    "identified": "prototype-identified.toml",
}
"""The shipped example files in ``tendoscope/data`` by role."""




from tendoscope.experiment.sensors import Sensors, _quantise  # noqa: E402,F401  (re-exported)


@dataclass(frozen=True)
class RandomPull:
    """The example's pulling input, tensions in N (call it for ``u_a = -T``)::

        T(t) = T_start + ramp(t) (T_min + (T_max - T_min) s(t) - T_start)

    ``s(t) in [0, 1]`` is the ``Waveform("random", seed, bandwidth)`` tension (evaluated
    from 1 s on, past its own ramp) mapped affinely so that its minimum and maximum over
    ``[0, duration]`` become 0 and 1; ``ramp`` rises from 0 to 1 as a half cosine over
    ``t_ramp`` [s]. The robot is held at ``T_start`` before the recording starts.
    """

    seed: int = 0
    duration: float = 35.0
    T_min: float = 0.2
    T_max: float = 2.5
    T_start: float = 2.0
    bandwidth: float = 2.0
    t_ramp: float = 2.0

    def __post_init__(self):
        from tendoscope.simulation.inputs import Waveform

        if not 0 <= self.T_min < self.T_max or not self.T_start >= 0:
            raise InputError("input", (self.T_min, self.T_max, self.T_start),
                             "tensions 0 <= T_min < T_max and T_start >= 0 [N]")
        w = Waveform("random", 1, amplitude=1.0, seed=self.seed, bandwidth=self.bandwidth)
        grid = np.arange(0.0, self.duration + 1e-3, 1e-3)
        s = np.array([w.tension(t + 1.0)[0] for t in grid])
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_lo", float(s.min()))
        object.__setattr__(self, "_hi", float(s.max()))

    def tension(self, t: float) -> float:
        s = (self._w.tension(t + 1.0)[0] - self._lo) / (self._hi - self._lo)
        s = min(max(s, 0.0), 1.0)
        r = 1.0 if t >= self.t_ramp else 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / self.t_ramp))
        target = self.T_min + (self.T_max - self.T_min) * s
        return self.T_start + r * (target - self.T_start)

    def __call__(self, t: float) -> np.ndarray:
        return np.array([-self.tension(t)])


# --------------------------------------------------------------------------- helpers


def data_path(name: str) -> str:
    """Path of a file shipped in ``tendoscope/data``."""
    p = resources.files("tendoscope") / "data" / name
    return os.fspath(p)


def example_path(role: str = "recording") -> str:
    """Path of a shipped example file by role (see :data:`EXAMPLE_FILES`)."""
    if role not in EXAMPLE_FILES:
        raise InputError("example", role, "one of " + ", ".join(EXAMPLE_FILES))
    p = data_path(EXAMPLE_FILES[role])
    if not os.path.exists(p):
        raise InputError("example", p, "the shipped example file (regenerate it with "
                         "`tendoscope example generate src/tendoscope/data`)")
    return p


def marker_arc_lengths(L: float) -> tuple[float, ...]:
    """Marker arc lengths [m] at :data:`MARKER_FRACTIONS` of ``L``."""
    return tuple(f * L for f in MARKER_FRACTIONS)


def plant_model(robot: Robot, basis: str = PLANT_BASIS, tip_load: bool = False,
                gravity=PROTOTYPE_GRAVITY) -> GVSModel:
    """The generator's plant model: gravity (+ a unit-mass tip weight column when
    ``tip_load``: ``u_e = [1, mass_kg]``) with marker nodes at L/2 and 3L/4."""
    L = robot.rod.L
    pts = (PointLoad(L, tuple(gravity)),) if tip_load else ()
    return GVSModel(robot, basis, Loads(gravity=tuple(gravity), points=pts),
                    extra_points=marker_arc_lengths(L)[:-1])


def marker_positions(model: GVSModel, q, marker_X) -> np.ndarray:
    """Centre-line positions (n_markers, 3) [m] at the marker arc lengths (model nodes)."""
    _, r = model.pose(q)
    return np.array([r[model.node_index(X)] for X in marker_X])


# --------------------------------------------------------------------------- generator


def simulate_experiment(robot: Robot, u_fun, duration: float, sensors: Sensors, rng,
                        basis: str = PLANT_BASIS, gravity=PROTOTYPE_GRAVITY, progress=None,
                        rtol: float = 1e-6, tip_mass: float = 0.0) -> tuple[Recording, dict]:
    """Simulate the plant under ``u_fun`` (``t -> u_a``) from rest at its static
    equilibrium under ``u_fun(0)`` and gravity, and sample it with ``sensors``
    (:func:`plant_truth` then :func:`sense`).

    Returns the :class:`Recording` (noisy, quantised) and the noise-free truth
    (``dict`` of arrays ``t_act, y, u, t_mocap, tip, markers``).
    """
    truth = plant_truth(robot, u_fun, duration, sensors, basis, gravity, progress, rtol, tip_mass)
    return sense(truth, sensors, rng), truth


def plant_truth(robot: Robot, u_fun, duration: float, sensors: Sensors,
                basis: str = PLANT_BASIS, gravity=PROTOTYPE_GRAVITY, progress=None,
                rtol: float = 1e-6, tip_mass: float = 0.0) -> dict:
    """The noise-free plant run of :func:`simulate_experiment`, at the sensors' actuator
    and mocap sample times: ``dict`` of ``t_act`` (K,) [s], ``y`` (K, n_a) [m], ``u``
    (K, n_a) [N], ``t_mocap`` (M,), ``tip`` (M, 3) [m], ``markers`` (M, 3, 3) [m] (at
    :data:`MARKER_FRACTIONS` of L), ``sim``, and the set-up (``robot``, ``basis``,
    ``gravity``, ``marker_X``). ``tip_mass`` [kg] hangs a weight at the tip of the plant
    (gravity times the mass, spatial frame), from the start and during the run."""
    from tendoscope.simulation.simulate import simulate
    from tendoscope.simulation.statics import solve_statics

    check_finite("tip_mass", tip_mass, nonneg=True, unit="kg")
    m = plant_model(robot, basis, tip_load=tip_mass > 0, gravity=gravity)
    u_e = np.array([1.0, float(tip_mass)]) if tip_mass > 0 else None
    L = robot.rod.L
    mX = marker_arc_lengths(L)
    st = solve_statics(m, u_fun(0.0), u_e=u_e, raise_on_fail=True)
    x0 = np.concatenate([st.q, np.zeros(m.n)])
    fa, fm = sensors.actuator_rate, sensors.mocap_rate
    if abs(fa - round(fa)) > 1e-9 or abs(fm - round(fm)) > 1e-9:
        raise InputError("sensors", (fa, fm), "integer sample rates [Hz]")
    base = math.lcm(int(round(fa)), int(round(fm)))
    sim = simulate(m, duration, u_a=u_fun, u_e=u_e, x0=x0, dt_out=1.0 / base, progress=progress,
                   rtol=rtol, atol=1e-9)
    if not sim.success:
        raise RuntimeError(f"plant simulation failed: {sim.message}")
    ka = base // int(round(fa))
    km = base // int(round(fm))
    ia = np.arange(0, len(sim.t), ka)
    im = np.arange(0, len(sim.t), km)
    t_act = ia / base
    t_moc = im / base
    y = sim.y_a[ia]
    u = np.array([u_fun(t) for t in t_act]).reshape(len(ia), -1)
    pos = np.array([marker_positions(m, sim.q[i], mX) for i in im])   # (M, 3 markers, 3)
    return {"t_act": t_act, "y": y, "u": u, "t_mocap": t_moc, "tip": pos[:, -1],
            "markers": pos, "sim": sim, "robot": robot.name, "basis": basis,
            "gravity": tuple(gravity), "marker_X": mX}


def sense(truth: dict, sensors: Sensors, rng) -> Recording:
    """The :class:`Recording` that ``sensors`` make of a :func:`plant_truth` run (noise
    drawn from ``rng``: forces, then tip, then markers)."""
    mX, pos, g = truth["marker_X"], truth["markers"], truth["gravity"]
    return Recording(
        t=truth["t_act"], y_a=sensors.length(truth["y"]), u_a=sensors.force(truth["u"], rng),
        mocap_t=truth["t_mocap"], tip=sensors.position(pos[:, -1], rng), marker_X=mX[:-1],
        markers=sensors.position(pos[:, :-1], rng),
        metadata={"robot": truth["robot"], "gravity": ", ".join(f"{v:g}" for v in g),
                  "source": f"tendoscope.experiment.synthetic plant {truth['basis']}, synthetic",
                  "sensors": (f"encoder {sensors.encoder_counts} counts/rev on r = "
                              f"{sensors.pulley_radius * 1e3:g} mm; load cell noise "
                              f"{sensors.force_noise:g} N; mocap {sensors.mocap_rate:g} Hz, noise "
                              f"{sensors.mocap_noise * 1e3:g} mm")})


def static_tests(robot: Robot, masses, tensions, sensors: Sensors, rng,
                 basis: str = PLANT_BASIS, gravity=PROTOTYPE_GRAVITY):
    """Noisy marker readings (n_tests, 3, 3) [m] of static tests: ``masses`` [kg] hung at
    the tip and tendon ``tensions`` [N] (one per test), plus the noise-free positions."""
    from tendoscope.simulation.statics import solve_statics

    m = plant_model(robot, basis, tip_load=True, gravity=gravity)
    mX = marker_arc_lengths(robot.rod.L)
    q = None
    clean = []
    for mass, T in zip(masses, tensions, strict=True):
        st = solve_statics(m, [-T] * robot.n_tendons if robot.n_tendons else [], u_e=[1.0, mass],
                           q0=q, raise_on_fail=True)
        q = st.q
        clean.append(marker_positions(m, q, mX))
    clean = np.array(clean)
    return sensors.position(clean, rng, averaged=sensors.static_samples), clean


def free_response(robot: Robot, release_mass: float, duration: float, sensors: Sensors, rng,
                  basis: str = PLANT_BASIS, gravity=PROTOTYPE_GRAVITY):
    """Tip positions at the mocap rate after a tip weight ``release_mass`` [kg] is
    released at t = 0 from static equilibrium (tendon slack): ``(t, noisy, clean)``."""
    from tendoscope.simulation.simulate import simulate
    from tendoscope.simulation.statics import solve_statics

    m = plant_model(robot, basis, tip_load=True, gravity=gravity)
    zero = np.zeros(robot.n_tendons)
    st = solve_statics(m, zero, u_e=[1.0, release_mass], raise_on_fail=True)
    x0 = np.concatenate([st.q, np.zeros(m.n)])
    sim = simulate(m, duration, u_a=zero, u_e=np.array([1.0, 0.0]), x0=x0,
                   dt_out=1.0 / sensors.mocap_rate, rtol=1e-7, atol=1e-10)
    if not sim.success:
        raise RuntimeError(f"free-response simulation failed: {sim.message}")
    return sim.t, sensors.position(sim.tip, rng), sim.tip


def identified_robot_file(report, sources=(), name: str = IDENTIFIED_ROBOT_NAME) -> str:
    """The robot file (TOML text) of an :class:`~tendoscope.experiment.identify.IdentificationReport`'s
    robot, renamed ``name``, with the fits (value +- 1 sigma, rms residual) as comments."""
    from tendoscope.model.robotfile import dump_robot

    lines = [f"# {name}: robot identified by tendoscope.experiment.identify (`tendoscope identify example`)"]
    if sources:
        lines.append("# from " + ", ".join(os.path.basename(os.fspath(p)) for p in sources))
    for fit in report.fits():
        vals = ", ".join(f"{n} = {v:.6g} +- {sg:.2g}" for n, v, sg in zip(fit.names, fit.values, fit.sigma, strict=True))
        lines.append(f"# {fit.step} ({fit.basis}): {vals}; residual rms {fit.rms_residual * 1e3:.3f} mm")
    lines.append("# geometry and nu: the robot given to the identification")
    return "\n".join(lines) + "\n" + dump_robot(report.robot.replace(name=name))


def identify_example(paths, robot: Robot | None = None, progress=None):
    """``tendoscope identify example``'s identification on the example files ``paths``
    (roles ``weights``, ``tensions``, ``free``; default bases and starting values):
    an :class:`~tendoscope.experiment.identify.IdentificationReport`."""
    from tendoscope.experiment.identify import identify, load_identification

    robot = prototype_robot() if robot is None else robot
    w, t, f = load_identification(robot, paths.get("weights"), paths.get("tensions"), paths.get("free"))
    return identify(robot, w, t, f, progress=progress)


@dataclass(frozen=True)
class ExamplePlant:
    """The plant that generates the example data set (:func:`generate_example`): its
    ``name`` (a key of :data:`EXAMPLE_PULL_RANGE_N`, written to the truth file), the GVS
    plant's ``basis`` (``None`` for another plant) and three callables (SI units, base frame):

    - ``record(robot, u_fun, duration, sensors, rng, gravity, progress) -> Recording``;
    - ``static_tests(robot, masses, tensions, sensors, rng, gravity) -> (noisy, clean)``;
    - ``free_response(robot, mass, duration, sensors, rng, gravity) -> (t, noisy, clean)``.

    :func:`gvs_example_plant` is tendoscope's own model; the independent PyElastica plant is
    :func:`tendoscope.plant.recordings.example_plant` (the plant package sits above this
    layer and hands itself in, so this module never imports it)."""

    name: str
    record: object
    static_tests: object
    free_response: object
    basis: str | None = None


def gvs_example_plant(basis: str = PLANT_BASIS) -> ExamplePlant:
    """The GVS model at ``basis`` as the example's plant (``--plant gvs``)."""
    def rec(robot, u_fun, duration, sensors, rng, gravity, progress=None):
        return simulate_experiment(robot, u_fun, duration, sensors, rng, basis, gravity, progress=progress)[0]

    def tests(robot, masses, tensions, sensors, rng, gravity):
        return static_tests(robot, masses, tensions, sensors, rng, basis, gravity)

    def free(robot, mass, duration, sensors, rng, gravity):
        return free_response(robot, mass, duration, sensors, rng, basis, gravity)

    return ExamplePlant("gvs", rec, tests, free, basis)


def generate_example(out_dir, seed: int = 0, duration: float = 35.0, progress=None,
                     robot: Robot | None = None, sensors: Sensors | None = None,
                     plant: ExamplePlant | None = None) -> dict[str, str]:
    """Generate the example data set (see the module docstring) into ``out_dir``, including
    the identified robot file (:func:`identify_example` on the generated files).

    ``plant``: the :class:`ExamplePlant` that simulates the data; the shipped example uses
    the independent PyElastica plant, :func:`tendoscope.plant.recordings.example_plant`
    (``tendoscope example generate``'s default); ``None``: tendoscope's GVS model at
    :data:`PLANT_BASIS` (:func:`gvs_example_plant`).

    ``progress(fraction)`` is called during the (long) recording simulation. Returns the
    written paths by role (:data:`EXAMPLE_FILES`). Deterministic for a given ``seed``.
    """
    from tendoscope.experiment.identify import save_free_response, save_static_tests
    from tendoscope.model.tendon_kinds import has_friction

    robot = prototype_robot() if robot is None else robot
    sensors = Sensors() if sensors is None else sensors
    plant = gvs_example_plant() if plant is None else plant
    if not (np.isfinite(duration) and duration > 0):
        raise InputError("duration", duration, "a recording length > 0 [s]")
    rate = max(sensors.actuator_rate, sensors.mocap_rate)
    if duration * rate + 1 > limits.MAX_OUTPUT_ROWS:   # the same bound as `simulate`
        raise InputError("duration", duration, f"a recording length <= {(limits.MAX_OUTPUT_ROWS - 1) / rate:g} s "
                         f"({rate:g} Hz samples, at most {limits.MAX_OUTPUT_ROWS} output rows; tendoscope.limits)")
    if not isinstance(plant, ExamplePlant) or plant.name not in EXAMPLE_PLANTS:
        raise InputError("plant", getattr(plant, "name", plant),
                         "an ExamplePlant named one of " + ", ".join(EXAMPLE_PLANTS))
    os.makedirs(out_dir, exist_ok=True)
    rng = np.random.default_rng(seed)
    rng_rec, rng_w, rng_t, rng_f = (np.random.default_rng(s) for s in rng.integers(0, 2**32, 4))
    lo, hi = EXAMPLE_PULL_RANGE_N[plant.name]
    pull = RandomPull(seed=seed, duration=duration, T_min=lo, T_max=hi)
    paths = {k: os.path.join(out_dir, v) for k, v in EXAMPLE_FILES.items()}
    mX = marker_arc_lengths(robot.rod.L)
    g = PROTOTYPE_GRAVITY

    def sub(a, b):
        if progress is None:
            return None
        return lambda f: progress(a + (b - a) * f)

    rec = plant.record(robot, pull, duration, sensors, rng_rec, g, progress=sub(0.0, 0.85))
    tests, free = plant.static_tests, plant.free_response
    save_recording(paths["recording"], rec, t_decimals=5, y_decimals=7, force_decimals=3,
                   position_decimals=5)
    masses = WEIGHT_MASSES_KG
    noisy, _ = tests(robot, masses, [0.0] * len(masses), sensors, rng_w, g)
    save_static_tests(paths["weights"], masses, [0.0] * len(masses), mX, noisy, gravity=g, decimals=6,
                      comment="static weight tests (unactuated), synthetic")
    tens = TENSION_TESTS_N
    noisy, _ = tests(robot, [0.0] * len(tens), tens, sensors, rng_t, g)
    save_static_tests(paths["tensions"], [0.0] * len(tens), tens, mX, noisy, gravity=g, decimals=6,
                      comment="static tension tests (no weight), synthetic")
    if progress:
        progress(0.87)
    t, tip, _ = free(robot, RELEASE_MASS_KG, FREE_RESPONSE_S, sensors, rng_f, g)
    save_free_response(paths["free"], t, tip, release_mass=RELEASE_MASS_KG, gravity=g,
                       comment="free response after releasing a tip weight, synthetic")
    rod = robot.rod
    truth = {
        "robot": robot.name,
        "true_parameters": {"E_Pa": rod.E, "rho_kg_m3": rod.rho, "eta_Pa_s": rod.eta,
                            "nu": rod.nu, "mu": [getattr(t, "mu", 0.0) for t in robot.tendons]},
        "disks": [{"X_m": list(t.X), "offsets_m": [list(o) for o in t.offsets],
                   "base_offset_m": list(t.base_offset)} for t in robot.tendons if hasattr(t, "offsets")],
        "gravity_m_s2": list(g),
        "plant": plant.name,
        "plant_basis": plant.basis,
        "seed": seed,
        "duration_s": duration,
        "input": asdict(pull),
        "sensors": {**asdict(sensors), "encoder_resolution_m": sensors.encoder_resolution,
                    "force_noise_N": sensors.force_noise},
        "marker_X_m": list(mX),
        "weight_masses_kg": list(masses),
        "tension_tests_N": list(tens),
        "release_mass_kg": RELEASE_MASS_KG,
        "free_response_s": FREE_RESPONSE_S,
    }
    atomic_write_text(paths["truth"], json.dumps(truth, indent=1) + "\n")
    if progress:
        progress(0.9)
    # the identified robot: `tendoscope identify example` on the files just written (the
    # tension tests only identify mu of disk-guided tendons)
    roles = ("weights", "tensions", "free") if has_friction(robot.tendons) \
        else ("weights", "free")
    ident = identify_example({r: paths[r] for r in roles}, robot, progress=sub(0.9, 1.0))
    atomic_write_text(paths["identified"], identified_robot_file(ident, [paths[r] for r in roles]))
    if progress:
        progress(1.0)
    return paths
