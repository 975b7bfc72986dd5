"""Fast exact solver for the filter (observer) algebraic Riccati equation of the SDRE observer.

Equation (alpha-shifted filter ARE, eq. 18 of the paper)::

    0 = (A + alpha I) P + P (A + alpha I)^T - P C^T R^-1 C P + Q

with ``Q`` (n x n) and ``R`` (m x m) symmetric positive definite and ``alpha >= 0``.
Write ``F = A + alpha I`` and ``G = C^T R^-1 C``.  The wanted ``P`` is the symmetric
positive (semi)definite *stabilising* solution, i.e. the closed-loop observer matrix
``F - P G`` (error dynamics ``e' = (F - L C) e`` with gain ``L = P C^T R^-1``) is Hurwitz.
It exists iff ``(C, F)`` is detectable (given ``Q > 0``), and it is the same ``P`` that
``scipy.linalg.solve_continuous_are(a=F.T, b=C.T, q=Q, r=R)`` returns (the filter ARE is
the dual of the control ARE).  With ``alpha > 0`` the observer error decays at least as
fast as ``exp(-alpha t)``: ``A - P G`` has all eigenvalues with real part ``< -alpha``.

Methods
-------
``"newton-kleinman"``
    Newton's method on the ARE, warm-started from a previous solution ``P0``.  Iteration
    ``k`` solves the Lyapunov equation ``A_k X + X A_k^T + Q + P_k G P_k = 0`` with
    ``A_k = F - P_k G`` and sets ``P_{k+1} = X``.  It converges quadratically provided
    ``A_0`` is Hurwitz (the warm start is *stabilising*); this is checked by the Lyapunov
    solver itself, and a non-stabilising warm start is reported instead of used.  The
    Lyapunov solver is compiled with numba: for ``n <= KRON_MAX_N`` the Kronecker system
    restricted to the ``n(n+1)/2`` symmetric unknowns is solved by LU, above that the
    matrix-sign-function Newton iteration (with determinant scaling) on the block
    triangular ``[[A_k, W], [0, -A_k^T]]`` is used; both were measured to be the faster
    choice in their range (see ``benchmarks/bench_riccati.py``).
``"hamiltonian"``
    Direct (cold) solve: the determinant-scaled matrix-sign-function Newton iteration on
    the balanced ``2n x 2n`` Hamiltonian ``H = [[F^T, -G], [-Q, -F]]``, ``P`` from the
    least-squares system ``[S12; S22 + I] P = -[S11 + I; S21]`` with ``S = sign(H)``
    (Householder QR), then polished by Newton-Kleinman steps until the residual is below
    ``tol`` (``iterations`` counts these; often 0).  Compiled with numba.
``"scipy"``
    ``scipy.linalg.solve_continuous_are``, used only as the last resort (the sign
    function loses accuracy for extremely ill-conditioned problems, e.g. Q/R ~ 1e15).

Every ``P`` returned with ``ok=True`` is verified: finite, exactly symmetric, residual
criterion below met, and closed loop ``Acl = F - P G`` Hurwitz.  The Hurwitz property is
certified cheaply by Lyapunov's inertia theorem (``P > 0`` and ``-(Acl P + P Acl^T) > 0``,
both by Cholesky, imply ``Acl`` Hurwitz), with an eigenvalue check as fallback when ``Q``
is only semidefinite.  When no stabilising solution exists (``(C, F)`` not detectable,
which includes unobservable modes on the imaginary axis) the result has ``ok=False``,
``status="not_detectable"`` -- never a wrong ``P`` or NaN.

Relative residual (``RiccatiResult.residual``), computed for the returned ``P``::

    ||Res||_F / (||Q||_F + 2 ||F P||_F + ||P G P||_F),   Res = F P + P F^T - P G P + Q

i.e. relative to the size of the terms that make it up.  ``P G P`` is evaluated as
``Y^T Y`` with ``Y = K P``, ``K = L^-1 C``, ``R = L L^T`` (``G = K^T K``), which avoids the
cancellation of ``(P G) P`` when ``P`` is huge in weakly observed directions (small ``R``).
Convergence / ``ok`` requires ``residual <= tol`` *or* that the residual is at the rounding
level of its own evaluation: ``||Res||_F / || |Q| + |F||P| + |P||F|^T + S + S^T ||_F <=
1e-14`` with ``S = |Y|^T |K| |P|`` (``|.|`` elementwise).  The second test only matters for
very ill-conditioned problems (e.g. ``R`` tiny relative to ``Q``) whose ``residual`` has a
floor above ``tol`` in double precision; then ``residual`` may exceed ``tol`` with
``ok=True``.  Well-conditioned problems reach 1e-16 .. 1e-12.  ``tol`` values below
``TOL_FLOOR`` are raised to it.  ``Q = 0`` (solution ``P = 0``) is not supported.

All matrices are float64; inputs are converted to C-contiguous float64 arrays.  The first
call compiles the numba kernels (a few seconds, then cached on disk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numba import njit

from tendoscope.errors import InputError
from tendoscope.estimation.pbh import pbh_test
from tendoscope.status import Status

__all__ = [
    "RiccatiResult",
    "RiccatiSolver",
    "solve_filter_are",
    "KRON_MAX_N",
    "TOL_FLOOR",
]

#: Largest state size for which the Newton-Kleinman Lyapunov step uses the Kronecker/LU
#: solver; above it the Lyapunov sign iteration is used (faster there, see benchmark).
#: Compile-time constant of the numba kernels (changing it at run time has no effect).
KRON_MAX_N = 6
#: Smallest accepted relative-residual tolerance.
TOL_FLOOR = 1e-14
#: A P whose residual is at the rounding level of its own evaluation (componentwise
#: relative residual <= _ROUND_TOL) is accepted even if ``residual > tol``.
_ROUND_TOL = 1e-14
#: Tolerance of the PBH test used to classify a failed solve as "not_detectable".
_PBH_CLASSIFY_TOL = 1e-7

# Status codes of the numba kernels.
_OK = 0
_NOT_HURWITZ = 1  # Lyapunov matrix (closed loop of the iterate) not Hurwitz
_NOT_CONVERGED = 2
_NUMERICAL = 3  # singular pivot / non-finite values
_RANK = 4  # sign-function subspace not of graph form
_UNCERTIFIED = 5  # converged, closed loop not certified Hurwitz by the Lyapunov test


@dataclass(frozen=True)
class RiccatiResult:
    """Outcome of one filter-ARE solve.

    Attributes
    ----------
    P : (n, n) symmetric ndarray.  The stabilising solution when ``ok``; on failure it is
        the warm start (or zeros when there is none) -- never NaN -- and ``status`` says why.
    ok : True iff ``P`` is the stabilising solution to tolerance (finite, symmetric,
        ``residual <= tol`` or at rounding level, ``F - P G`` verified Hurwitz).
    status : a :class:`~tendoscope.status.Status`: ``"ok"``, ``"not_detectable"`` (no stabilising solution: a mode of
        ``A + alpha I`` with ``Re >= 0`` is unobservable through ``C``), ``"not_converged"``
        (no method reached ``tol``/verification although the PBH test passed, e.g. an
        extremely ill-conditioned problem), ``"invalid_input"`` (shapes, non-finite
        entries, ``Q`` not symmetric, ``R`` not symmetric positive definite, ``alpha < 0``).
    message : human-readable cause (also names a fallback that was taken).
    iterations : Newton-Kleinman iterations used (for ``"hamiltonian"`` the polishing
        steps after the direct solve, often 0; 0 for ``"scipy"``).
    residual : relative residual of the returned ``P`` (definition in the module doc).
    method : ``"newton-kleinman"``, ``"hamiltonian"`` or ``"scipy"`` -- the method that
        produced ``P`` (on failure: the last one tried).
    """

    P: np.ndarray
    ok: bool
    status: Status
    message: str
    iterations: int
    residual: float
    method: str


# --------------------------------------------------------------------------------------
# numba kernels (float64, C-contiguous)
# --------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _lu_factor(a, piv):
    """In-place LU with partial pivoting, PA = LU.  Returns (ok, log|det|)."""
    n = a.shape[0]
    for i in range(n):
        piv[i] = i
    logdet = 0.0
    for k in range(n):
        p = k
        amax = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > amax:
                amax = v
                p = i
        if not (amax > 0.0) or not np.isfinite(amax):
            return False, 0.0
        if p != k:
            for j in range(n):
                t = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = t
            t2 = piv[k]
            piv[k] = piv[p]
            piv[p] = t2
        logdet += math.log(amax)
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            f = a[i, k] * inv
            a[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
    return True, logdet


@njit(cache=True, error_model="numpy")
def _inv_logdet(M):
    """Inverse of a square matrix and log|det|.  Returns (inv, ok, logdet)."""
    n = M.shape[0]
    a = M.copy()
    piv = np.empty(n, dtype=np.int64)
    ok, logdet = _lu_factor(a, piv)
    X = np.zeros((n, n))
    if not ok:
        return X, False, 0.0
    for i in range(n):
        X[i, piv[i]] = 1.0
    # forward substitution with unit lower L (row operations, contiguous)
    for i in range(n):
        for k in range(i):
            f = a[i, k]
            if f != 0.0:
                for j in range(n):
                    X[i, j] -= f * X[k, j]
    # back substitution with U
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            f = a[i, k]
            if f != 0.0:
                for j in range(n):
                    X[i, j] -= f * X[k, j]
        d = 1.0 / a[i, i]
        for j in range(n):
            X[i, j] *= d
    return X, True, logdet


@njit(cache=True, error_model="numpy")
def _norm1(M):
    n, m = M.shape
    best = 0.0
    for j in range(m):
        s = 0.0
        for i in range(n):
            s += abs(M[i, j])
        if s > best:
            best = s
    return best


@njit(cache=True, error_model="numpy")
def _fro(M):
    s = 0.0
    for v in M.ravel():
        s += v * v
    return math.sqrt(s)


@njit(cache=True, error_model="numpy")
def _symmetrize(M):
    n = M.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            v = 0.5 * (M[i, j] + M[j, i])
            M[i, j] = v
            M[j, i] = v


@njit(cache=True, error_model="numpy")
def _cholesky(S, L):
    """Lower Cholesky factor of the symmetric ``S`` into ``L``; False (``L`` partial) if
    ``S`` is not (numerically) positive definite."""
    n = S.shape[0]
    L[:, :] = 0.0
    for j in range(n):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not (d > 0.0) or not np.isfinite(d):
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@njit(cache=True, error_model="numpy")
def _cholesky_ok(S):
    """True iff the symmetric matrix S is (numerically) positive definite."""
    n = S.shape[0]
    return _cholesky(S, np.empty((n, n)))


@njit(cache=True, error_model="numpy")
def _lyap_sign(A, W, maxit):
    """Solve A X + X A^T + W = 0 (W symmetric) by the scaled sign-function iteration.

    Newton on Z = [[A, W], [0, -A^T]]: A_j -> sign(A) and W_j -> 2X, with determinant
    scaling c = |det A_j|^(1/n) until close.  sign(A) = -I iff A is Hurwitz, which is
    checked.  Returns (X, code).
    """
    n = A.shape[0]
    Ak = A.copy()
    Wk = W.copy()
    An = np.empty((n, n))
    Wn = np.empty((n, n))
    colsum = np.empty(n)
    dsum = np.empty(n)
    scale = True
    prev = np.inf
    code = _NOT_CONVERGED
    for _ in range(maxit):
        Ai, ok, logdet = _inv_logdet(Ak)
        if not ok:
            return Wk, _NUMERICAL
        c = math.exp(logdet / n) if scale else 1.0
        a = 0.5 / c
        b = 0.5 * c
        V = (Ai @ Wk) @ np.ascontiguousarray(Ai.T)
        for j in range(n):
            colsum[j] = 0.0
            dsum[j] = 0.0
        wsum = 0.0
        for i in range(n):
            for j in range(n):
                v = a * Ak[i, j] + b * Ai[i, j]
                An[i, j] = v
                colsum[j] += abs(v)
                dsum[j] += abs(v - Ak[i, j])
                if j >= i:
                    w = a * Wk[i, j] + b * 0.5 * (V[i, j] + V[j, i])
                    Wn[i, j] = w
                    Wn[j, i] = w
                    wsum += w
        diff = 0.0
        nrm = 0.0
        for j in range(n):
            diff = max(diff, dsum[j])
            nrm = max(nrm, colsum[j])
        Ak, An = An, Ak
        Wk, Wn = Wn, Wk
        if not np.isfinite(nrm) or not np.isfinite(wsum):
            return Wk, _NUMERICAL
        if diff <= 1e-6 * nrm:  # iterate error ~ diff^2 (quadratic convergence)
            code = _OK
            break
        if not scale and diff <= 1e-3 * nrm and diff >= 0.5 * prev:
            code = _OK  # stagnation at the rounding level of an ill-conditioned problem
            break
        if diff <= 1e-2 * nrm:
            scale = False
        prev = diff
    if code != _OK:
        return Wk, code
    # converged to sign(A); A is Hurwitz iff that is -I.  sign(A) + I has the eigenvalue
    # 2 for every unstable eigenvalue of A, so its 1-norm (>= spectral radius) is >= 2.
    for i in range(n):
        Ak[i, i] += 1.0
    if _norm1(Ak) > 1.0:
        return Wk, _NOT_HURWITZ
    for i in range(n):
        for j in range(n):
            Wk[i, j] *= 0.5
    return Wk, _OK


@njit(cache=True, error_model="numpy")
def _lyap_kron(A, W):
    """Solve A X + X A^T + W = 0 via the symmetric Kronecker system (n(n+1)/2 unknowns).

    Hurwitz check: with W > 0, X > 0 iff A is Hurwitz (inertia theorem).  The caller
    re-checks with the sign iteration when X is not positive definite (W only
    semidefinite).  Returns (X, code).
    """
    n = A.shape[0]
    N = n * (n + 1) // 2
    idx = np.empty((n, n), dtype=np.int64)
    r = 0
    for i in range(n):
        for j in range(i, n):
            idx[i, j] = r
            idx[j, i] = r
            r += 1
    M = np.zeros((N, N))
    b = np.empty(N)
    for i in range(n):
        for j in range(i, n):
            r = idx[i, j]
            b[r] = -W[i, j]
            for k in range(n):
                M[r, idx[k, j]] += A[i, k]
                M[r, idx[i, k]] += A[j, k]
    piv = np.empty(N, dtype=np.int64)
    ok, _ = _lu_factor(M, piv)
    X = np.zeros((n, n))
    if not ok:
        return X, _NUMERICAL
    # solve L U x = P b
    x = np.empty(N)
    for i in range(N):
        x[i] = b[piv[i]]
    for i in range(N):
        s = x[i]
        for k in range(i):
            s -= M[i, k] * x[k]
        x[i] = s
    for i in range(N - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, N):
            s -= M[i, k] * x[k]
        x[i] = s / M[i, i]
    for i in range(n):
        for j in range(i, n):
            v = x[idx[i, j]]
            X[i, j] = v
            X[j, i] = v
    if not np.isfinite(_fro(X)):
        return X, _NUMERICAL
    if not _cholesky_ok(X):
        return X, _NOT_HURWITZ
    return X, _OK


@njit(cache=True, error_model="numpy")
def _lyap(A, W, kind):
    """kind 0: automatic (Kronecker for n <= KRON_MAX_N), 1: Kronecker, 2: sign."""
    n = A.shape[0]
    if kind == 1 or (kind == 0 and n <= KRON_MAX_N):
        X, code = _lyap_kron(A, W)
        if code != _NOT_HURWITZ:
            return X, code
        # X not positive definite: A not Hurwitz, or W singular -- decide with the sign
        # iteration, which checks sign(A) = -I directly
    return _lyap_sign(A, W, 100)


@njit(cache=True, error_model="numpy")
def _residual(F, K, Q, P):
    """Relative residual of the filter ARE at the symmetric P (definition: module doc).

    K = L^-1 C (R = L L^T) is the whitened output matrix, G = K^T K.  The products are
    formed through Y = K P (P G P = Y^T Y, P G = Y^T K), which avoids the cancellation in
    P G P when P is large in directions C hardly sees (small R).
    Returns (res, res_round, PG, PGP, FP): res relative to the norms of the terms,
    res_round relative to the componentwise rounding-error scale of its evaluation
    (definitions in the module doc); PG = P G, PGP = P G P, FP = F P.
    """
    n = F.shape[0]
    m = K.shape[0]
    Y = K @ P
    FP = F @ P
    aP = np.abs(P)
    S1 = np.abs(F) @ aP  # |F| |P|
    T = np.abs(K) @ aP  # |K| |P|
    PGP = np.zeros((n, n))  # Y^T Y
    PG = np.zeros((n, n))  # Y^T K
    S3 = np.zeros((n, n))  # |Y|^T |K| |P|
    for k in range(m):
        for i in range(n):
            y = Y[k, i]
            ay = abs(y)
            for j in range(n):
                PGP[i, j] += y * Y[k, j]
                PG[i, j] += y * K[k, j]
                S3[i, j] += ay * T[k, j]
    r2 = 0.0
    e2 = 0.0
    q2 = 0.0
    g2 = 0.0
    f2 = 0.0
    for i in range(n):
        for j in range(i, n):
            g = 0.5 * (PGP[i, j] + PGP[j, i])
            PGP[i, j] = g
            PGP[j, i] = g
            r = FP[i, j] + FP[j, i] - g + Q[i, j]
            e = abs(Q[i, j]) + S1[i, j] + S1[j, i] + S3[i, j] + S3[j, i]
            w = 1.0 if i == j else 2.0
            r2 += w * r * r
            e2 += w * e * e
            q2 += w * Q[i, j] * Q[i, j]
            g2 += w * g * g
    for v in FP.ravel():
        f2 += v * v
    den = math.sqrt(q2) + 2.0 * math.sqrt(f2) + math.sqrt(g2)
    if not (den > 0.0):
        den = 1.0
    if not (e2 > 0.0):
        e2 = 1.0
    return math.sqrt(r2) / den, math.sqrt(r2 / e2), PG, PGP, FP


@njit(cache=True, error_model="numpy")
def _certify_hurwitz(P, PGP, FP):
    """True if F - P G is certified Hurwitz by Lyapunov's inertia theorem.

    With Acl = F - P G:  M = -(Acl P + P Acl^T) = 2 P G P - F P - P F^T.  P > 0 and M > 0
    (both by Cholesky) imply Acl Hurwitz: for a left eigenvector w of Acl,
    w^* M w = -2 Re(lambda) w^* P w.  False means "not certified" (e.g. Q only
    semidefinite); the caller then checks the eigenvalues.
    """
    n = P.shape[0]
    M = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            M[i, j] = 2.0 * PGP[i, j] - FP[i, j] - FP[j, i]
    return _cholesky_ok(P) and _cholesky_ok(M)


@njit(cache=True, error_model="numpy")
def _nk_core(F, K, Q, P0, tol, max_newton, kind):
    """Newton-Kleinman from P0.  Returns (P, code, iterations, residual).

    Iteration: A_k = F - P_k G, solve A_k P + P A_k^T + Q + P_k G P_k = 0.  Stops when the
    relative residual is <= tol (or at rounding level, res_round <= _ROUND_TOL).
    code _NOT_HURWITZ with iterations == 0 means P0 is not stabilising; _UNCERTIFIED
    means converged but the cheap Hurwitz certificate failed (caller checks eigenvalues).
    """
    n = F.shape[0]
    P = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.5 * (P0[i, j] + P0[j, i])
    Ak = np.empty((n, n))
    Wk = np.empty((n, n))
    it = 0
    prev = np.inf
    while True:
        res, res_round, PG, PGP, FP = _residual(F, K, Q, P)
        if not np.isfinite(res):
            return P, _NUMERICAL, it, res
        if res <= tol or res_round <= _ROUND_TOL:
            if _certify_hurwitz(P, PGP, FP):
                return P, _OK, it, res
            return P, _UNCERTIFIED, it, res
        if it >= max_newton or (it >= 2 and res >= prev):
            return P, _NOT_CONVERGED, it, res
        prev = res
        for i in range(n):
            for j in range(n):
                Ak[i, j] = F[i, j] - PG[i, j]
                Wk[i, j] = Q[i, j] + PGP[i, j]
        Pn, code = _lyap(Ak, Wk, kind)
        if code != _OK:
            return P, code, it, res
        P = Pn
        it += 1


@njit(cache=True, error_model="numpy")
def _lstsq_qr(M, B, X):
    """Least squares min ||M X - B||_F by Householder QR (M: p x n, p >= n).

    M and B are overwritten; the solution goes to X (n x k).  False if M is
    (numerically) rank deficient.
    """
    p, n = M.shape
    k = B.shape[1]
    v = np.empty(p)
    wM = np.empty(n)
    wB = np.empty(k)
    for j in range(n):
        s = 0.0
        for i in range(j, p):
            s += M[i, j] * M[i, j]
        nrm = math.sqrt(s)
        if not (nrm > 0.0):
            return False
        a = -nrm if M[j, j] >= 0.0 else nrm
        for i in range(j, p):
            v[i] = M[i, j]
        v[j] -= a
        vv = s - M[j, j] * M[j, j] + v[j] * v[j]
        if vv > 0.0:
            beta = 2.0 / vv
            for c in range(j, n):
                wM[c] = 0.0
            for c in range(k):
                wB[c] = 0.0
            for i in range(j, p):
                vi = v[i]
                for c in range(j, n):
                    wM[c] += vi * M[i, c]
                for c in range(k):
                    wB[c] += vi * B[i, c]
            for i in range(j, p):
                f = beta * v[i]
                for c in range(j, n):
                    M[i, c] -= f * wM[c]
                for c in range(k):
                    B[i, c] -= f * wB[c]
    dmax = 0.0
    for j in range(n):
        dmax = max(dmax, abs(M[j, j]))
    for j in range(n):
        if not (abs(M[j, j]) > 1e-13 * dmax):
            return False
    for i in range(n - 1, -1, -1):
        d = 1.0 / M[i, i]
        for c in range(k):
            s = B[i, c]
            for t in range(i + 1, n):
                s -= M[i, t] * X[t, c]
            X[i, c] = s * d
    return True


@njit(cache=True, error_model="numpy")
def _sign_care(F, K, Q, maxit):
    """Stabilising P from the sign of the Hamiltonian H = [[F^T, -G], [-Q, -F]].

    The Hamiltonian is first balanced (P = rho Pt with ||rho G|| = ||Q / rho||).  Scaled
    Newton iteration Z <- (Z / c + c Z^-1) / 2, c = |det Z|^(1/2n) (switched off near
    convergence).  The Hamiltonian structure is deliberately *not* re-imposed: projecting
    the rounding errors of an ill-conditioned inverse onto the structure was measured to
    stall the iteration (Q/R ratio ~1e12), while the unstructured iteration converges.
    Then sign(H) [I; P] = -[I; P] gives the overdetermined system
    [S12; S22 + I] P = -[S11 + I; S21], solved by Householder QR.
    Returns (P, code, sign_iterations).
    """
    n = F.shape[0]
    N = 2 * n
    m = K.shape[0]
    G = np.zeros((n, n))
    for k in range(m):
        for i in range(n):
            for j in range(n):
                G[i, j] += K[k, i] * K[k, j]
    # balance: P = rho Pt solves the ARE with G -> rho G, Q -> Q / rho; pick
    # rho = sqrt(||Q|| / ||G||) so that both blocks have the same norm
    rho = 1.0
    gq = _fro(G)
    qq = _fro(Q)
    if gq > 0.0 and qq > 0.0:
        rho = math.sqrt(qq / gq)
    Z = np.empty((N, N))
    for i in range(n):
        for j in range(n):
            Z[i, j] = F[j, i]
            Z[i, n + j] = -rho * G[i, j]
            Z[n + i, j] = -Q[i, j] / rho
            Z[n + i, n + j] = -F[i, j]
    Zn = np.empty((N, N))
    colsum = np.empty(N)
    dsum = np.empty(N)
    scale = True
    prev = np.inf
    code = _NOT_CONVERGED
    its = 0
    for _ in range(maxit):
        its += 1
        Zi, ok, logdet = _inv_logdet(Z)
        if not ok:
            code = _NUMERICAL
            break
        c = math.exp(logdet / N) if scale else 1.0
        a = 0.5 / c
        b = 0.5 * c
        for i in range(N):
            for j in range(N):
                Zn[i, j] = a * Z[i, j] + b * Zi[i, j]
        for j in range(N):
            colsum[j] = 0.0
            dsum[j] = 0.0
        for i in range(N):
            for j in range(N):
                colsum[j] += abs(Zn[i, j])
                dsum[j] += abs(Zn[i, j] - Z[i, j])
        diff = 0.0
        nrm = 0.0
        for j in range(N):
            diff = max(diff, dsum[j])
            nrm = max(nrm, colsum[j])
        Z, Zn = Zn, Z
        if not np.isfinite(nrm):
            code = _NUMERICAL
            break
        if diff <= 1e-6 * nrm:  # iterate error ~ diff^2 (quadratic convergence)
            code = _OK
            break
        if not scale and diff <= 1e-3 * nrm and diff >= 0.5 * prev:
            code = _OK  # stagnation at the rounding level (Newton polish follows)
            break
        if diff <= 1e-2 * nrm:
            scale = False
        prev = diff
    P = np.zeros((n, n))
    if code != _OK:
        return P, code, its
    Ml = np.empty((N, n))
    B = np.empty((N, n))
    for i in range(n):
        for j in range(n):
            Ml[i, j] = Z[i, n + j]
            Ml[n + i, j] = Z[n + i, n + j]
            B[i, j] = -Z[i, j]
            B[n + i, j] = -Z[n + i, j]
        Ml[n + i, i] += 1.0
        B[i, i] -= 1.0
    if not _lstsq_qr(Ml, B, P):
        return P, _RANK, its
    _symmetrize(P)
    for i in range(n):
        for j in range(n):
            P[i, j] *= rho
    if not np.isfinite(_fro(P)):
        return np.zeros((n, n)), _NUMERICAL, its
    return P, _OK, its


@njit(cache=True, error_model="numpy")
def _prep(A, C, Q, Linv, alpha):
    """F = A + alpha I and the whitened output matrix K = L^-1 C (R = L L^T, G = K^T K).

    Returns (F, K, code): code 0 ok, 1 non-finite entries, 2 Q not symmetric.
    """
    n = A.shape[0]
    F = A.copy()
    K = np.zeros(C.shape)
    for v in A.ravel():
        if not np.isfinite(v):
            return F, K, 1
    for v in C.ravel():
        if not np.isfinite(v):
            return F, K, 1
    qmax = 0.0
    for v in Q.ravel():
        if not np.isfinite(v):
            return F, K, 1
        qmax = max(qmax, abs(v))
    for i in range(n):
        for j in range(i + 1, n):
            if abs(Q[i, j] - Q[j, i]) > 1e-10 * max(1.0, qmax):
                return F, K, 2
    for i in range(n):
        F[i, i] += alpha
    K = Linv @ C
    return F, K, 0


@njit(cache=True, error_model="numpy")
def _chol_inv(R):
    """Inverse of the Cholesky factor L of the SPD matrix R = L L^T.  Returns (Linv, ok)."""
    m = R.shape[0]
    L = np.zeros((m, m))
    Li = np.zeros((m, m))
    for v in R.ravel():
        if not np.isfinite(v):
            return Li, False
    for i in range(m):
        for j in range(i + 1, m):
            if abs(R[i, j] - R[j, i]) > 1e-10 * max(abs(R[i, i]), abs(R[j, j]), 1e-300):
                return Li, False
    if not _cholesky(R, L):
        return Li, False
    for c in range(m):
        for i in range(c, m):
            s = 1.0 if i == c else 0.0
            for k in range(c, i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    return Li, True


# --------------------------------------------------------------------------------------
# Python layer
# --------------------------------------------------------------------------------------

_CODE_TEXT = {
    _NOT_HURWITZ: "iterate not stabilising",
    _NOT_CONVERGED: "not converged",
    _NUMERICAL: "singular matrix / non-finite values",
    _RANK: "stable invariant subspace of the Hamiltonian is not of graph form",
}

_KERNEL_ERRORS = (ZeroDivisionError, FloatingPointError, ArithmeticError, np.linalg.LinAlgError)


def _closed_loop_hurwitz(F, K, P):
    """Eigenvalue check of F - P K^T K (used only when the Cholesky certificate fails)."""
    ev = np.linalg.eigvals(F - (P @ K.T) @ K)
    return bool(np.all(np.isfinite(ev)) and np.max(ev.real) < 0.0)


def _finish(F, K, P, code):
    if code == _UNCERTIFIED:
        return _OK if _closed_loop_hurwitz(F, K, P) else _NOT_HURWITZ
    return code


def _run_nk(F, K, Q, P0, tol, max_newton, kind):
    try:
        P, code, it, res = _nk_core(F, K, Q, P0, tol, max_newton, kind)
    except _KERNEL_ERRORS:
        return None, _NUMERICAL, 0, np.inf
    return P, _finish(F, K, P, code), it, res


def _run_cold(F, K, Q, tol, max_newton, kind):
    """Direct solve (Hamiltonian sign function) + Newton-Kleinman polish."""
    try:
        P, code, _ = _sign_care(F, K, Q, 100)
        if code != _OK:
            return None, code, 0, np.inf
        P, code, it, res = _nk_core(F, K, Q, P, tol, max_newton, kind)
    except _KERNEL_ERRORS:
        return None, _NUMERICAL, 0, np.inf
    return P, _finish(F, K, P, code), it, res


def _sym_copy(P):
    return np.ascontiguousarray(0.5 * (P + P.T))


def _solve_prepared(F, K, Q, R, A, C, alpha, P0, tol, max_newton, kind=0, notes=None):
    """Driver on validated inputs: warm Newton-Kleinman -> direct solve -> scipy."""
    n = F.shape[0]
    notes = [] if notes is None else notes
    if P0 is not None:
        P, code, it, res = _run_nk(F, K, Q, P0, tol, max_newton, kind)
        if code == _OK:
            return RiccatiResult(P, True, Status.OK, "converged", it, float(res), "newton-kleinman")
        if code == _NOT_HURWITZ and it == 0:
            notes.append("warm start not stabilising")
        else:
            notes.append(f"Newton-Kleinman failed after {it} iterations ({_CODE_TEXT[code]})")
    P, code, it, res = _run_cold(F, K, Q, tol, max_newton, kind)
    if code == _OK:
        msg = "converged" if not notes else "; ".join(notes) + "; used the direct solve"
        return RiccatiResult(P, True, Status.OK, msg, it, float(res), "hamiltonian")
    notes.append(f"direct solve failed ({_CODE_TEXT[code]})")

    # Failure path: never return a wrong P.  Fall back to the warm start (or zeros).
    Pfail = np.zeros((n, n)) if P0 is None else _sym_copy(P0)
    res_fail = float(_residual(F, K, Q, Pfail)[0])
    pbh = pbh_test(A, C, alpha, _PBH_CLASSIFY_TOL)
    det, smin = pbh.detectable, pbh.margin_unstable
    if not det:
        msg = (
            "(C, A + alpha I) is not detectable: a mode with Re >= 0 is unobservable "
            f"(relative PBH margin {smin:.3g}); no stabilising solution exists"
        )
        return RiccatiResult(Pfail, False, Status.NOT_DETECTABLE, msg, 0, res_fail, "hamiltonian")
    try:
        Ps = scipy.linalg.solve_continuous_are(F.T, C.T, Q, R)
        if np.all(np.isfinite(Ps)):
            Ps = _sym_copy(Ps)
            res_s, res_r, _, PGP, FP = _residual(F, K, Q, Ps)
            res_s = float(res_s)
            hurwitz = _certify_hurwitz(Ps, PGP, FP) or _closed_loop_hurwitz(F, K, Ps)
            if hurwitz and (res_s <= tol or res_r <= _ROUND_TOL):
                msg = "; ".join(notes) + "; solved by scipy"
                return RiccatiResult(Ps, True, Status.OK, msg, 0, res_s, "scipy")
            notes.append(f"scipy result rejected (residual {res_s:.3g}, Hurwitz {hurwitz})")
        else:
            notes.append("scipy returned non-finite values")
    except (np.linalg.LinAlgError, ValueError) as exc:
        notes.append(f"scipy failed ({exc})")
    return RiccatiResult(Pfail, False, Status.NOT_CONVERGED, "; ".join(notes), 0, res_fail, "scipy")


def _invalid(n, P0, msg):
    P = np.zeros((n, n))
    if P0 is not None:
        try:
            P0a = np.asarray(P0, dtype=np.float64)
            if P0a.shape == (n, n) and np.all(np.isfinite(P0a)):
                P = _sym_copy(P0a)
        except (TypeError, ValueError):
            pass
    return RiccatiResult(P, False, Status.INVALID_INPUT, msg, 0, float("inf"), "newton-kleinman")


def _f64(x):
    return np.ascontiguousarray(x, dtype=np.float64)


def solve_filter_are(A, C, Q, R, alpha=0.0, P0=None, *, tol=1e-10, max_newton=8):
    """Stabilising solution of ``0 = F P + P F^T - P C^T R^-1 C P + Q``, ``F = A + alpha I``.

    Parameters
    ----------
    A : (n, n) system matrix (state-dependent coefficient of the SDRE model).
    C : (m, n) output matrix (a 1-D array is taken as one output row).
    Q : (n, n) symmetric positive definite (process-noise) weight.
    R : (m, m) symmetric positive definite (measurement-noise) weight.
    alpha : float >= 0, prescribed degree of stability.
    P0 : optional (n, n) warm start, e.g. the previous solution.  Newton-Kleinman is run
        from it; if it is not stabilising or Newton does not converge in ``max_newton``
        iterations the direct solve is used instead (``message`` says so).  A non-finite
        ``P0`` is ignored (cold solve, noted in ``message``).
    tol : relative-residual tolerance (see module doc), raised to ``TOL_FLOOR`` if below.
    max_newton : maximum Newton-Kleinman iterations (warm start and polishing).

    Returns
    -------
    RiccatiResult.  Never raises for numerical reasons and never returns NaN; invalid
    input gives ``status="invalid_input"``.
    """
    A = _f64(A)
    C = _f64(C)
    if C.ndim == 1:
        C = C.reshape(1, -1)
    Q = _f64(Q)
    R = _f64(np.atleast_2d(R))
    n = A.shape[0] if A.ndim == 2 else 0
    m = C.shape[0] if C.ndim == 2 else 0
    if P0 is not None:
        P0 = _f64(P0)
    err = None
    if A.ndim != 2 or A.shape != (n, n) or n == 0:
        err = f"A has shape {A.shape}, expected (n, n)"
    elif C.ndim != 2 or C.shape[1] != n or m == 0:
        err = f"C has shape {C.shape}, expected (m, {n})"
    elif Q.shape != (n, n):
        err = f"Q has shape {Q.shape}, expected ({n}, {n})"
    elif R.shape != (m, m):
        err = f"R has shape {R.shape}, expected ({m}, {m})"
    elif P0 is not None and P0.shape != (n, n):
        err = f"P0 has shape {P0.shape}, expected ({n}, {n})"
    elif not (float(alpha) >= 0.0 and math.isfinite(float(alpha))):
        err = f"alpha = {alpha} must be finite and >= 0"
    if err is not None:
        return _invalid(n, P0, err)
    Linv, rok = _chol_inv(R)
    if not rok:
        return _invalid(n, P0, "R is not symmetric positive definite (or not finite)")
    F, K, pcode = _prep(A, C, Q, Linv, float(alpha))
    if pcode != 0:
        why = "A, C or Q has non-finite entries" if pcode == 1 else "Q is not symmetric"
        return _invalid(n, P0, why)
    if not np.array_equal(Q, Q.T):
        Q = _sym_copy(Q)
    notes = []
    if P0 is not None and not np.all(np.isfinite(P0)):
        P0 = None
        notes.append("warm start has non-finite entries and was ignored")
    tol = max(float(tol), TOL_FLOOR)
    return _solve_prepared(F, K, Q, R, A, C, float(alpha), P0, tol, int(max_newton), notes=notes)


class RiccatiSolver:
    """Stateful warm-starting filter-ARE solver for one SDRE observer.

    ``Q`` (n x n), ``R`` (m x m) and ``alpha`` are fixed at construction (validated there,
    ``ValueError`` if invalid).  Each :meth:`solve` takes the current ``A`` and ``C`` and
    runs Newton-Kleinman from the last *good* ``P``; it falls back to the direct solve
    when that warm start is not stabilising or Newton does not converge (``method`` and
    ``message`` of the result say what happened).  The first call is a direct solve.  A
    failed solve leaves the stored warm start unchanged and returns it with ``ok=False``.

    ``extrapolate=True`` (opt-in) first tries the linear predictor ``2 P_k - P_{k-1}`` of
    the last two good solutions, used only if its ARE residual is smaller than that of
    ``P_k``; if Newton fails from it, the normal path from ``P_k`` follows.  On a smooth
    trajectory sampled finely this typically saves one of the two Newton iterations; on
    a random walk it gains nothing and costs two residual evaluations.
    """

    def __init__(self, n, m, Q, R, alpha, tol=1e-10, max_newton=8, *, extrapolate=False):
        self.n = int(n)
        self.m = int(m)
        Q = _f64(Q)
        R = _f64(np.atleast_2d(R))
        if Q.shape != (self.n, self.n) or R.shape != (self.m, self.m):
            raise InputError("Q/R", (Q.shape, R.shape), f"weights of shapes ({n},{n}) / ({m},{m})")
        if not np.all(np.isfinite(Q)) or np.max(np.abs(Q - Q.T)) > 1e-10 * max(
            1.0, np.max(np.abs(Q))
        ):
            raise InputError("Q", "non-finite or asymmetric", "a finite symmetric state weight")
        self.Q = _sym_copy(Q)
        self._Linv, rok = _chol_inv(R)
        if not rok:
            raise InputError("R", "not SPD", "a symmetric positive definite output weight")
        self.R = _sym_copy(R)
        self.alpha = float(alpha)
        if not (self.alpha >= 0.0 and math.isfinite(self.alpha)):
            raise InputError("alpha", alpha, "a finite decay shift >= 0 [1/s]")
        self.tol = max(float(tol), TOL_FLOOR)
        self.max_newton = int(max_newton)
        self.extrapolate = bool(extrapolate)
        self._P = None
        self._Pprev = None
        self.last = None  #: the last RiccatiResult

    @property
    def P(self):
        """Current warm start: the last good solution (None before the first one)."""
        return self._P

    def reset(self, P=None):
        """Forget the warm start, or replace it by ``P``."""
        self._P = None if P is None else _sym_copy(_f64(P))
        self._Pprev = None

    def _try_predictor(self, F, K):
        """Newton-Kleinman from 2 P_k - P_{k-1} if that is the better start, else None."""
        Ph = 2.0 * self._P - self._Pprev
        try:
            if _residual(F, K, self.Q, Ph)[0] >= _residual(F, K, self.Q, self._P)[0]:
                return None
        except _KERNEL_ERRORS:
            return None
        P, code, it, res = _run_nk(F, K, self.Q, Ph, self.tol, self.max_newton, 0)
        if code != _OK:
            return None
        return RiccatiResult(
            P, True, Status.OK, "converged (extrapolated warm start)", it, float(res), "newton-kleinman"
        )

    def solve(self, A, C) -> RiccatiResult:
        """Solve the filter ARE for the current ``A`` (n x n) and ``C`` (m x n)."""
        n, m = self.n, self.m
        A = _f64(A)
        C = _f64(C)
        if C.ndim == 1 and m == 1:
            C = C.reshape(1, -1)
        if A.shape != (n, n) or C.shape != (m, n):
            res = _invalid(n, self._P, f"A {A.shape} / C {C.shape}, expected ({n},{n}) / ({m},{n})")
        else:
            F, K, pcode = _prep(A, C, self.Q, self._Linv, self.alpha)
            if pcode != 0:
                res = _invalid(n, self._P, "A or C has non-finite entries")
            else:
                res = None
                if self.extrapolate and self._Pprev is not None:
                    res = self._try_predictor(F, K)
                if res is None:
                    res = _solve_prepared(
                        F, K, self.Q, self.R, A, C, self.alpha, self._P, self.tol, self.max_newton
                    )
        if res.ok:
            self._Pprev = self._P
            self._P = res.P.copy()
        else:
            self._Pprev = None
        self.last = res
        return res
