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
                 x0 ("straight" | "statics"), substeps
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
    if not isinstance(v, list) or len(v) != 3:
        raise InputError(field_, v, "[gx, gy, gz] [m/s^2]")
    return [_num(f"{field_}[{i}]", g, unit="m/s^2") for i, g in enumerate(v)]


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


def _nonneg(unit):
    return lambda f, v: _num(f, v, minimum=0.0, unit=unit)


SETTINGS: dict[str, Setting] = {
    "sweep.name": Setting("sweep", _str, "", "name of the sweep (titles, JSON)"),
    "plant.kind": Setting("gvs", _registry("plant"), "", "the plant simulator: 'gvs' (tendoscope's GVS model) or 'elastica' (the independent PyElastica plant, tendoscope[plant])"),
    "plant.robot": Setting("paper-3tendon", _str, "", "robot preset name or robot file (.toml, relative to the spec file); the plant's true parameters"),
    "plant.basis": Setting("ky=4,kz=4,ex=2", _basis, "", "strain basis of the GVS plant"),
    "plant.tendons": Setting([], _tendons, "", "1-based subset of the robot's tendons that exist in plant and observer ([] = all)"),
    "plant.gravity": Setting([0.0, 0.0, -9.81], _gravity, "m/s^2", "gravity, spatial frame (known to the observer)"),
    "plant.rtol": Setting(1e-6, _pos("-"), "-", "relative tolerance of the plant's stiff integrator"),
    "scenario.input": Setting("random:amp=3,bandwidth=1.5", _str, "", "tension input kind[:k=v,...] (tendoscope.simulation.inputs: sine, circle, random, constant, step, zero; amp [N], omega [rad/s], tendon, t_on [s], bandwidth [Hz]); the random input's seed is scenario.seed"),
    "scenario.duration": Setting(3.0, _pos("s"), "s", "simulated time"),
    "scenario.seed": Setting(0, lambda f, v: _int(f, v, 0), "", "seed of the random input and of the sensor noise"),
    "sensors.rate": Setting(100.0, _pos("Hz"), "Hz", "actuator sample rate (tendon lengths and forces); an integer"),
    "sensors.mocap_rate": Setting(100.0, _pos("Hz"), "Hz", "rate of the ground-truth tip samples the errors are computed at; an integer"),
    "sensors.encoder_step": Setting(0.0, _nonneg("m"), "m", "tendon-length quantisation step (0: exact; prototype encoder 9.2e-6)"),
    "sensors.load_cell_sigma": Setting(0.0, _nonneg("N"), "N", "Gaussian load-cell noise std (prototype 0.01)"),
    "sensors.mocap_sigma": Setting(0.0, _nonneg("m"), "m", "Gaussian noise std per coordinate of the ground-truth tip (0: the errors are against the true tip)"),
    "estimator.type": Setting(obs.DEFAULT_ESTIMATOR, _registry("estimator"), "", "estimator name of the registry tendoscope.estimation.registry: sdre, ekf, ukf (the SDRE weights Q, R, alpha, substeps do not apply to ekf/ukf)"),
    "estimator.basis": Setting(None, _observer_basis, "", f"strain basis of the observer's model, any spec of tendoscope estimate --basis (pod: included); default as tendoscope estimate: {obs.DEFAULT_OBSERVER_BASIS_ONE} for one tendon, {obs.DEFAULT_OBSERVER_BASIS_MULTI} for more"),
    "estimator.Q": Setting(obs.SDRE_Q, _pos("-"), "-", f"process weight Q = value * I (paper {obs.SDRE_Q:g})"),
    "estimator.R": Setting(obs.SDRE_R, _pos("-"), "-", f"measurement weight R = value * I (paper {obs.SDRE_R:g})"),
    "estimator.alpha": Setting(obs.SDRE_ALPHA, _nonneg("1/s"), "1/s", f"decay-rate shift alpha (paper {obs.SDRE_ALPHA:g})"),
    "estimator.x0": Setting(obs.DEFAULT_X0, _choice("straight", "statics"), "", "initial estimate: straight rod at rest, or the observer model's equilibrium under the first forces"),
    "estimator.substeps": Setting(obs.SDRE_SUBSTEPS, lambda f, v: _int(f, v, 1), "", "frozen-coefficient parts per sample interval"),
    "mismatch.E": Setting(1.0, _pos("-"), "-", "observer Young's modulus / plant's"),
    "mismatch.rho": Setting(1.0, _pos("-"), "-", "observer density / plant's"),
    "mismatch.mu": Setting(1.0, _nonneg("-"), "-", "observer disk friction coefficient / plant's (disk-guided tendons)"),
    "mismatch.eta": Setting(1.0, _nonneg("-"), "-", "observer damping coefficient / plant's"),
    "load.tip_mass": Setting(0.0, _nonneg("kg"), "kg", "mass hung at the plant's tip (weight along gravity), unknown to the observer"),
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


def task_key(settings: dict) -> str:
    """Hash (16 hex digits of SHA-256) of a task's full settings and :data:`SCHEMA`."""
    text = json.dumps({"schema": SCHEMA, **settings}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def parse_spec(data: dict, source: str = "<string>", directory: str = ".") -> SweepSpec:
    """A :class:`SweepSpec` from the parsed TOML ``data``; every key checked
    (:class:`InputError` naming ``source`` and the key path)."""
    def err(e: InputError):
        return InputError(f"{source}: {e.field}", e.value, e.expected)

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
        for k, vals in _flatten(grid).items():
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
    # resolve the robots (and tendon subsets) now, before anything runs
    try:
        for p in spec.points():
            resolve_task({**base, **p}, directory, spec._robots)
    except InputError as e:
        raise err(e) from None
    return spec


def load_spec(path) -> SweepSpec:
    """Read a specification file (TOML)."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise InputError(p, "invalid TOML", f"a TOML sweep specification ({e})") from None
    return parse_spec(data, os.path.basename(p), os.path.dirname(os.path.abspath(p)))


def example_spec_path() -> str:
    """The shipped example specification (``tendoscope/data/sweep-example.toml``)."""
    from importlib import resources

    return os.fspath(resources.files("tendoscope") / "data" / "sweep-example.toml")
