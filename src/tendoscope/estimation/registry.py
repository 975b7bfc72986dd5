"""Estimators by name, for ``tendoscope estimate`` / ``tendoscope live --estimator NAME``.

Each entry of :data:`ESTIMATORS` maps a name to a factory
``factory(model, x0, **options) -> Estimator`` (see :mod:`tendoscope.estimation.base`),
where ``x0`` is the initial estimate ``[q, qdot]`` and ``options`` the estimator's own
settings (for the SDRE observer ``Q``, ``R``, ``alpha``, ``substeps``). Another estimator
(EKF, UKF, load estimation) plugs in with one :func:`register` call in its module and one
import in :func:`_builtin`; an estimator that also estimates loads gives its
:class:`~tendoscope.estimation.base.Estimate` a ``load`` attribute, which the live output
passes on.
"""

from __future__ import annotations

from collections.abc import Callable

from tendoscope.errors import InputError

ESTIMATORS: dict[str, Callable] = {}
"""Name -> factory ``(model, x0, **options) -> Estimator``."""

DEFAULT_ESTIMATOR = "sdre"


def register(name: str, factory: Callable) -> None:
    """Make ``factory`` available as ``--estimator name``."""
    ESTIMATORS[name] = factory


def _sdre(model, x0, Q=None, R=None, alpha=None, substeps: int = 1):
    from tendoscope.estimation.sdre import SDREObserver
    from tendoscope.setups.paper import PAPER_ALPHA, PAPER_Q, PAPER_R

    return SDREObserver(model, Q=PAPER_Q if Q is None else Q, R=PAPER_R if R is None else R,
                        alpha=PAPER_ALPHA if alpha is None else alpha, x0=x0, substeps=substeps)


def _builtin() -> None:
    if "sdre" not in ESTIMATORS:
        register("sdre", _sdre)


def names() -> list[str]:
    """The registered estimator names."""
    _builtin()
    return sorted(ESTIMATORS)


def make_estimator(name: str, model, x0=None, **options):
    """The estimator ``name`` for ``model`` starting at ``x0`` (:class:`InputError` for an
    unknown name)."""
    _builtin()
    if name not in ESTIMATORS:
        raise InputError("estimator", name, "one of " + ", ".join(names()))
    return ESTIMATORS[name](model, x0, **options)
