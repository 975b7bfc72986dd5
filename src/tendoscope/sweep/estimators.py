"""Estimator registry of the sweep.

``ESTIMATORS[type](model, settings) -> Estimator`` builds an estimator
(:class:`tendoscope.estimation.base.Estimator`) on the observer's ``model`` from the task's
flat settings (``estimator.Q``, ``estimator.R``, ``estimator.alpha``,
``estimator.substeps``, ...). Another estimator (EKF, UKF, ...) plugs in with one line::

    ESTIMATORS["ekf"] = lambda model, s: EKF(model, Q=s["estimator.Q"], R=s["estimator.R"])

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
