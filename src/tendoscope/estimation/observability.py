"""Observability of the SDC pair ``(C(x), A(x) + alpha I)`` (paper eq. 21, PBH test).

``rank [lambda I - (A + alpha I); C] = n`` for every eigenvalue ``lambda`` of
``A + alpha I``. The pair is *detectable* when the test only fails for eigenvalues with
``Re(lambda) < 0``; detectability is what the Riccati equation (18) needs for a stabilising
solution. The numerical margin is the smallest singular value of the PBH matrix over the
eigenvalues, computed after a diagonal similarity balancing of ``A + alpha I`` (which
leaves the PBH rank unchanged: ``q`` and ``qdot`` differ in scale by the fast modal
frequencies) and divided by ``max(||A + alpha I||_2, ||C||_2)`` of the balanced pair so
that it is dimensionless; a margin near machine precision means "observable on paper, not
in floating point".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from tendoscope.estimation.sdc import sdc_form
from tendoscope.model.gvs import GVSModel


@dataclass
class PBHResult:
    """PBH test at one state: ``rank`` (minimum over eigenvalues) of ``n``; ``margin``
    (relative smallest singular value); the eigenvalue where it is weakest; eigenvalues
    that failed the rank test."""

    n: int
    rank: int
    margin: float
    weakest_eigenvalue: complex
    observable: bool
    detectable: bool
    unobservable: list = field(default_factory=list)

    def as_dict(self):
        return {"n": self.n, "rank": self.rank, "margin": self.margin,
                "weakest_eigenvalue": [self.weakest_eigenvalue.real, self.weakest_eigenvalue.imag],
                "observable": self.observable, "detectable": self.detectable,
                "unobservable_eigenvalues": [[z.real, z.imag] for z in self.unobservable]}


def pbh_test(A, C, alpha: float = 0.0, rtol: float = 1e-10) -> PBHResult:
    """PBH rank test of ``(C, A + alpha I)``; a singular value below ``rtol`` times the
    scale counts as rank-deficient."""
    A = np.asarray(A, dtype=float)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    n = A.shape[0]
    F0 = A + alpha * np.eye(n)
    F, (sc, _) = scipy.linalg.matrix_balance(F0, permute=False, separate=True)
    C = C * sc[None, :]
    C = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300) * np.linalg.norm(F, 2)
    scale = max(np.linalg.norm(F, 2), np.linalg.norm(C, 2), 1e-300)
    lam = np.linalg.eigvals(F)
    I = np.eye(n)
    rank_min, margin, weakest, bad = n, np.inf, 0j, []
    for lv in lam:
        s = np.linalg.svd(np.vstack([lv * I - F, C]), compute_uv=False)
        rel = s / scale
        rk = int(np.sum(rel > rtol))
        if rel[-1] < margin:
            margin, weakest = float(rel[-1]), complex(lv)
        if rk < n:
            bad.append(complex(lv))
        rank_min = min(rank_min, rk)
    observable = not bad
    detectable = all(z.real < 0 for z in bad)
    return PBHResult(n, rank_min, margin, weakest, observable, detectable, bad)


def observability_at(model: GVSModel, x, alpha: float = 1.0, u_e=None, rtol: float = 1e-10) -> PBHResult:
    """PBH test of the model's SDC pair at state ``x = [q, qdot]``."""
    s = sdc_form(model, x, None, u_e)
    return pbh_test(s.A, s.C, alpha, rtol)


def observability_along(model: GVSModel, states, alpha: float = 1.0, rtol: float = 1e-10) -> list[PBHResult]:
    """PBH test at every state of a trajectory ``states`` (K, 2n)."""
    return [observability_at(model, x, alpha, rtol=rtol) for x in np.asarray(states)]
