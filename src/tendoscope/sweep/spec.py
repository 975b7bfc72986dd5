"""Sweep specification files (TOML): the settings of one plant-plus-estimator run and a grid.

A specification has six setting tables and a ``[grid]``. Every setting has a default
(:data:`SETTINGS`); any setting may be a grid axis: ``[grid]`` repeats its dotted name with
a list of values, and the sweep runs every combination (Cartesian product), one *task*
per grid point. The full key reference is ``docs/sweeps.md``; in short (units in
brackets)::

    [sweep]      name
    [plant]      kind ("gvs" or "elastica": the independent PyElastica plant),
                 robot (preset or robot file, relative to the spec), basis, tendons
                 (1-based subset, [] = all), gravity [m/s^2], rtol
    [scenario]   input (kind[:k=v,...] of tendoscope.simulation.inputs), duration [s],
                 seed (random input and sensor noise)
    [sensors]    rate [Hz], mocap_rate [Hz], encoder_step [m], load_cell_sigma [N],
                 mocap_sigma [m]
    [estimator]  type (registry tendoscope.estimation.registry), basis, Q, R, alpha [1/s],
                 x0 ("straight" | "statics"), substeps, sensors ("tendons,base-wrench,imu"),
                 tendon_std [m], wrench_inertia (true | false)
    [mismatch]   E, rho, mu, eta: observer value / plant value
    [load]       tip_mass [kg]: weight at the plant's tip, unknown to the observer
    [grid]       e.g. estimator.basis = ["ky=1", "ky=2"], mismatch.E = [0.9, 1.0, 1.1]

A task is a plain dict of every setting (``"section.key" -> value``) with the robot given
as its robot-file text, so it can be sent to a worker on another machine; its *key* is a
hash of that dict (:func:`task_key`), which is how a rerun recognises finished tasks.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field

from tendoscope.errors import InputError
from tendoscope.setups import observers as obs

SCHEMA = "tendoscope-sweep-1"
"""Version tag mixed into every task key: bump it when the meaning of a task changes."""


def _num(field_, v, *, minimum=None, positive=False, unit=""):
    u = f" [{unit}]" if unit else ""
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(field_, v, "a finite number" + u)
    if positive and not v > 0:
        raise InputError(field_, v, "a number > 0" + u)
    if minimum is not None and v < minimum:
        raise InputError(field_, v, f"a number >= {minimum:g}" + u)
    return float(v)


def _str(field_, v):
    if not isinstance(v, str) or not v.strip():
        raise InputError(field_, v, "a non-empty string")
    return v.strip()


def _int(field_, v, minimum=0):
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise InputError(field_, v, f"an integer >= {minimum}")
    return int(v)


def _basis(field_, v):
    from tendoscope.model.basis import StrainBasis

    s = _str(field_, v)
    try:
        return StrainBasis.parse(s).spec
    except InputError as e:
        raise InputError(field_, v, f"a basis spec such as 'ky=2,ex=0' ({e.expected})") from None


def _observer_basis(field_, v):
    """An observer basis: a spec or a run-time POD spec ``pod:dof=N[,T=TMAX]``
    (:func:`tendoscope.estimation.setup.parse_basis`)."""
    from tendoscope.estimation.setup import parse_basis

    s = _str(field_, v)
    try:
        return parse_basis(s).spec
    except InputError as e:
        raise InputError(field_, v, f"a basis spec such as 'ky=2,ex=0' or 'pod:dof=4' ({e.expected})") from None


def _tendons(field_, v):
    if not isinstance(v, list) or not all(isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in v) \
            or len(set(v)) != len(v):
        raise InputError(field_, v, "a list of distinct 1-based tendon numbers ([] = all)")
    return sorted(v)


def _gravity(field_, v):
    from tendoscope import limits

    if not isinstance(v, list) or len(v) != 3:
        raise InputError(field_, v, "[gx, gy, gz] [m/s^2]")
    g = [_num(f"{field_}[{i}]", x, unit="m/s^2") for i, x in enumerate(v)]
    limits.check(f"{field_} (norm)", math.sqrt(sum(x * x for x in g)), "gravity")
    return g


def _sensors(field_, v):
    from tendoscope.estimation.sensors import parse_sensors

    try:
        return ",".join(parse_sensors(v))
    except InputError as e:
        raise InputError(field_, v, e.expected) from None


def _bool(field_, v):
    if not isinstance(v, bool):
        raise InputError(field_, v, "true or false")
    return v


def _choice(*names):
    def check(field_, v):
        if v not in names:
            raise InputError(field_, v, "one of " + ", ".join(map(repr, names)))
        return v
    return check


def _registry(kind):
    def check(field_, v):
        from tendoscope.estimation import registry
        from tendoscope.sweep import plants

        reg = registry.names() if kind == "estimator" else list(plants.PLANTS)
        if v not in reg:
            raise InputError(field_, v, "one of " + ", ".join(map(repr, reg)))
        return v
    return check


@dataclass(frozen=True)
class Setting:
    """One key: default, checker ``(field, value) -> normalised value``, unit and meaning."""

    default: object
    check: object
    unit: str
    doc: str


def _pos(unit):
    return lambda f, v: _num(f, v, positive=True, unit=unit)


def _limited(name, positive=False):
    """A number within ``tendoscope.limits.LIMITS[name]`` (and > 0 if ``positive``)."""
    from tendoscope import limits

    def check(f, v):
        x = _num(f, v, positive=positive, unit=limits.LIMITS[name].unit)
        return limits.check(f, x, name)
    return check


def _below(hi, unit, what):
    def check(f, v):
        x = _num(f, v, minimum=0.0, unit=unit)
        if x > hi:
            raise InputError(f, x, f"a value in [0, {hi:g}] [{unit}] ({what}; tendoscope.limits)")
        return x
    return check


def _rtol(f, v):
    x = _num(f, v, positive=True)
    if not x < 1:
        raise InputError(f, x, "a relative tolerance in (0, 1)")
    return x


def _ratio(f, v, nonneg=False):
    x = _num(f, v, minimum=0.0) if nonneg else _num(f, v, positive=True)
    if x > MAX_MISMATCH:
        raise InputError(f, x, f"an observer/plant ratio <= {MAX_MISMATCH:g}")
    return x


def _substeps(f, v):
    from tendoscope.limits import MAX_SUBSTEPS

    x = _int(f, v, 1)
    if x > MAX_SUBSTEPS:
        raise InputError(f, x, f"an integer in [1, {MAX_SUBSTEPS}] (tendoscope.limits)")
    return x


MAX_MISMATCH = 1e3
"""Largest observer/plant parameter ratio of ``[mismatch]`` (the observer's value is also
checked against the plausibility limits of :mod:`tendoscope.limits`)."""


def _nonneg(unit):
    return lambda f, v: _num(f, v, minimum=0.0, unit=unit)


SETTINGS: dict[str, Setting] = {
    "sweep.name": Setting("sweep", _str, "", "name of the sweep (titles, JSON)"),
    "plant.kind": Setting("gvs", _registry("plant"), "", "the plant simulator: 'gvs' (tendoscope's GVS model) or 'elastica' (the independent PyElastica plant, tendoscope[plant])"),
    "plant.robot": Setting("paper-3tendon", _str, "", "robot preset name or robot file (.toml, relative to the spec file); the plant's true parameters"),
    "plant.basis": Setting("ky=4,kz=4,ex=2", _basis, "", "strain basis of the GVS plant"),
    "plant.tendons": Setting([], _tendons, "", "1-based subset of the robot's tendons that exist in plant and observer ([] = all)"),
    "plant.gravity": Setting([0.0, 0.0, -9.81], _gravity, "m/s^2", "gravity, spatial frame (known to the observer)"),
    "plant.rtol": Setting(1e-6, _rtol, "-", "relative tolerance of the plant's stiff integrator"),
    "scenario.input": Setting("random:amp=3,bandwidth=1.5", _str, "", "tension input kind[:k=v,...] (tendoscope.simulation.inputs: sine, circle, random, constant, step, zero; amp [N], omega [rad/s], tendon, t_on [s], bandwidth [Hz]); the random input's seed is scenario.seed"),
    "scenario.duration": Setting(3.0, _pos("s"), "s", "simulated time"),
    "scenario.seed": Setting(0, lambda f, v: _int(f, v, 0), "", "seed of the random input and of the sensor noise"),
    "sensors.rate": Setting(100.0, _limited("sample_rate", True), "Hz", "actuator sample rate (tendon lengths and forces); an integer"),
    "sensors.mocap_rate": Setting(100.0, _limited("sample_rate", True), "Hz", "rate of the ground-truth tip samples the errors are computed at; an integer"),
    "sensors.encoder_step": Setting(0.0, _below(1.0, "m", "tendon-length step"), "m", "tendon-length quantisation step (0: exact; prototype encoder 9.2e-6)"),
    "sensors.load_cell_sigma": Setting(0.0, _below(1e4, "N", "force noise, at most the force limit"), "N", "Gaussian load-cell noise std (prototype 0.01)"),
    "sensors.mocap_sigma": Setting(0.0, _below(1.0, "m", "position noise"), "m", "Gaussian noise std per coordinate of the ground-truth tip (0: the errors are against the true tip)"),
    "estimator.type": Setting(obs.DEFAULT_ESTIMATOR, _registry("estimator"), "", "estimator name of the registry tendoscope.estimation.registry: sdre, ekf, ukf (the SDRE weights Q, R, alpha, substeps do not apply to ekf/ukf)"),
    "estimator.basis": Setting(None, _observer_basis, "", f"strain basis of the observer's model, any spec of tendoscope estimate --basis (pod: included); default as tendoscope estimate: {obs.DEFAULT_OBSERVER_BASIS_ONE} for one tendon, {obs.DEFAULT_OBSERVER_BASIS_MULTI} for more"),
    "estimator.Q": Setting(obs.SDRE_Q, _pos("-"), "-", f"process weight Q = value * I (paper {obs.SDRE_Q:g})"),
    "estimator.R": Setting(obs.SDRE_R, _pos("-"), "-", f"measurement weight R = value * I (paper {obs.SDRE_R:g})"),
    "estimator.alpha": Setting(obs.SDRE_ALPHA, _below(1e6, "1/s", "decay-rate shift"), "1/s", f"decay-rate shift alpha (paper {obs.SDRE_ALPHA:g})"),
    "estimator.x0": Setting(obs.DEFAULT_X0, _choice("straight", "statics"), "", "initial estimate: straight rod at rest, or the observer model's equilibrium under the first forces"),
    "estimator.substeps": Setting(obs.SDRE_SUBSTEPS, _substeps, "", "frozen-coefficient parts per sample interval"),
    "estimator.sensors": Setting("tendons", _sensors, "", "the readings the observer fuses, as tendoscope estimate --sensors: tendons, base-wrench (the plant's base reaction; gvs plant only), imu (the plant's tip IMU); noises of tendoscope.setups.sensors"),
    "estimator.tendon_std": Setting(None, _pos("m"), "m", "noise of the tendon readings against the model the observer assumes, as tendoscope estimate --tendon-std (default: 3e-4, tendoscope.model.measurement.TENDON_LENGTH_STD_M; the ekf/ukf add TENDON_MODEL_ERROR_M in quadrature)"),
    "estimator.wrench_inertia": Setting(False, _bool, "", "with base-wrench among estimator.sensors: predict the base wrench with the inertial terms, as tendoscope estimate --wrench-inertia (default quasi-static)"),
    "mismatch.E": Setting(1.0, _ratio, "-", "observer Young's modulus / plant's"),
    "mismatch.rho": Setting(1.0, _ratio, "-", "observer density / plant's"),
    "mismatch.mu": Setting(1.0, lambda f, v: _ratio(f, v, True), "-", "observer disk friction coefficient / plant's (disk-guided tendons)"),
    "mismatch.eta": Setting(1.0, lambda f, v: _ratio(f, v, True), "-", "observer damping coefficient / plant's"),
    "load.tip_mass": Setting(0.0, _below(100.0, "kg", "tip mass"), "kg", "mass hung at the plant's tip (weight along gravity), unknown to the observer"),
}
"""Every key of a specification (``section.key``), with its default."""

DERIVED = ("observer_ndof", "observer_family", "n_tendons", "plant_ndof")
"""Columns computed from a task (usable as plot axes): observer DoF and basis family
(legendre, chebyshev, monomial), tendon count, plant DoF."""


@dataclass
class SweepSpec:
    """A parsed specification: ``base`` settings (``section.key -> value``), the grid
    ``axes`` (``section.key -> list of values``, in file order), the spec's directory and
    its source (file name or ``<string>``)."""

    base: dict
    axes: dict
    directory: str = "."
    source: str = "<string>"
    _robots: dict = field(default_factory=dict, repr=False)

    @property
    def name(self) -> str:
        return self.base["sweep.name"]

    @property
    def n_tasks(self) -> int:
        return math.prod(len(v) for v in self.axes.values())

    def points(self):
        """The grid points: dicts ``axis -> value`` (Cartesian product, last axis fastest)."""
        names = list(self.axes)
        for combo in itertools.product(*(self.axes[k] for k in names)):
            yield dict(zip(names, combo, strict=True))

    def tasks(self) -> list[dict]:
        """Every task: a dict ``{"key", "coords", "settings"}`` (see :func:`resolve_task`)."""
        return [self.task(p) for p in self.points()]

    def task(self, coords: dict) -> dict:
        settings = {**self.base, **coords}
        settings = resolve_task(settings, self.directory, self._robots)
        return {"key": task_key(settings), "coords": dict(coords), "settings": settings}


def resolve_task(settings: dict, directory: str = ".", cache: dict | None = None) -> dict:
    """Settings with the robot's robot-file text added (``plant.robot_toml``; the name or
    path stays in ``plant.robot``), the tendon subset and the input checked against it, and
    the default observer basis (``estimator.basis`` not given) resolved for the tendons in
    use, so that the task key holds the basis it runs."""
    from tendoscope.model.robotfile import dump_robot
    from tendoscope.setups import resolve_robot

    s = dict(settings)
    ref = s["plant.robot"]
    cache = {} if cache is None else cache
    if ref not in cache:
        path = os.path.join(directory, ref) if ref.endswith(".toml") and not os.path.isabs(ref) else ref
        try:
            robot = resolve_robot(path)
        except InputError as e:
            raise InputError("plant.robot", ref, e.expected) from None
        cache[ref] = (robot, dump_robot(robot))
    robot, text = cache[ref]
    bad = [k for k in s["plant.tendons"] if k > robot.n_tendons]
    if bad:
        raise InputError("plant.tendons", s["plant.tendons"],
                         f"tendon numbers in 1..{robot.n_tendons} (robot {robot.name!r})")
    from tendoscope.sweep.plants import scenario_input

    if s["plant.kind"] == "elastica" and s["load.tip_mass"] > 0:
        raise InputError("load.tip_mass", s["load.tip_mass"], "0 with plant.kind 'elastica' (its "
                         "recordings take no tip load)")

    if s["estimator.wrench_inertia"] and "base-wrench" not in s["estimator.sensors"].split(","):
        raise InputError("estimator.wrench_inertia", True, "estimator.sensors with base-wrench (the inertial "
                         f"terms of the base-wrench prediction), not {s['estimator.sensors']!r}")
    if s["plant.kind"] == "elastica" and "base-wrench" in s["estimator.sensors"].split(","):
        raise InputError("estimator.sensors", s["estimator.sensors"], "no base-wrench with plant.kind "
                         "'elastica' (it gives no base reaction; the gvs plant does)")
    n = len(s["plant.tendons"]) or robot.n_tendons
    try:
        scenario_input(s, n)
    except InputError as e:
        raise InputError("scenario.input", s["scenario.input"], f"an input for {n} tendon(s): "
                         f"{e.field}: {e.expected}") from None
    if s["estimator.basis"] is None:   # the observer default of the tendons in use
        from tendoscope.setups.observers import default_observer_basis

        sub = robot.replace(tendons=tuple(robot.tendons[k - 1] for k in s["plant.tendons"])) \
            if s["plant.tendons"] else robot
        s["estimator.basis"] = _observer_basis("estimator.basis", default_observer_basis(sub))
    s["plant.robot_toml"] = text
    return s


def _check_against_robot(s: dict, robot) -> None:
    """The settings that are plausible only for a given rod and run: output rows of the
    run, the observer's mismatched parameters, steps and noises relative to ``L``, the tip
    weight (:mod:`tendoscope.limits`)."""
    from tendoscope import limits

    rows = s["scenario.duration"] * max(s["sensors.rate"], s["sensors.mocap_rate"]) + 1
    if rows > limits.MAX_OUTPUT_ROWS:
        raise InputError("scenario.duration", s["scenario.duration"], f"a duration of at most "
                         f"{limits.MAX_OUTPUT_ROWS} samples at the sensor rates ({rows:.3g}; tendoscope.limits)")
    L = robot.rod.L
    for key, name in (("mismatch.E", "E"), ("mismatch.rho", "rho"), ("mismatch.eta", "eta")):
        v = s[key] * getattr(robot.rod, name)
        lim = limits.LIMITS[name]
        if not lim.lo <= v <= lim.hi and not (name == "eta" and v == 0):
            raise InputError(key, s[key], f"a ratio giving an observer {name} in [{lim.lo:g}, {lim.hi:g}] "
                             f"[{lim.unit}] (plant {getattr(robot.rod, name):g}; tendoscope.limits)")
    mus = [t.mu * s["mismatch.mu"] for t in robot.tendons if hasattr(t, "mu")]
    if mus and max(mus) > limits.LIMITS["mu"].hi:
        raise InputError("mismatch.mu", s["mismatch.mu"], f"a ratio giving an observer mu <= "
                         f"{limits.LIMITS['mu'].hi:g} (tendoscope.limits)")
    limits.check("sensors.encoder_step", s["sensors.encoder_step"], "length_change", scale=L)
    limits.check("sensors.mocap_sigma", s["sensors.mocap_sigma"], "position", scale=L)
    g = math.sqrt(sum(x * x for x in s["plant.gravity"]))
    limits.check("load.tip_mass (weight)", s["load.tip_mass"] * g, "force")


def task_key(settings: dict) -> str:
    """Hash (16 hex digits of SHA-256) of a task's full settings and :data:`SCHEMA`."""
    # the sensor set and its noise and prediction at their defaults are left out, so the keys
    # of sweeps run before they were settings stay the same
    kept = {k: v for k, v in settings.items() if not (k in UNKEYED_DEFAULTS and v == UNKEYED_DEFAULTS[k])}
    text = json.dumps({"schema": SCHEMA, **kept}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


UNKEYED_DEFAULTS = {"estimator.sensors": "tendons", "estimator.tendon_std": None, "estimator.wrench_inertia": False}
"""Settings left out of :func:`task_key` at these values (added after sweeps had been run)."""


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _depth(data) -> int:
    """Deepest nesting of dicts/lists in ``data``, counted without recursion and only up to
    one level past :data:`tendoscope.limits.MAX_SPEC_DEPTH`."""
    from tendoscope.limits import MAX_SPEC_DEPTH

    deepest, stack = 0, [(data, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict | list):
            deepest = max(deepest, d)
            if d <= MAX_SPEC_DEPTH:
                stack.extend((x, d + 1) for x in (v.values() if isinstance(v, dict) else v))
    return deepest


RESOLVED_KEYS = ("plant.robot", "plant.tendons", "plant.kind", "load.tip_mass", "scenario.input",
                 "scenario.seed", "estimator.sensors", "estimator.wrench_inertia")
"""The settings :func:`resolve_task` checks together (robot, tendons, input): at parse time
every combination of the grid axes among these is checked, not every grid point."""

CROSS_KEYS = ("plant.robot", "plant.gravity", "load.tip_mass", "scenario.duration", "sensors.rate",
              "sensors.mocap_rate", "sensors.encoder_step", "sensors.mocap_sigma", "mismatch.E",
              "mismatch.rho", "mismatch.mu", "mismatch.eta")
"""The settings checked together against the robot (:func:`_check_against_robot`), for
every combination of the grid axes among these."""


def parse_spec(data: dict, source: str = "<string>", directory: str = ".",
               max_tasks: int | None = None) -> SweepSpec:
    """A :class:`SweepSpec` from the parsed TOML ``data``; every key checked
    (:class:`InputError` naming ``source`` and the key path), every setting of every task
    too, before anything runs. ``max_tasks`` (default
    :data:`tendoscope.limits.MAX_SWEEP_TASKS`) bounds the grid size, the product of the
    axis lengths, computed before the grid is expanded."""
    from tendoscope.limits import MAX_SPEC_DEPTH, MAX_SWEEP_TASKS

    def err(e: InputError):
        return InputError(f"{source}: {e.field}", e.value, e.expected)

    if not isinstance(data, dict):
        raise InputError(source, type(data).__name__, "a table of settings")
    if _depth(data) > MAX_SPEC_DEPTH:
        raise InputError(source, f"tables and arrays nested more than {MAX_SPEC_DEPTH} deep",
                         f"at most {MAX_SPEC_DEPTH} levels (tendoscope.limits)")

    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise InputError(f"{source}: grid", grid, "a table of axes")
    base = {k: s.default for k, s in SETTINGS.items()}
    sections = {k.split(".")[0] for k in SETTINGS} | {"grid"}
    for sec, body in data.items():
        if sec not in sections:
            raise InputError(f"{source}: {sec}", body, "one of the tables " + ", ".join(sorted(sections)))
        if sec == "grid":
            continue
        if not isinstance(body, dict):
            raise InputError(f"{source}: {sec}", body, "a table")
    flat = _flatten({k: v for k, v in data.items() if k != "grid"})
    try:
        for k, v in flat.items():
            if k not in SETTINGS:
                raise InputError(k, v, "a key of docs/sweeps.md (" + ", ".join(
                    s for s in SETTINGS if s.split(".")[0] == k.split(".")[0]) + ")")
            base[k] = SETTINGS[k].check(k, v)
        axes = {}
        flat_grid = _flatten(grid)
        cap = MAX_SWEEP_TASKS if max_tasks is None else int(max_tasks)
        n = math.prod(len(v) if isinstance(v, list) else 1 for v in flat_grid.values())
        if n > cap:
            raise InputError("grid", f"{n:.4g} tasks", f"at most {cap} tasks (the product of the axis lengths; "
                             "tendoscope.limits MAX_SWEEP_TASKS, --max-tasks raises it)")
        for k, vals in flat_grid.items():
            f = f"grid.{k}"
            if k not in SETTINGS:
                raise InputError(f, vals, "an axis named like a setting, e.g. estimator.basis, mismatch.E")
            if k == "sweep.name":
                raise InputError(f, vals, "a setting other than sweep.name")
            if not isinstance(vals, list) or not vals:
                raise InputError(f, vals, "a non-empty list of values")
            axes[k] = [SETTINGS[k].check(f"{f}[{i}]", v) for i, v in enumerate(vals)]
            if len({json.dumps(v) for v in axes[k]}) != len(axes[k]):
                raise InputError(f, vals, "distinct values")
    except InputError as e:
        raise err(e) from None
    spec = SweepSpec(base, axes, directory, source)
    # resolve the robots and check every task's settings now, before anything runs: every
    # combination of the axes resolve_task looks at (the others are checked one by one above)
    def sub(keys):
        return SweepSpec(base, {k: v for k, v in axes.items() if k in keys}).points()

    try:
        for p in sub(RESOLVED_KEYS):
            resolve_task({**base, **p}, directory, spec._robots)
        for p in sub(CROSS_KEYS):
            _check_against_robot({**base, **p}, spec._robots[p.get("plant.robot", base["plant.robot"])][0])
    except InputError as e:
        raise err(e) from None
    return spec


MAX_SPEC_BYTES = 10_000_000
"""Largest sweep specification file [bytes]."""


def load_spec(path, max_tasks: int | None = None, overrides: dict | None = None) -> SweepSpec:
    """Read a specification file (TOML, UTF-8, at most :data:`MAX_SPEC_BYTES`; see
    :func:`parse_spec` for ``max_tasks``). ``overrides``: settings (``"section.key" ->
    value``, e.g. ``{"estimator.sensors": "tendons,imu"}`` from ``sweep --sensors``) that
    replace the file's base values before the checks; a grid axis of the same name is
    refused."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_SPEC_BYTES + 1)
    except OSError as e:
        raise InputError("SPEC", p, f"a readable sweep specification ({e.strerror or e})", full=True) from None
    if len(raw) > MAX_SPEC_BYTES:
        raise InputError("SPEC", p, f"a specification of at most {MAX_SPEC_BYTES} bytes", full=True)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise InputError(p, f"byte {e.start}", "a UTF-8 TOML sweep specification") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(p, "invalid TOML", f"a TOML sweep specification ({e})") from None
    except (RecursionError, MemoryError) as e:
        raise InputError(p, type(e).__name__, "a TOML sweep specification of reasonable nesting "
                         "(tendoscope.limits MAX_SPEC_DEPTH)") from None
    for k, v in (overrides or {}).items():
        sec, key = k.split(".", 1)
        grid = data.get("grid", {})
        if isinstance(grid, dict) and (k in _flatten(grid)):
            raise InputError(k, v, f"no override: {k} is a grid axis of {p}")
        body = data.setdefault(sec, {})
        if isinstance(body, dict):
            body[key] = v
    return parse_spec(data, os.path.basename(p), os.path.dirname(os.path.abspath(p)), max_tasks)


def example_spec_path() -> str:
    """The shipped example specification (``tendoscope/data/sweep-example.toml``)."""
    from importlib import resources

    return os.fspath(resources.files("tendoscope") / "data" / "sweep-example.toml")
