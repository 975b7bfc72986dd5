"""Compiled (numba) kernels of the filter-Riccati solver :mod:`tendoscope.estimation.riccati`:
LU / Cholesky helpers, the Lyapunov solvers (Kronecker for small ``n``, matrix sign function
above), the residual and Hurwitz certificate, the Newton-Kleinman core and the sign-function
direct solve. Private: use :func:`~tendoscope.estimation.riccati.solve_filter_are` or
:class:`~tendoscope.estimation.riccati.RiccatiSolver`. All arrays float64, C-contiguous.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Largest state size for which the Newton-Kleinman Lyapunov step uses the Kronecker/LU
#: solver; above it the Lyapunov sign iteration is used (faster there, see benchmark).
#: Compile-time constant of the numba kernels (changing it at run time has no effect).
KRON_MAX_N = 6
#: A P whose residual is at the rounding level of its own evaluation (componentwise
#: relative residual <= _ROUND_TOL) is accepted even if ``residual > tol``.
_ROUND_TOL = 1e-14


# Status codes of the numba kernels.
_OK = 0
_NOT_HURWITZ = 1  # Lyapunov matrix (closed loop of the iterate) not Hurwitz
_NOT_CONVERGED = 2
_NUMERICAL = 3  # singular pivot / non-finite values
_RANK = 4  # sign-function subspace not of graph form
_UNCERTIFIED = 5  # converged, closed loop not certified Hurwitz by the Lyapunov test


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
