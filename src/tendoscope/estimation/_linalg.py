"""Small dense linear-algebra kernels (numba) for the observer's hot loop."""

from __future__ import annotations

import numpy as np
from numba import njit

# Pade (6, 6) coefficients of exp: c_k = (12 - k)! 6! / (12! k! (6 - k)!)
_PADE6 = np.array([1.0, 0.5, 5.0 / 44.0, 1.0 / 66.0, 1.0 / 792.0, 1.0 / 15840.0, 1.0 / 665280.0])


@njit(cache=True)
def expm(A):
    """Matrix exponential by scaling and squaring with a (6, 6) Pade approximant after
    scaling to ``||A||_1 <= 0.5`` (truncation error below 1e-16 relative)."""
    n = A.shape[0]
    nrm = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        nrm = max(nrm, s)
    sq = 0
    if nrm > 0.5:
        sq = int(np.ceil(np.log2(nrm / 0.5)))
    X = A / (2.0**sq)
    c = _PADE6
    I = np.eye(n)
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = X @ (c[1] * I + c[3] * X2 + c[5] * X4)
    V = c[0] * I + c[2] * X2 + c[4] * X4 + c[6] * X6
    E = np.linalg.solve(V - U, V + U)
    for _ in range(sq):
        E = np.ascontiguousarray(E) @ np.ascontiguousarray(E)
    return E


@njit(cache=True)
def affine_flow(A, b0, b1, h, x0):
    """Exact solution at ``s = h`` of ``x' = A x + b0 + (b1 - b0) s / h``, ``x(0) = x0``,
    from one exponential of ``h [[A, (b1-b0)/h, b0], [0, 0, 1], [0, 0, 0]]`` acting on
    ``[x0; 0; 1]`` (first-order-hold input)."""
    n = A.shape[0]
    Z = np.zeros((n + 2, n + 2))
    for i in range(n):
        for j in range(n):
            Z[i, j] = h * A[i, j]
        Z[i, n] = b1[i] - b0[i]
        Z[i, n + 1] = h * b0[i]
    Z[n, n + 1] = h
    E = expm(Z)
    x = np.empty(n)
    for i in range(n):
        acc = E[i, n + 1]
        for j in range(n):
            acc += E[i, j] * x0[j]
        x[i] = acc
    return x


@njit(cache=True)
def observer_flow(A, B, Cy, z, K, u0, u1, y0, y1, h, x0):
    """One frozen-coefficient observer step (see :mod:`tendoscope.estimation.sdre`):
    ``x' = (A - K Cy) x + B u(s) + K (y(s) - z)`` with ``u``, ``y`` linear from ``(u0, y0)``
    to ``(u1, y1)`` over ``[0, h]``; exact, by :func:`affine_flow`."""
    n = A.shape[0]
    m = Cy.shape[0]
    Acl = A.copy()
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(m):
                acc += K[i, k] * Cy[k, j]
            Acl[i, j] -= acc
    b0 = B @ u0
    b1 = B @ u1
    for i in range(n):
        for k in range(m):
            b0[i] += K[i, k] * (y0[k] - z[k])
            b1[i] += K[i, k] * (y1[k] - z[k])
    return affine_flow(Acl, b0, b1, h, x0)


@njit(cache=True)
def _squarings(J, h):
    """``(s, tau)`` of the scaling and squaring in :func:`discretise`: the fewest halvings
    ``s`` with ``||tau J||_1 <= 1/2`` at ``tau = h / 2^s``."""
    N = J.shape[0]
    nrm = 0.0
    for j in range(N):
        acc = 0.0
        for i in range(N):
            acc += abs(J[i, j])
        nrm = max(nrm, acc)
    nrm *= h
    s = 0
    if nrm > 0.5:
        s = int(np.ceil(np.log2(nrm / 0.5)))
    return s, h / (2.0**s)


@njit(cache=True)
def discretise(J, Qc, B, h):
    """Zero- and first-order-hold discretisation of ``x' = J x + b(s) + noise`` (spectral
    density ``Qc``) over ``[0, h]``, stable for stiff damped ``J`` at any ``h``:
    ``(Phi, Qd, G0, G1)`` with ``Phi = e^{h J}``, ``Qd = int_0^h e^{J s} Qc e^{J^T s} ds``,
    ``G0 = int_0^h e^{J (h - s)} ds B`` (``= h phi1(h J) B``) and
    ``G1 = int_0^h e^{J (h - s)} (s / h) ds B`` (``= h phi2(h J) B``), so that
    ``x(h) = Phi x(0) + G0 b0 + G1 (b1 - b0)`` for ``b`` linear from ``B b0`` to ``B b1``.

    Scaling and squaring of the Van Loan block: one exponential of
    ``tau [[J, Qc, B, 0], [0, -J^T, 0, 0], [0, 0, 0, I/tau], [0, 0, 0, 0]]`` at
    ``tau = h / 2^s`` with ``||tau J||_1 <= 1/2`` (where ``e^{-tau J^T}`` is harmless),
    then ``s`` doublings ``Qd <- Qd + Phi Qd Phi^T``, ``G0 <- G0 + Phi G0``,
    ``R <- R + Phi R + tau G0`` (``R = int_0^tau e^{J (tau - s)} s ds B``),
    ``Phi <- Phi^2``, ``tau <- 2 tau``: every term is a decaying exponential, unlike the
    single exponential of the whole interval, whose ``e^{-h J^T}`` block grows as
    ``e^{h |lambda|}`` and loses all precision beyond ``h |lambda|`` of about 35."""
    N = J.shape[0]
    m = B.shape[1]
    s, tau = _squarings(J, h)
    M = 2 * N + 2 * m
    Z = np.zeros((M, M))
    for i in range(N):
        for j in range(N):
            Z[i, j] = tau * J[i, j]
            Z[i, N + j] = tau * Qc[i, j]
            Z[N + i, N + j] = -tau * J[j, i]
        for j in range(m):
            Z[i, 2 * N + j] = tau * B[i, j]
    for j in range(m):
        Z[2 * N + j, 2 * N + m + j] = 1.0
    E = expm(Z)
    Phi = np.ascontiguousarray(E[:N, :N])
    Qd = np.ascontiguousarray(E[:N, N:2 * N]) @ Phi.T
    G0 = np.ascontiguousarray(E[:N, 2 * N:2 * N + m])
    R = tau * np.ascontiguousarray(E[:N, 2 * N + m:])
    for _ in range(s):
        Qd = Qd + Phi @ Qd @ Phi.T
        R = R + Phi @ R + tau * G0
        G0 = G0 + Phi @ G0
        Phi = Phi @ Phi
        tau *= 2.0
    Qd = 0.5 * (Qd + Qd.T)
    return Phi, Qd, G0, R / h


@njit(cache=True)
def discretise_flow(J, Qc, d, h):
    """:func:`discretise` with ``B = I`` for the first-order-hold part only along one
    direction ``d`` (N,): ``(Phi, Qd, G0, g1)`` with ``G0 = h phi1(h J)`` (N, N) and
    ``g1 = h phi2(h J) d`` (N,) (the UKF's shared step). The same scaling and squaring on
    a block of size ``3 N + 1``
    (``[[tau J, tau Qc, tau I, 0], [0, -tau J^T, 0, 0], [0, 0, 0, d / |d|], [0, 0, 0, 0]]``)
    instead of ``4 N`` for ``B = I``: about half the work."""
    N = J.shape[0]
    s, tau = _squarings(J, h)
    dn = 0.0
    for i in range(N):
        dn = max(dn, abs(d[i]))
    ds = 1.0 if dn == 0.0 else 1.0 / dn
    dh = ds * d
    M = 3 * N + 1
    Z = np.zeros((M, M))
    for i in range(N):
        for j in range(N):
            Z[i, j] = tau * J[i, j]
            Z[i, N + j] = tau * Qc[i, j]
            Z[N + i, N + j] = -tau * J[j, i]
        Z[i, 2 * N + i] = tau
        Z[2 * N + i, 3 * N] = dh[i]
    E = expm(Z)
    Phi = np.ascontiguousarray(E[:N, :N])
    Qd = np.ascontiguousarray(E[:N, N:2 * N]) @ Phi.T
    G0 = np.ascontiguousarray(E[:N, 2 * N:3 * N])
    r = tau * np.ascontiguousarray(E[:N, 3 * N])
    for _ in range(s):
        Qd = Qd + Phi @ Qd @ Phi.T
        r = r + Phi @ r + tau * (G0 @ dh)
        G0 = G0 + Phi @ G0
        Phi = Phi @ Phi
        tau *= 2.0
    Qd = 0.5 * (Qd + Qd.T)
    return Phi, Qd, G0, r / (h * ds)
