"""One road to an observer: :class:`ObserverSettings` (every setting of an estimator and its
model, validated, immutable) and :func:`build_observer`, which turns them into the model and
the estimator for a robot.

Every caller goes through here: ``tendoscope estimate``, ``live`` and ``view``,
:func:`tendoscope.experiment.evaluation.estimate_recording`, the live engine
(:class:`tendoscope.live.engine.LiveEstimator`), sweeps and the studies. The defaults are
set once, in :mod:`tendoscope.setups.observers`; a setting left ``None`` takes its default.

Example::

    from tendoscope.estimation.setup import ObserverSettings, build_observer
    from tendoscope.setups import preset

    obs = build_observer(preset("prototype"), ObserverSettings(basis="pod:dof=3"),
                         gravity=(0.0, 0.0, -9.81))
    est = obs.estimator.update(t, y_a, u_a)      # per sample (see estimation.base)

The estimator comes from the registry (:mod:`tendoscope.estimation.registry`), so a new
estimator registered there is reachable by name here, from the CLI and from sweeps.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError
from tendoscope.setups.observers import (
    DEFAULT_ESTIMATOR,
    DEFAULT_GRAVITY,
    DEFAULT_SENSORS,
    DEFAULT_X0,
    SDRE_ALPHA,
    SDRE_Q,
    SDRE_R,
    SDRE_SUBSTEPS,
    SENSORS,
    observer_basis,
)

__all__ = ["ObserverSettings", "Observer", "build_observer", "observer_model", "parse_basis",
           "initial_state"]

SDRE_FIELDS = ("Q", "R", "alpha", "substeps")
"""The SDRE observer's weights: not covariances, so not used by the Kalman filters."""

FILTER_FIELDS = ("process_noise", "measurement_noise", "P0")
"""The Kalman filters' physical noises (:mod:`tendoscope.estimation.filtering`)."""


def _weights(name, v, *, nonneg=False, unit=""):
    """``None``, a number or a tuple of numbers (> 0, or >= 0 with ``nonneg``)."""
    if v is None:
        return None
    u = f" [{unit}]" if unit else ""
    want = ("numbers >= 0" if nonneg else "numbers > 0") + u
    a = np.asarray(v, dtype=object)
    if a.ndim > 2 or a.size == 0:
        raise InputError(name, v, "a scalar or a list of " + want)
    try:
        f = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name, v, "a scalar or a list of " + want) from None
    if any(isinstance(x, bool) for x in np.ravel(a)) or not np.all(np.isfinite(f)) \
            or not (np.all(f >= 0) if nonneg else np.all(f > 0)):
        raise InputError(name, v, "a scalar or a list of finite " + want)
    if f.ndim == 0:
        return float(f)
    return tuple(map(float, f)) if f.ndim == 1 else tuple(tuple(map(float, r)) for r in f)


def parse_basis(text, field: str = "basis"):
    """The basis a spec names: a :class:`~tendoscope.model.basis.StrainBasis` (a spec or a
    fitted basis file) or, for ``pod:dof=N[,T=TMAX]``, the unfitted
    :class:`~tendoscope.simulation.basis_fit.PodSpec`; errors name ``field``."""
    from tendoscope.model.basis import StrainBasis
    from tendoscope.simulation.basis_fit import is_pod_spec, parse_pod_spec

    if not isinstance(text, str) or not text.strip():
        raise InputError(field, text, "a basis spec such as 'ky=2,ex=0', 'pod:dof=3' or a basis file")
    try:
        return parse_pod_spec(text) if is_pod_spec(text) else StrainBasis.parse(text)
    except InputError as e:
        sub = e.field[len("basis"):] if e.field.startswith("basis") else f".{e.field}"
        raise InputError(field + sub, e.value, e.expected) from None


@dataclass(frozen=True)
class ObserverSettings:
    """Every setting of an observer, checked on construction (one-line
    :class:`~tendoscope.errors.InputError` naming the field). ``None``: the default of
    :mod:`tendoscope.setups.observers` (or of the estimator, for the filters' noises).

    - ``estimator``: a name of :mod:`tendoscope.estimation.registry` (``sdre``, ``ekf``, ``ukf``);
    - ``basis``: the model's strain basis, a spec (``"ky=2,ex=0"``, ``"pod:dof=3"``, a fitted
      basis file) or a basis object (default by tendon count,
      :func:`~tendoscope.setups.bases.default_observer_basis`); ``n_gauss``: Gauss points;
    - ``Q``, ``R``, ``alpha`` [1/s], ``substeps``: the SDRE observer's weights (scalar or
      diagonal), decay shift and frozen-coefficient parts per sample (not for ``ekf``/``ukf``);
    - ``process_noise`` [unit/sqrt(s)], ``measurement_noise`` [m], ``P0``: the Kalman
      filters' noises (only for ``ekf``/``ukf``);
    - ``load_points``: arc lengths [m] of unknown point forces to estimate too,
      ``load_noise`` their random-walk intensity [N/sqrt(s)];
    - ``sensors``: the readings the observer uses, names of
      :data:`~tendoscope.setups.observers.SENSORS` (``"tendons"``, ``"base-wrench"``, ``"imu"``);
    - ``tendon_std`` [m]: the tendon readings' noise against the model, one value or one per
      tendon, > 0, in place of a recording's ``# tendon_std:`` (``None``: the recording's, else
      :data:`~tendoscope.model.measurement.TENDON_LENGTH_STD_M`;
      :func:`tendoscope.estimation.sensors.tendon_std`);
    - ``wrench_inertia``: the base wrench's prediction includes the inertial terms (only with
      ``"base-wrench"`` in ``sensors``; ``None``: the default
      :data:`~tendoscope.setups.sensors.BASE_WRENCH_INERTIA`, quasi-static);
    - ``slack_tension`` [N]: drop a tendon's length reading from a sample where its tension is
      at or below it (``None``: off; docs/estimators.md);
    - ``offset_drift`` [N/sqrt(s)]: estimate a random-walk drift of each load cell's offset
      (:mod:`tendoscope.estimation.offset`; sdre, ekf, ukf; not with ``load_points``; ``None``: off);
    - ``x0``: ``"straight"``, ``"statics"`` (the equilibrium under the first force sample) or
      an initial state ``[q, qdot]``.
    """

    estimator: str = DEFAULT_ESTIMATOR
    basis: object = None
    Q: object = None
    R: object = None
    alpha: float | None = None
    substeps: int | None = None
    x0: object = DEFAULT_X0
    load_points: tuple | None = None
    load_noise: float | None = None
    process_noise: object = None
    measurement_noise: object = None
    P0: object = None
    sensors: tuple = DEFAULT_SENSORS
    n_gauss: int | None = None
    slack_tension: float | None = None
    offset_drift: float | None = None
    tendon_std: object = None
    wrench_inertia: bool | None = None

    def __post_init__(self):
        from tendoscope.estimation import registry
        from tendoscope.limits import MAX_N_GAUSS, MAX_SUBSTEPS

        def put(k, v):
            object.__setattr__(self, k, v)

        names = registry.names()
        if not isinstance(self.estimator, str) or self.estimator not in names:
            raise InputError("estimator", self.estimator, "one of " + ", ".join(names))
        if self.basis is not None and isinstance(self.basis, str):
            parse_basis(self.basis)
        put("Q", _weights("Q", self.Q))
        put("R", _weights("R", self.R, unit="m^2"))
        if self.alpha is not None:
            a = self.alpha
            if isinstance(a, bool) or not isinstance(a, int | float) or not math.isfinite(a) or a < 0:
                raise InputError("alpha", a, "a decay-rate shift >= 0 [1/s]")
            put("alpha", float(a))
        for k, hi in (("substeps", MAX_SUBSTEPS), ("n_gauss", MAX_N_GAUSS)):
            v = getattr(self, k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int | np.integer) or not 1 <= v <= hi):
                raise InputError(k, v, f"an integer in 1..{hi}")
        if isinstance(self.x0, str):
            if self.x0 not in ("straight", "statics"):
                raise InputError("x0", self.x0, "'straight', 'statics' or an initial state [q, qdot]")
        else:
            x = np.asarray(self.x0, dtype=float) if self.x0 is not None else None
            if x is None or x.ndim != 1 or not np.all(np.isfinite(x)):
                raise InputError("x0", self.x0, "'straight', 'statics' or a finite initial state [q, qdot]")
            put("x0", tuple(map(float, x)))
        if self.slack_tension is not None:
            v = self.slack_tension
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v >= 0):
                raise InputError("slack_tension", v, "a slack threshold >= 0 [N] (or None: off)")
            put("slack_tension", float(v))
        if self.load_points is not None:
            lp = self.load_points
            if isinstance(lp, int | float):
                lp = (lp,)
            try:
                lp = tuple(float(X) for X in lp)
            except (TypeError, ValueError):
                raise InputError("load_points", self.load_points, "arc lengths [m] of point forces") from None
            if not lp or not all(math.isfinite(X) and X >= 0 for X in lp):
                raise InputError("load_points", self.load_points, "a non-empty list of arc lengths >= 0 [m]")
            put("load_points", lp)
        if self.load_noise is not None:
            if self.load_points is None:
                raise InputError("load_noise", self.load_noise, "a load noise only with load_points (unknown loads)")
            v = self.load_noise
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise InputError("load_noise", v, "a random-walk intensity > 0 [N/sqrt(s)]")
            put("load_noise", float(v))
        if self.offset_drift is not None:
            v = self.offset_drift
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise InputError("offset_drift", v, "a load-cell offset random-walk intensity > 0 [N/sqrt(s)] (or None: off)")
            if not self._takes("offset_drift"):
                raise InputError("offset_drift", v, f"an estimator that takes an offset drift, not {self.estimator!r}")
            if self.load_points is not None:
                raise InputError("offset_drift", v, registry.OFFSET_WITHOUT_LOAD)
            put("offset_drift", float(v))
        put("process_noise", _weights("process_noise", self.process_noise, nonneg=True, unit="unit/sqrt(s)"))
        put("measurement_noise", _weights("measurement_noise", self.measurement_noise, unit="m"))
        put("P0", _weights("P0", self.P0, nonneg=True))
        s = self.sensors
        s = (s,) if isinstance(s, str) else s
        if not isinstance(s, tuple | list) or not s or any(n not in SENSORS for n in s) or len(set(s)) != len(s):
            raise InputError("sensors", self.sensors, "a tuple of distinct sensor names from: " + ", ".join(SENSORS))
        put("sensors", tuple(s))
        if self.tendon_std is not None:
            v = self.tendon_std
            f = np.asarray(v, dtype=object)
            try:
                ff = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                ff = None
            if (ff is None or ff.ndim > 1 or ff.size == 0 or any(isinstance(x, bool) for x in np.ravel(f))
                    or not np.all(np.isfinite(ff)) or not np.all(ff > 0)):
                raise InputError("tendon_std", v, "a finite tendon-reading noise > 0 [m], one value or one per tendon")
            put("tendon_std", float(ff) if ff.ndim == 0 else tuple(map(float, ff)))
        if self.wrench_inertia is not None:
            if not isinstance(self.wrench_inertia, bool | np.bool_):
                raise InputError("wrench_inertia", self.wrench_inertia, "True or False (or None: the default)")
            if self.wrench_inertia and "base-wrench" not in self.sensors:
                raise InputError("wrench_inertia", True, "'base-wrench' among the sensors (the inertial base-wrench "
                                 f"terms), not {','.join(self.sensors)}")
            put("wrench_inertia", bool(self.wrench_inertia))
        # the SDRE's weights are not covariances, the filters' noises not weights
        wrong = FILTER_FIELDS if self.estimator not in registry.FILTERS else SDRE_FIELDS
        for k in wrong:
            v = getattr(self, k)
            if v is not None and not self._takes(k):
                raise InputError(k, v, f"no {k} with estimator {self.estimator!r} (see docs/estimators.md)")

    def _takes(self, option: str) -> bool:
        """Whether the estimator takes ``option`` (the Kalman filters accept the SDRE's
        weights only to ignore them: given here, they are an error)."""
        from tendoscope.estimation import registry

        if self.estimator in registry.FILTERS:
            return option not in SDRE_FIELDS
        takes = registry.OPTIONS.get(self.estimator)
        return takes is None or option in takes

    @classmethod
    def from_options(cls, filter_options=None, **options) -> ObserverSettings:
        """Settings from keyword options, with the filters' noises also accepted as a
        ``filter_options`` dict (the older form); an unknown option is an InputError."""
        known = {f.name for f in dataclasses.fields(cls)}
        for k, v in options.items():
            if k not in known:
                raise InputError(k, v, "an observer setting (" + ", ".join(sorted(known)) + ")")
        extra = {k: v for k, v in (filter_options or {}).items() if v is not None}
        for k, v in extra.items():
            if k not in FILTER_FIELDS:
                raise InputError(k, v, "a filter option (" + ", ".join(FILTER_FIELDS) + ")")
        kw = {k: v for k, v in {**options, **extra}.items() if v is not None or k == "x0"}
        if kw.get("x0", 1) is None:
            kw["x0"] = DEFAULT_X0
        return cls(**kw)

    def replace(self, **changes) -> ObserverSettings:
        """A copy with ``changes`` (checked again)."""
        return dataclasses.replace(self, **changes)

    def estimator_only(self) -> ObserverSettings:
        """These settings without the model's (``basis``, ``n_gauss``): for an observer of a
        model built already (:func:`build_observer` with ``model``)."""
        return dataclasses.replace(self, basis=None, n_gauss=None)

    def record(self) -> dict:
        """The JSON record of the settings (``observer`` in ``tendoscope estimate --json``)."""
        from tendoscope.estimation.registry import FILTERS

        x0 = self.x0 if isinstance(self.x0, str) else "given"
        if self.estimator in FILTERS:   # the SDRE weights do not apply
            opts = {"x0": x0}
        else:
            opts = {"Q": _jsonable(SDRE_Q if self.Q is None else self.Q),
                    "R": _jsonable(SDRE_R if self.R is None else self.R),
                    "alpha": float(SDRE_ALPHA if self.alpha is None else self.alpha),
                    "substeps": int(SDRE_SUBSTEPS if self.substeps is None else self.substeps), "x0": x0}
        if self.estimator != DEFAULT_ESTIMATOR:
            opts["estimator"] = self.estimator
        for k in FILTER_FIELDS:
            if getattr(self, k) is not None:
                opts[k] = _jsonable(getattr(self, k))
        if tuple(self.sensors) != ("tendons",):
            opts["sensors"] = list(self.sensors)
        if self.load_points is not None:
            opts["load_points_m"] = list(self.load_points)
            opts["load_noise_N_sqrt_s"] = self.load_noise
        if self.slack_tension is not None:
            opts["slack_tension_N"] = self.slack_tension
        if self.offset_drift is not None:
            opts["offset_drift_N_sqrt_s"] = self.offset_drift
        if self.tendon_std is not None:
            opts["tendon_std_m"] = _jsonable(self.tendon_std)
        if self.wrench_inertia:
            opts["wrench_inertia"] = True
        return opts


def _jsonable(W):
    a = np.asarray(W, dtype=float)
    return float(a) if a.ndim == 0 else a.tolist()


@dataclass(frozen=True)
class Observer:
    """What :func:`build_observer` builds: the observer's ``model``
    (:class:`~tendoscope.model.gvs.GVSModel`), its ``estimator``
    (:class:`~tendoscope.estimation.base.Estimator`), the ``settings`` and their JSON
    ``record``."""

    model: object
    estimator: object
    settings: ObserverSettings
    record: dict


def observer_model(robot, settings: ObserverSettings | None = None, gravity=None, progress=None):
    """The observer's :class:`~tendoscope.model.gvs.GVSModel` of ``robot``: the basis of
    ``settings`` (any spec, ``pod:`` included, fitted here under ``gravity``; default by
    tendon count) and ``n_gauss``; ``gravity`` [m/s^2] in the base frame (default
    :data:`~tendoscope.setups.observers.DEFAULT_GRAVITY`)."""
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.simulation.basis_fit import resolve_basis

    settings = ObserverSettings() if settings is None else settings
    g = DEFAULT_GRAVITY if gravity is None else tuple(float(v) for v in gravity)
    basis = observer_basis(robot, settings.estimator) if settings.basis is None else settings.basis
    if isinstance(basis, str):
        basis = parse_basis(basis)
    return GVSModel(robot, resolve_basis(basis, robot, g, progress=progress), Loads(gravity=g),
                    n_gauss=settings.n_gauss)


def initial_state(model, x0, u_a0=None) -> np.ndarray:
    """The initial estimate ``[q, qdot]`` of ``x0`` (``"straight"``, ``"statics"`` under the
    first forces ``u_a0`` [N], or a state of length 2n); ``"statics"`` raises
    :class:`~tendoscope.errors.ConvergenceError` where the statics do not converge."""
    n = model.n
    if x0 is None or (isinstance(x0, str) and x0 == "straight"):
        return np.zeros(2 * n)
    if isinstance(x0, str):
        if x0 != "statics":
            raise InputError("x0", x0, "'straight', 'statics' or an initial state [q, qdot]")
        if u_a0 is None:
            raise InputError("x0", x0, "the first force sample u_a0 to start from the statics")
        from tendoscope.simulation.statics import statics_state

        return statics_state(model, u_a0)
    x = np.asarray(x0, dtype=float)
    if x.shape != (2 * n,):
        raise InputError("x0", f"{x.size} values", f"an initial state [q, qdot] of 2n = {2 * n} values")
    return x


def with_robot_defaults(settings: ObserverSettings, robot) -> ObserverSettings:
    """``settings`` with the SDRE weights it leaves unset (``None``) taken from the robot's
    :func:`~tendoscope.setups.observers.robot_observer_defaults` (unchanged for the filters
    and for robots without any; the robot's basis enters through
    :func:`~tendoscope.setups.observers.observer_basis`)."""
    from dataclasses import replace

    from tendoscope.estimation.registry import FILTERS
    from tendoscope.setups.observers import robot_observer_defaults

    if settings.estimator in FILTERS:
        return settings
    extra = {k: v for k, v in robot_observer_defaults(robot).items()
             if k in ("Q", "R", "alpha") and getattr(settings, k) is None}
    return replace(settings, **extra) if extra else settings


def build_observer(robot, settings: ObserverSettings | None = None, gravity=None, *, u_a0=None,
                   model=None, progress=None, recording=None) -> Observer:
    """The observer of ``robot`` that ``settings`` describe (default
    :class:`ObserverSettings()`: the SDRE observer with the paper's weights on the default
    basis), under ``gravity`` [m/s^2, base frame].

    ``model``: an observer model built already (e.g. cached; :func:`observer_model`), whose
    robot and gravity are used (``robot`` may then be ``None``); the settings then must not name a basis or ``n_gauss``
    (:meth:`ObserverSettings.estimator_only`). ``u_a0``: the first force sample [N] as read (needed
    for ``x0 = "statics"``; corrected by the robot's load-cell gain and offset like every
    reading). ``progress(fraction)``: the run-time POD fit, if any.
    ``recording``: where the readings come from, for sensors beyond the tendons (its
    metadata set the base sensor's conventions, its first readings the sensor offset;
    :func:`tendoscope.estimation.sensors.sensor_measurement`)."""
    from tendoscope.estimation.registry import make_estimator

    settings = ObserverSettings() if settings is None else settings
    if not isinstance(settings, ObserverSettings):
        raise InputError("settings", type(settings).__name__, "an ObserverSettings")
    if model is None:
        model = observer_model(robot, settings, gravity, progress=progress)
    else:
        for k in ("basis", "n_gauss"):
            if getattr(settings, k) is not None:
                raise InputError(k, getattr(settings, k), "no model setting with a given model "
                                 "(ObserverSettings.estimator_only())")
        if gravity is not None and tuple(map(float, gravity)) != tuple(map(float, model.loads.gravity)):
            raise InputError("gravity", gravity, f"the given model's gravity {tuple(model.loads.gravity)}")
    settings = with_robot_defaults(settings, model.robot)
    if u_a0 is not None:   # the first reading of a calibrated load cell, as the estimators take it
        from tendoscope.estimation.tendon_effects import LoadCellCorrection

        cell = LoadCellCorrection.of(model)
        u_a0 = cell(u_a0) if cell is not None else u_a0
    x = initial_state(model, settings.x0, u_a0)
    # R None: the estimator's default by the measurement's noise (the SDRE's: SDRE_R per
    # tendon reading, tendoscope.estimation.sdre.default_R)
    opts = {"Q": SDRE_Q if settings.Q is None else settings.Q, "R": settings.R,
            "alpha": SDRE_ALPHA if settings.alpha is None else settings.alpha,
            "substeps": SDRE_SUBSTEPS if settings.substeps is None else settings.substeps}
    for k in FILTER_FIELDS:
        if getattr(settings, k) is not None:
            opts[k] = _array(getattr(settings, k))
    if settings.load_points is not None:
        opts["load_points"] = list(settings.load_points)
        if settings.load_noise is not None:
            opts["load_noise"] = settings.load_noise
    opts["Q"] = _array(opts["Q"])
    if opts["R"] is not None:
        opts["R"] = _array(opts["R"])
    if settings.slack_tension is not None:
        opts["slack_tension"] = settings.slack_tension
    if settings.offset_drift is not None:
        opts["offset_drift"] = settings.offset_drift
    from tendoscope.estimation.sensors import sensor_measurement

    # the readings with their noises (a recording's, or settings.tendon_std); None: the
    # tendons alone at the default noise (the estimators' own default measurement), and so
    # for the tendons alone with an estimator that takes no measurement (a plug-in)
    kw = {} if settings.wrench_inertia is None else {"base_inertia": settings.wrench_inertia}
    meas = sensor_measurement(model, settings.sensors, recording, x, tendon_noise=settings.tendon_std, **kw)
    if meas is not None and (tuple(settings.sensors) != ("tendons",) or settings._takes("measurement")):
        opts["measurement"] = meas
    est = make_estimator(settings.estimator, model, x, **opts)
    return Observer(model, est, settings, settings.record())


def _array(v):
    """A weight as the estimators take it: a float, or a list for a diagonal / matrix."""
    return v if isinstance(v, float) else [list(r) if isinstance(r, tuple) else r for r in v]
