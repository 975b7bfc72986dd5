"""Observability of the SDC pair ``(C(x), A(x) + alpha I)`` (paper eq. 21, PBH test).

``rank [lambda I - (A + alpha I); C] = n`` for every eigenvalue ``lambda`` of
``A + alpha I``. The pair is *detectable* when the test only fails for eigenvalues with
``Re(lambda) < 0``; detectability is what the Riccati equation (18) needs for a stabilising
solution. The numerical margin is the smallest singular value of the PBH matrix over the
eigenvalues, scaled as documented in :mod:`tendoscope.estimation.pbh` (the one PBH test of
the package, also used by the Riccati solver).
"""

from __future__ import annotations

import numpy as np

from tendoscope.errors import check_finite
from tendoscope.estimation.pbh import PBHResult, pbh_test
from tendoscope.estimation.sdc import sdc_form
from tendoscope.model.gvs import GVSModel, check_model

__all__ = ["PBHResult", "modes_seen", "observability_along", "observability_at", "pbh_test",
           "sensor_observability"]


def observability_at(model: GVSModel, x, alpha: float = 1.0, u_e=None, rtol: float = 1e-10,
                     measurement=None) -> PBHResult:
    """PBH test of the model's SDC pair at state ``x = [q, qdot]`` (``alpha`` [1/s] >= 0)
    with the output rows of ``measurement`` (a :class:`~tendoscope.model.measurement.Measurement`
    of ``model``, e.g. a :class:`~tendoscope.model.measurement.Stack` of sensors; default
    the tendon lengths)."""
    alpha = check_finite("alpha", alpha, nonneg=True, unit="1/s")
    if measurement is None:
        s = sdc_form(model, x, None, u_e)
    else:
        s = check_model(model).system_with(measurement).sdc(x, None, u_e)
    return pbh_test(s.A, s.C, alpha, rtol)


def observability_along(model: GVSModel, states, alpha: float = 1.0, rtol: float = 1e-10,
                        measurement=None) -> list[PBHResult]:
    """PBH test at every state of a trajectory ``states`` (K, 2n)."""
    return [observability_at(model, x, alpha, rtol=rtol, measurement=measurement)
            for x in np.asarray(states)]


def modes_seen(result: PBHResult) -> int:
    """How many eigenvalues (with multiplicity) of ``A + alpha I`` pass the PBH rank test:
    the number of modes the output sees (``n`` when observable)."""
    return result.n - len(result.unobservable)


def sensor_observability(model: GVSModel, x, parts: dict, alpha: float = 1.0, rtol: float = 1e-10,
                         static_rtol: float = 1e-6) -> dict:
    """Per sensor set, at state ``x``: ``{name: {"modes_seen", "static_rank", "observable",
    "detectable", "margin"}}`` for ``parts`` (name -> a
    :class:`~tendoscope.model.measurement.Measurement` of ``model``, e.g. one per sensor and
    their :class:`~tendoscope.model.measurement.Stack`). ``modes_seen``: the eigenvalues of
    ``A + alpha I`` that pass the PBH test (:func:`modes_seen`); ``static_rank``: the
    numerical rank of ``dh/dq`` (relative ``static_rtol`` after scaling each output by its
    noise), the number of shape coordinates the readings fix at rest."""
    out = {}
    n = model.n
    for name, meas in parts.items():
        r = observability_at(model, x, alpha, rtol=rtol, measurement=meas)
        Hq = meas.H(np.asarray(x, dtype=float))[:, :n] / np.asarray(meas.std)[:, None]
        sv = np.linalg.svd(Hq, compute_uv=False) if Hq.size else np.zeros(0)
        srank = int(np.sum(sv > static_rtol * sv[0])) if len(sv) and sv[0] > 0 else 0
        out[name] = {"modes_seen": modes_seen(r), "static_rank": srank, "observable": r.observable,
                     "detectable": r.detectable, "margin": r.margin}
    return out
