"""Estimator registry of the sweep.

``ESTIMATORS[type](model, settings) -> Estimator`` builds an estimator
(:class:`tendoscope.estimation.base.Estimator`) on the observer's ``model`` from the task's
flat settings (``estimator.Q``, ``estimator.R``, ``estimator.alpha``,
``estimator.substeps``, ...). Another estimator (EKF, UKF, ...) plugs in with one line::

    ESTIMATORS["ekf"] = lambda model, s: EKF(model, Q=s["estimator.Q"], R=s["estimator.R"])

When :mod:`tendoscope.estimation.estimators` (EKF, UKF) is installed, ``"ekf"`` and
``"ukf"`` are registered with their own default noise settings.

An estimator that also estimates the unknown tip load may provide ``tip_load()`` -> the
estimated tip force (3,) [N], spatial frame; the sweep then reports ``load_error_N``.
"""

from __future__ import annotations


def _sdre(model, s):
    from tendoscope.estimation.sdre import SDREObserver

    return SDREObserver(model, Q=s["estimator.Q"], R=s["estimator.R"], alpha=s["estimator.alpha"],
                        substeps=s["estimator.substeps"])


ESTIMATORS = {"sdre": _sdre}
"""Estimator factories by ``estimator.type``."""

try:  # the EKF / UKF of tendoscope.estimation.estimators (the `filters` work), when present
    from tendoscope.estimation.estimators import make_estimator as _make
except ImportError:
    pass
else:
    # their own physical noise defaults (estimator.Q, R, alpha are the SDRE's weights)
    ESTIMATORS.update({k: (lambda model, s, _k=k: _make(_k, model)) for k in ("ekf", "ukf")})
