"""Estimators by name, for ``tendoscope estimate`` / ``tendoscope live --estimator NAME`` and
sweeps (``estimator.type``).

Each entry of :data:`ESTIMATORS` maps a name to a factory
``factory(model, x0, **options) -> Estimator`` (see :mod:`tendoscope.estimation.base`),
where ``x0`` is the initial estimate ``[q, qdot]`` and ``options`` the estimator's settings.
:func:`tendoscope.estimation.setup.build_observer` (the one road to an observer, which
the CLI, the live engine, sweeps and the studies take) always passes the SDRE observer's
settings ``Q``, ``alpha``, ``substeps`` (defaults: :mod:`tendoscope.setups.observers`) and
``R`` (``None``: the estimator's default, by the measurement's noise); with unknown-load
estimation also
``load_points`` (arc lengths [m]) and ``load_noise`` [N/sqrt(s)], and the Kalman filters'
``process_noise``, ``measurement_noise`` [m] and ``P0`` when they are given.

Built in:

- ``sdre``: :class:`~tendoscope.estimation.sdre.SDREObserver` (the paper's observer; with
  ``load_points`` the load-augmented SDRE);
- ``ekf``, ``ukf``: :class:`~tendoscope.estimation.ekf.EKF`,
  :class:`~tendoscope.estimation.ukf.UKF` (physical noises, see
  :mod:`tendoscope.estimation.filtering`). The SDRE's weights ``Q``, ``R``, ``alpha`` and
  ``substeps`` are not covariances and do not apply to them: the filters accept and ignore
  them (so that ``build_observer`` can pass the same settings to every estimator;
  :class:`~tendoscope.estimation.setup.ObserverSettings` refuses ``Q`` etc. with
  ``ekf``/``ukf``).

Another estimator plugs in with one :func:`register` call; ``options`` there names the
settings it takes, and any other option passed to :func:`make_estimator` is an
:class:`InputError` (a typo is not silently ignored); without ``options`` the factory gets
every option. An estimator that also estimates loads gives its
:class:`~tendoscope.estimation.base.Estimate` a ``load`` attribute, which the live output
passes on.
"""

from __future__ import annotations

from collections.abc import Callable

from tendoscope.errors import InputError
from tendoscope.setups.observers import DEFAULT_ESTIMATOR  # noqa: F401  (re-exported)

ESTIMATORS: dict[str, Callable] = {}
"""Name -> factory ``(model, x0, **options) -> Estimator``."""

OPTIONS: dict[str, frozenset | None] = {}
"""Name -> the option names its factory takes (``None``: any)."""

SDRE_SETTINGS = ("Q", "R", "alpha", "substeps")
"""The SDRE observer's settings, which every estimator is given."""

MEASUREMENT_OPTIONS = ("measurement",)
"""What the readings are (a :class:`~tendoscope.model.measurement.Measurement` of the model;
default the tendon lengths): every built-in estimator takes it."""

LOAD_OPTIONS = ("load_points", "load_noise")
"""Unknown-load estimation: arc lengths [m] of point forces, random-walk intensity [N/sqrt(s)]."""

OFFSET_OPTIONS = ("offset_drift",)
"""Load-cell offset drift estimation (:mod:`tendoscope.estimation.offset`): random-walk
intensity [N/sqrt(s)] (a weight for the SDRE, a physical intensity for the filters)."""

OFFSET_WITHOUT_LOAD = ("an offset drift without load_points: a load and the tension offsets act on the "
                       "tendon readings through the same static map and are not separable (docs/friction.md)")
"""Why an offset drift is refused together with unknown loads (:mod:`tendoscope.estimation.offset`)."""

FILTERS = ("ekf", "ukf")
"""The Kalman filters, whose noises are physical: the SDRE settings do not apply to them."""

BUILTIN = ("sdre",) + FILTERS
"""The estimators built in (:func:`names` also lists those registered later)."""

FILTER_OPTIONS = ("process_noise", "measurement_noise", "P0")
"""The Kalman filters' noises (:class:`~tendoscope.estimation.filtering.KalmanFilterBase`)."""


def register(name: str, factory: Callable, options=None) -> None:
    """Make ``factory`` available as ``--estimator name``; ``options``: the option names it
    takes (default: any)."""
    ESTIMATORS[name] = factory
    OPTIONS[name] = None if options is None else frozenset(options)


def _load(model, load_points, load_noise):
    """The :class:`~tendoscope.estimation.load.LoadAugmentation` of the options, or ``None``."""
    if load_points is None:
        if load_noise is not None:
            raise InputError("load_noise", load_noise, "a load noise only with load_points (unknown loads)")
        return None
    from tendoscope.estimation.load import LoadAugmentation

    return LoadAugmentation(model, load_points, load_noise=load_noise)


def _augmentation(model, x0, load_points, load_noise, offset_drift, alpha):
    """The state augmentation of the options: unknown loads, offset drifts (PBH-checked at
    ``x0`` with the decay shift ``alpha`` [1/s]) or ``None``; not both."""
    load = _load(model, load_points, load_noise)
    if offset_drift is None:
        return load
    if load is not None:
        raise InputError("offset_drift", offset_drift, OFFSET_WITHOUT_LOAD)
    from tendoscope.estimation.offset import OffsetAugmentation

    return OffsetAugmentation(model, offset_drift, x_ref=x0, alpha=alpha)


def _sdre(model, x0, Q=None, R=None, alpha=None, substeps=None, load_points=None, load_noise=None,
          measurement=None, offset_drift=None):
    from tendoscope.estimation.sdre import SDREObserver

    # None: the observer's defaults (tendoscope.setups.observers via SDREObserver's signature;
    # R by the measurement's noise, the paper's 0.1 per tendon reading)
    given = {k: v for k, v in (("Q", Q), ("R", R), ("alpha", alpha), ("substeps", substeps)) if v is not None}
    from tendoscope.setups.observers import SDRE_ALPHA

    load = _augmentation(model, x0, load_points, load_noise, offset_drift, SDRE_ALPHA if alpha is None else alpha)
    return SDREObserver(model, x0=x0, load=load, measurement=measurement, **given)


def _filter(kind: str) -> Callable:
    def factory(model, x0, Q=None, R=None, alpha=None, substeps=None, load_points=None, load_noise=None,
                process_noise=None, measurement_noise=None, P0=None, measurement=None, offset_drift=None):
        # Q, R, alpha, substeps: the SDRE's settings, not used (module docstring)
        if kind == "ekf":
            from tendoscope.estimation.ekf import EKF as cls
        else:
            from tendoscope.estimation.ukf import UKF as cls
        kw = {} if measurement_noise is None else {"measurement_noise": measurement_noise}
        return cls(model, process_noise=process_noise, P0=P0, x0=x0,
                   load=_augmentation(model, x0, load_points, load_noise, offset_drift, 0.0),
                   measurement=measurement, **kw)

    factory.__name__ = f"_{kind}"
    return factory


def _builtin() -> None:
    if "sdre" not in ESTIMATORS:
        register("sdre", _sdre, SDRE_SETTINGS + LOAD_OPTIONS + OFFSET_OPTIONS + MEASUREMENT_OPTIONS)
    for kind in FILTERS:
        if kind not in ESTIMATORS:
            register(kind, _filter(kind), SDRE_SETTINGS + LOAD_OPTIONS + OFFSET_OPTIONS + FILTER_OPTIONS
                     + MEASUREMENT_OPTIONS)


def names() -> list[str]:
    """The registered estimator names."""
    _builtin()
    return sorted(ESTIMATORS)


def make_estimator(name: str, model, x0=None, **options):
    """The estimator ``name`` for ``model`` starting at ``x0`` (:class:`InputError` for an
    unknown name or an option it does not take). Every estimator takes ``slack_tension``
    [N] (``None``: off): the length reading of a tendon at or below that tension is dropped
    from that sample where it agrees with slack (one-sided) (:attr:`Estimator.slack_tension <tendoscope.estimation.base.Estimator.slack_tension>`)."""
    _builtin()
    slack = options.pop("slack_tension", None)
    if name not in ESTIMATORS:
        raise InputError("estimator", name, "one of " + ", ".join(names()))
    takes = OPTIONS.get(name)
    if takes is not None:
        bad = sorted(set(options) - takes)
        if bad:
            raise InputError(bad[0], options[bad[0]],
                             f"an option of the {name} estimator ({', '.join(sorted(takes))})")
    est = ESTIMATORS[name](model, x0, **options)
    if slack is not None:
        from tendoscope.errors import check_finite

        est.slack_tension = check_finite("slack_tension", slack, nonneg=True, unit="N")
    return est
