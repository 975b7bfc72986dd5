"""The estimators by name (``tendoscope estimate --estimator sdre|ekf|ukf``).

:func:`make_estimator` builds one on a model, optionally with unknown-load estimation
(:class:`~tendoscope.estimation.load.LoadAugmentation` at the given arc lengths). Options
that do not apply to the chosen estimator are errors, so a typo is not silently ignored:
the SDRE takes the weights ``Q``, ``R``, ``alpha``, ``substeps`` (paper, non-physical);
the EKF and UKF take ``process_noise``, ``measurement_noise`` [m] and ``P0`` (physical, see
:mod:`tendoscope.estimation.filtering`).
"""

from __future__ import annotations

from tendoscope.errors import InputError

ESTIMATORS = ("sdre", "ekf", "ukf")
_OPTIONS = {"sdre": {"Q", "R", "alpha", "substeps", "riccati"},
            "ekf": {"process_noise", "measurement_noise", "P0"},
            "ukf": {"process_noise", "measurement_noise", "P0", "points", "alpha", "beta", "kappa"}}


def make_estimator(name: str, model, x0=None, load_points=None, load_noise=None, load_moment=False,
                   **options):
    """Estimator ``name`` (one of :data:`ESTIMATORS`) on ``model`` from the initial estimate
    ``x0 = [q, qdot]``; with ``load_points`` (arc lengths [m], e.g. ``[L]`` for the tip)
    it also estimates unknown point forces there (random walk of ``load_noise``
    [N/sqrt(s)]; default the estimator's). ``options`` are the estimator's own (module
    docstring); ``None`` values are dropped (defaults)."""
    from tendoscope.estimation.load import LoadAugmentation

    if name not in ESTIMATORS:
        raise InputError("estimator", name, " or ".join(ESTIMATORS))
    options = {k: v for k, v in options.items() if v is not None}
    bad = sorted(set(options) - _OPTIONS[name])
    if bad:
        raise InputError(bad[0], options[bad[0]], f"an option of the {name} estimator ({', '.join(sorted(_OPTIONS[name]))})")
    load = None
    if load_points is not None:
        load = LoadAugmentation(model, load_points, moment=load_moment, load_noise=load_noise)
    if name == "sdre":
        from tendoscope.estimation.sdre import SDREObserver

        return SDREObserver(model, x0=x0, load=load, **options)
    if name == "ekf":
        from tendoscope.estimation.ekf import EKF

        return EKF(model, x0=x0, load=load, **options)
    from tendoscope.estimation.ukf import UKF

    return UKF(model, x0=x0, load=load, **options)
