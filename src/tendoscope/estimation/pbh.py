"""The one PBH (Popov-Belevitch-Hautus) test of a pair ``(C, A + alpha I)`` (paper eq. 21).

``rank [lambda I - F; C] = n`` for every eigenvalue ``lambda`` of ``F = A + alpha I``. The
pair is *observable* when the rank never drops and *detectable* when it only drops for
eigenvalues with ``Re(lambda) < -rtol * scale`` (strictly stable; a hidden mode on the
imaginary axis, up to round-off, is not detectable): detectability is what the filter
Riccati equation (18) needs for a stabilising solution.

Scaling (documented once, here): ``F`` is balanced by a diagonal similarity
(:func:`scipy.linalg.matrix_balance`, no permutation: ``q`` and ``qdot`` differ in scale by
the fast modal frequencies), ``C`` is transformed with it and each of its rows normalised
to ``||F||_2`` (output units do not matter for the rank); singular values are divided by
``scale = max(||F||_2, ||C||_2)`` of the balanced pair, so the margins are dimensionless.
None of these steps changes the PBH rank. A singular value below ``rtol`` counts as
rank-deficient; a margin near machine precision means "observable on paper, not in
floating point". Used by :mod:`tendoscope.estimation.observability` (the observability
study and CLI) and :mod:`tendoscope.estimation.riccati` (classifying a failed solve).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg


@dataclass
class PBHResult:
    """PBH test: ``rank`` (minimum over eigenvalues) of ``n``; ``margin`` (relative smallest
    singular value over all eigenvalues) and the eigenvalue where it is weakest;
    ``margin_unstable`` the same over the eigenvalues with ``Re >= -rtol * scale`` (``inf`` if
    there are none: what detectability rests on); eigenvalues that failed the rank test."""

    n: int
    rank: int
    margin: float
    weakest_eigenvalue: complex
    observable: bool
    detectable: bool
    unobservable: list = field(default_factory=list)
    margin_unstable: float = float("inf")

    def as_dict(self):
        return {"n": self.n, "rank": self.rank, "margin": self.margin,
                "weakest_eigenvalue": [self.weakest_eigenvalue.real, self.weakest_eigenvalue.imag],
                "observable": self.observable, "detectable": self.detectable,
                "unobservable_eigenvalues": [[z.real, z.imag] for z in self.unobservable]}


def pbh_test(A, C, alpha: float = 0.0, rtol: float = 1e-10) -> PBHResult:
    """PBH rank test of ``(C, A + alpha I)`` with the scaling of the module docstring; a
    relative singular value below ``rtol`` counts as rank-deficient."""
    A = np.asarray(A, dtype=float)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    n = A.shape[0]
    F0 = A + float(alpha) * np.eye(n)
    F, (sc, _) = scipy.linalg.matrix_balance(F0, permute=False, separate=True)
    C = C * sc[None, :]
    C = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300) * np.linalg.norm(F, 2)
    scale = max(np.linalg.norm(F, 2), np.linalg.norm(C, 2), 1e-300)
    lam = np.linalg.eigvals(F)
    I = np.eye(n)
    stable_below = -rtol * scale
    rank_min, margin, weakest, bad, m_unst = n, np.inf, 0j, [], np.inf
    for lv in lam:
        s = np.linalg.svd(np.vstack([lv * I - F, C]), compute_uv=False)
        rel = s / scale
        rk = int(np.sum(rel > rtol))
        if rel[-1] < margin:
            margin, weakest = float(rel[-1]), complex(lv)
        if lv.real >= stable_below:
            m_unst = min(m_unst, float(rel[-1]))
        if rk < n:
            bad.append(complex(lv))
        rank_min = min(rank_min, rk)
    observable = not bad
    detectable = all(z.real < stable_below for z in bad)
    return PBHResult(n, rank_min, margin, weakest, observable, detectable, bad, m_unst)
