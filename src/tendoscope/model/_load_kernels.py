"""Compiled stiffness of the external loads (numba). Private: use
:meth:`tendoscope.model.system.System.load_jacobian`.

The generalised external force is ``Q(q) = sum_k J_k(q)^T F_k(q)`` over the nodes ``k``
(gravity on every node with the quadrature weight, point wrenches on their nodes), with
``J_k`` the body Jacobian and ``F_k`` the body-frame wrench ``[m; f]``: ``R_k^T`` times a
spatial-frame wrench, or a wrench fixed in the local frame. Its derivative is exact for the
discrete model::

    dQ/dq_i = sum_k (dJ_k/dq_i)^T F_k + J_k^T dF_k/dq_i,
    dF_k/dq_i = -[omega_ki]x R_k^T x   (spatial part only; omega_ki = J_k[0:3, i])

``dJ_k/dq_i`` is the ``Jdot`` recursion of :func:`tendoscope.model._kernels.kinematics`
along ``qdot = e_i``: ``Jd_k = A_k (Jd_{k-1} + Sd_k - ad(S_k e_i) (J_{k-1} + S_k))`` with
``A_k = Ad^-1(exp Omega_k)`` and ``S_k = T(Omega_k) Z_k``. Its contraction with the wrenches is
taken in **reverse (adjoint) mode**: with the internal wrenches ``mu_k = A_k^T (F_k +
mu_{k+1})`` (``mu_N = 0``, one backward sweep, tip to base),

    sum_k F_k^T dJ_k/dq_i = sum_k mu_k^T (dS_k/dq_i - ad(S_k e_i) (J_{k-1} + S_k)),

and every ``mu_k^T (...)`` term is a bracket ``kap^T ad(a) b = (ad(a)^T kap) . b``, so each node
costs a few (n, 6) x (6, n) products, for all ``i`` at once. Before, the forward recursion ran
``n + 1`` times (once per coordinate; 7 DoF, 10 nodes: about 110 us of a 600 us EKF update).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tendoscope.model._kernels import _ZC, kinematics
from tendoscope.model.lie import FM, ad_apply, ad_vec, expmap, tangent_coeffs


@njit(cache=True, fastmath=FM)
def load_stiffness(q, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav,
                   pl_idx, pl_wrench, pl_spatial, Fb, Fs, out):
    """``out = d(Be(q) u_e)/dq`` (n, n) [generalised force per unit of q].

    ``u_e`` (n_e,): gravity's scale first (if ``has_grav``), then one per point load;
    ``Fb``, ``Fs`` (N, 6) work arrays (the body-frame wrench per node and its part that
    turns with the cross-section); ``R, r, J, Jd`` the kinematics work arrays (overwritten).
    """
    n = q.shape[0]
    N = W.shape[0]
    e = np.zeros(n)
    kinematics(q, e, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, True, False)
    Fb[:, :] = 0.0
    c = 0
    if has_grav:
        s = u_e[0]
        c = 1
        if s != 0.0:
            for k in range(N):
                wm = s * W[k] * Ms[k, 3]
                if wm == 0.0:
                    continue
                for i in range(3):
                    Fb[k, 3 + i] += wm * (R[k, 0, i] * grav[0] + R[k, 1, i] * grav[1] + R[k, 2, i] * grav[2])
    Fs[:, :] = Fb[:, :]   # gravity is spatial: all of it turns
    for p in range(pl_idx.shape[0]):
        s = u_e[c + p]
        if s == 0.0:
            continue
        k = pl_idx[p]
        if pl_spatial[p]:
            for i in range(3):
                m_ = s * (R[k, 0, i] * pl_wrench[p, 0] + R[k, 1, i] * pl_wrench[p, 1] + R[k, 2, i] * pl_wrench[p, 2])
                f_ = s * (R[k, 0, i] * pl_wrench[p, 3] + R[k, 1, i] * pl_wrench[p, 4] + R[k, 2, i] * pl_wrench[p, 5])
                Fb[k, i] += m_
                Fb[k, 3 + i] += f_
                Fs[k, i] += m_
                Fs[k, 3 + i] += f_
        else:
            for i in range(6):
                Fb[k, i] += s * pl_wrench[p, i]
    out[:, :] = 0.0
    # J^T dF/dq_i with dF = -omega_i x Fs (moment and force rows)
    dF = np.empty(6)
    for k in range(N):
        a0 = Fs[k, 0]
        a1 = Fs[k, 1]
        a2 = Fs[k, 2]
        b0 = Fs[k, 3]
        b1 = Fs[k, 4]
        b2 = Fs[k, 5]
        if a0 == 0.0 and a1 == 0.0 and a2 == 0.0 and b0 == 0.0 and b1 == 0.0 and b2 == 0.0:
            continue
        for i in range(n):
            w0 = J[k, 0, i]
            w1 = J[k, 1, i]
            w2 = J[k, 2, i]
            dF[0] = -(w1 * a2 - w2 * a1)
            dF[1] = -(w2 * a0 - w0 * a2)
            dF[2] = -(w0 * a1 - w1 * a0)
            dF[3] = -(w1 * b2 - w2 * b1)
            dF[4] = -(w2 * b0 - w0 * b2)
            dF[5] = -(w0 * b1 - w1 * b0)
            for j in range(n):
                acc = 0.0
                for m in range(6):
                    acc += J[k, m, j] * dF[m]
                out[j, i] += acc
    # (dJ/dq_i)^T F in reverse mode (module docstring): one backward sweep
    _adjoint_sweep(q, H, Phi1, Phi2, xs1, xs2, J, Fb, out)


@njit(cache=True, fastmath=FM)
def _adjoint_sweep(q, H, Phi1, Phi2, xs1, xs2, J, Fb, out):
    """``out[j, i] += sum_k Fb_k . (dJ_k/dq_i)[:, j]`` from the body Jacobians ``J`` (N, 6, n)
    of :func:`tendoscope.model._kernels.kinematics` at ``q`` and the body wrenches ``Fb``
    (N, 6). The local quantities of each interval (``Omega``, ``Z = dOmega/dq``, ``T(Omega)``)
    are recomputed as the forward kinematics computes them."""
    n = q.shape[0]
    N = H.shape[0] + 1
    xi1 = np.empty(6)
    xi2 = np.empty(6)
    tmp = np.empty(6)
    Om = np.empty(6)
    Rs = np.empty((3, 3))
    rs = np.empty(3)
    f = np.empty(4)
    g = np.empty(4)
    A = np.empty((5, 6, n))
    T1 = np.empty((6, n))
    T2 = np.empty((6, n))
    Z = np.empty((6, n))
    S = np.empty((6, n))
    Jt = np.empty((6, n))
    Y = np.empty((6, n))
    lam = np.empty(6)
    mu = np.zeros(6)
    kap = np.empty((5, 6))
    nu = np.empty(6)
    chi = np.empty(6)
    a = np.empty(n)
    b = np.empty(n)
    for k in range(N - 1, 0, -1):
        nz = False
        for m in range(6):
            lam[m] = Fb[k, m] + mu[m]
            if lam[m] != 0.0:
                nz = True
        if not nz:
            continue   # nothing loads this node or any beyond it: mu_k = 0
        h = H[k - 1]
        P1 = Phi1[k - 1]
        P2 = Phi2[k - 1]
        for i in range(6):
            c1 = xs1[k - 1, i]
            c2 = xs2[k - 1, i]
            for j in range(n):
                c1 += P1[i, j] * q[j]
                c2 += P2[i, j] * q[j]
            xi1[i] = c1
            xi2[i] = c2
        ad_vec(xi1, xi2, tmp)
        ch2 = _ZC * h * h
        for i in range(6):
            Om[i] = 0.5 * h * (xi1[i] + xi2[i]) + ch2 * tmp[i]
        theta = expmap(Om, Rs, rs)
        ad_apply(xi1, P2, T1)
        ad_apply(xi2, P1, T2)
        for i in range(6):
            for j in range(n):
                Z[i, j] = 0.5 * h * (P1[i, j] + P2[i, j]) + ch2 * (T1[i, j] - T2[i, j])
        tangent_coeffs(theta, f, g)
        A[0] = Z
        for m in range(1, 5):
            ad_apply(Om, A[m - 1], A[m])
        for i in range(6):
            for j in range(n):
                S[i, j] = A[0, i, j] + f[0] * A[1, i, j] + f[1] * A[2, i, j] \
                    + f[2] * A[3, i, j] + f[3] * A[4, i, j]
                Jt[i, j] = J[k - 1, i, j] + S[i, j]
        # mu_k = Ad^-T (F_k + mu_{k+1}): [Rs m + rs x (Rs f); Rs f]
        for i in range(3):
            mu[3 + i] = Rs[i, 0] * lam[3] + Rs[i, 1] * lam[4] + Rs[i, 2] * lam[5]
            mu[i] = Rs[i, 0] * lam[0] + Rs[i, 1] * lam[1] + Rs[i, 2] * lam[2]
        mu[0] += rs[1] * mu[5] - rs[2] * mu[4]
        mu[1] += rs[2] * mu[3] - rs[0] * mu[5]
        mu[2] += rs[0] * mu[4] - rs[1] * mu[3]
        # kap_r = (ad(Om)^T)^r mu
        for m in range(6):
            kap[0, m] = mu[m]
        for r_ in range(1, 5):
            _adT_vec(Om, kap[r_ - 1], kap[r_])
        # the coefficients of T: sum_m g_m wdot_i A_{m+1}, wdot_i = w . (Z e_i)[0:3]  (rank one)
        for j in range(n):
            acc = 0.0
            for m in range(6):
                acc += (g[0] * A[1, m, j] + g[1] * A[2, m, j] + g[2] * A[3, m, j]
                        + g[3] * A[4, m, j]) * mu[m]
            a[j] = acc
            b[j] = Om[0] * Z[0, j] + Om[1] * Z[1, j] + Om[2] * Z[2, j]   # theta dtheta/dq_j
        for j in range(n):
            for i in range(n):
                out[j, i] += a[j] * b[i]
        # d/dq_i of the powers ad(Om)^m Z: sum_p A_p^T coad(chi_p, Z),
        # chi_p = sum_{m > p} f_{m-1} kap_{m-1-p}
        for p in range(4):
            for m in range(6):
                acc = 0.0
                for r_ in range(4 - p):
                    acc += f[p + r_] * kap[r_, m]
                chi[m] = acc
            _coad_cols(chi, Z, Y)
            _add_AtB(A[p], Y, 1.0, out)
        # T dZ/dq_i, dZ/dq_i = c h^2 (ad(P1 e_i) P2 - ad(P2 e_i) P1); nu = T^T mu
        for m in range(6):
            nu[m] = mu[m] + f[0] * kap[1, m] + f[1] * kap[2, m] + f[2] * kap[3, m] + f[3] * kap[4, m]
        _coad_cols(nu, P1, Y)
        _add_AtB(P2, Y, ch2, out)
        _coad_cols(nu, P2, Y)
        _add_AtB(P1, Y, -ch2, out)
        # the turning of the interval: -mu^T ad(S e_i) (J_{k-1} + S)
        _coad_cols(mu, S, Y)
        _add_AtB(Jt, Y, -1.0, out)


@njit(cache=True, fastmath=FM, inline="always")
def _adT_vec(x, y, out):
    """``out = ad_x^T y`` for 6-vectors (as :func:`tendoscope.model.lie.adT_apply`)."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, b0, b1, b2 = y[0], y[1], y[2], y[3], y[4], y[5]
    out[0] = -(w1 * a2 - w2 * a1) - (v1 * b2 - v2 * b1)
    out[1] = -(w2 * a0 - w0 * a2) - (v2 * b0 - v0 * b2)
    out[2] = -(w0 * a1 - w1 * a0) - (v0 * b1 - v1 * b0)
    out[3] = -(w1 * b2 - w2 * b1)
    out[4] = -(w2 * b0 - w0 * b2)
    out[5] = -(w0 * b1 - w1 * b0)


@njit(cache=True, fastmath=FM, inline="always")
def _coad_cols(kap, X, out):
    """``out[:, j] = ad(X[:, j])^T kap`` (6, n): the wrench ``kap`` (6,) paired with the
    bracket, ``kap . [a, b] = (ad(a)^T kap) . b`` (top ``k_m x w + k_f x v``, bottom
    ``k_f x w`` for ``a = (w, v)``, ``kap = (k_m, k_f)``)."""
    a0, a1, a2, b0, b1, b2 = kap[0], kap[1], kap[2], kap[3], kap[4], kap[5]
    for j in range(X.shape[1]):
        w0, w1, w2, v0, v1, v2 = X[0, j], X[1, j], X[2, j], X[3, j], X[4, j], X[5, j]
        out[0, j] = a1 * w2 - a2 * w1 + b1 * v2 - b2 * v1
        out[1, j] = a2 * w0 - a0 * w2 + b2 * v0 - b0 * v2
        out[2, j] = a0 * w1 - a1 * w0 + b0 * v1 - b1 * v0
        out[3, j] = b1 * w2 - b2 * w1
        out[4, j] = b2 * w0 - b0 * w2
        out[5, j] = b0 * w1 - b1 * w0


@njit(cache=True, fastmath=FM, inline="always")
def _add_AtB(A, B, c, out):
    """``out += c A^T B`` for ``A``, ``B`` (6, n)."""
    n = A.shape[1]
    for j in range(n):
        for i in range(n):
            acc = 0.0
            for m in range(6):
                acc += A[m, j] * B[m, i]
            out[j, i] += c * acc
