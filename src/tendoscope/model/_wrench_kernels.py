"""Compiled stiffness of node wrenches (numba), by one backward (adjoint) pass. Private: use
:meth:`tendoscope.model.gvs.GVSModel.tendon_force_jacobian` and
:meth:`tendoscope.model.system.System.static_jacobian`.

The generalised force of body-frame wrenches ``F_k(q)`` (6,) ``[moment; force]`` at the
nodes is ``Q(q) = sum_k J_k(q)^T F_k(q)``. With the recursion of
:func:`tendoscope.model._kernels.kinematics`, ``J_k = Ad_k^-1 (J_{k-1} + S_k)`` (``Ad_k`` of
the interval's ``exp(Omega_k)``, ``S_k = T(Omega_k) Z_k``, ``Z_k = dOmega_k/dq``), it is
the backward sum::

    Lam = F_{N-1};  for k = N-1 .. 1:  Y_k = Ad_k^-T Lam,  Q += S_k^T Y_k,  Lam = F_{k-1} + Y_k

and its exact derivative (the discrete model's, to rounding) follows the same pass. With
``d Ad_k^-1 = -Ad_k^-1 ad(S_k e_i)`` (the kinematics' tangent operator is the left one) and
``ad_x^T y = A(y) x``, ``A([a; b]) = [[a^, b^], [b^, 0]]``::

    dY_k = Ad_k^-T dLam - A(Y_k) S_k                                   (6, n)
    dQ  += S_k^T dY_k + Z_k^T M_k Z_k + c h^2 (P2^T A(mu) P1 - P1^T A(mu) P2)

where ``mu = T(Omega)^T Y_k``, ``M_k = d(T(Omega)^T Y_k)/dOmega`` (6, 6: from
``T = I + sum_m f_m ad^m``, ``df_m = g_m omega . d omega``), ``P1``, ``P2`` the basis at
the two Magnus points and ``c = sqrt(3)/12`` (``dZ/dq_i = c h^2 (ad(P1 e_i) P2 - ad(P2 e_i)
P1)``). ``dF_k = dF_k/dq`` (6, n) comes with the wrenches (gravity and spatial loads:
``-omega x F``; disk tendons: :func:`tendoscope.model.disks.disk_wrench_jacobian`).

:func:`load_stiffness` is the external loads' ``d(Be(q) u_e)/dq`` by the same pass (the
filters' linearisation, ``System.load_jacobian``, and the statics' ``System.static_jacobian``
share it).

Cost: ``O(N n n_s)`` with ``n_s`` the coordinates active in an interval (a per-section basis
touches a few), against ``O(N n^2)`` per coordinate for the ``Jdot`` recursion along every
``e_i`` or for central differences.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tendoscope.model._kernels import _ZC, kinematics, magnus_twist, magnus_z_col
from tendoscope.model.lie import FM, ad_vec, adT_apply, tangent_coeffs


@njit(cache=True, fastmath=FM)
def _coad(y, A):
    """``A`` (6, 6) with ``ad_x^T y = A x``: ``[[a^, b^], [b^, 0]]`` for ``y = [a; b]``."""
    A[:, :] = 0.0
    for blk in range(3):
        if blk == 0:
            v0, v1, v2, r0, c0 = y[0], y[1], y[2], 0, 0
        elif blk == 1:
            v0, v1, v2, r0, c0 = y[3], y[4], y[5], 0, 3
        else:
            v0, v1, v2, r0, c0 = y[3], y[4], y[5], 3, 0
        A[r0 + 0, c0 + 1] = -v2
        A[r0 + 0, c0 + 2] = v1
        A[r0 + 1, c0 + 0] = v2
        A[r0 + 1, c0 + 2] = -v0
        A[r0 + 2, c0 + 0] = -v1
        A[r0 + 2, c0 + 1] = v0


@njit(cache=True, fastmath=FM)
def _adT_vec(x, y, out):
    """``out = ad_x^T y`` for 6-vectors (``out`` must not alias ``y``)."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, b0, b1, b2 = y[0], y[1], y[2], y[3], y[4], y[5]
    out[0] = -(w1 * a2 - w2 * a1) - (v1 * b2 - v2 * b1)
    out[1] = -(w2 * a0 - w0 * a2) - (v2 * b0 - v0 * b2)
    out[2] = -(w0 * a1 - w1 * a0) - (v0 * b1 - v1 * b0)
    out[3] = -(w1 * b2 - w2 * b1)
    out[4] = -(w2 * b0 - w0 * b2)
    out[5] = -(w0 * b1 - w1 * b0)


@njit(cache=True, fastmath=FM)
def wrench_stiffness(q, H, Phi1, Phi2, xs1, xs2, F, dF, out):
    """``out += d(sum_k J_k^T F_k)/dq`` (n, n) for node wrenches ``F`` (N, 6) [N*m; N]
    (body frame) and their derivatives ``dF`` (N, 6, n) (module docstring). ``dF`` is used
    as work space (overwritten)."""
    n = q.shape[0]
    N = H.shape[0] + 1
    ni = N - 1
    # ---- forward: the Magnus twist of every interval, its dOmega/dq and T(Omega) dOmega/dq
    Oms = np.empty((ni, 6))
    Zs = np.zeros((ni, 6, n))
    Ss = np.zeros((ni, 6, n))
    Rss = np.empty((ni, 3, 3))
    rss = np.empty((ni, 3))
    fs = np.empty((ni, 4))
    gs = np.empty((ni, 4))
    act = np.zeros((ni, n), dtype=np.int64)     # active coordinates per interval
    nact = np.zeros(ni, dtype=np.int64)
    xi1 = np.empty(6)
    xi2 = np.empty(6)
    tmp = np.empty(6)
    t2 = np.empty(6)
    A = np.empty((5, 6))
    for k in range(ni):
        h = H[k]
        P1 = Phi1[k]
        P2 = Phi2[k]
        c = 0
        for j in range(n):
            nz = False
            for i in range(6):
                if P1[i, j] != 0.0 or P2[i, j] != 0.0:
                    nz = True
                    break
            if nz:
                act[k, c] = j
                c += 1
        nact[k] = c
        Om = Oms[k]
        theta = magnus_twist(q, h, P1, P2, xs1[k], xs2[k], xi1, xi2, Om, Rss[k], rss[k], tmp)
        tangent_coeffs(theta, fs[k], gs[k])
        f = fs[k]
        # Z = dOmega/dq (magnus_z_col); S = T(Omega) Z, T = I + sum f_m ad(Omega)^m
        for cc in range(c):
            j = act[k, cc]
            magnus_z_col(xi1, xi2, P1, P2, j, 0.5 * h, _ZC * h * h, A[0], tmp, t2)
            for m in range(1, 5):
                ad_vec(Om, A[m - 1], A[m])
            for i in range(6):
                Zs[k, i, j] = A[0, i]
                Ss[k, i, j] = A[0, i] + f[0] * A[1, i] + f[1] * A[2, i] + f[2] * A[3, i] + f[3] * A[4, i]
    # ---- backward
    Lam = np.empty(6)
    Y = np.empty(6)
    mu = np.empty(6)
    yp = np.empty((5, 6))
    Ap = np.empty((4, 6, 6))
    Bm = np.empty((6, 6))
    Mm = np.empty((6, 6))
    T6 = np.empty((6, 6))
    Ac = np.empty((6, 6))
    MZ = np.empty((6, n))
    U1 = np.empty((6, n))
    U2 = np.empty((6, n))
    dY = np.empty((6, n))
    cg = np.empty(6)
    for i in range(6):
        Lam[i] = F[N - 1, i]
    dLam = dF[N - 1]
    for k in range(ni - 1, -1, -1):
        Rs = Rss[k]
        rs = rss[k]
        # Y = Ad^-T Lam = [R m + r x (R f); R f]
        for i in range(3):
            Y[3 + i] = Rs[i, 0] * Lam[3] + Rs[i, 1] * Lam[4] + Rs[i, 2] * Lam[5]
            Y[i] = Rs[i, 0] * Lam[0] + Rs[i, 1] * Lam[1] + Rs[i, 2] * Lam[2]
        Y[0] += rs[1] * Y[5] - rs[2] * Y[4]
        Y[1] += rs[2] * Y[3] - rs[0] * Y[5]
        Y[2] += rs[0] * Y[4] - rs[1] * Y[3]
        # dY = Ad^-T dLam - A(Y) S
        _coad(Y, Ac)
        S = Ss[k]
        Z = Zs[k]
        for j in range(n):
            m0 = Rs[0, 0] * dLam[0, j] + Rs[0, 1] * dLam[1, j] + Rs[0, 2] * dLam[2, j]
            m1 = Rs[1, 0] * dLam[0, j] + Rs[1, 1] * dLam[1, j] + Rs[1, 2] * dLam[2, j]
            m2 = Rs[2, 0] * dLam[0, j] + Rs[2, 1] * dLam[1, j] + Rs[2, 2] * dLam[2, j]
            f0 = Rs[0, 0] * dLam[3, j] + Rs[0, 1] * dLam[4, j] + Rs[0, 2] * dLam[5, j]
            f1 = Rs[1, 0] * dLam[3, j] + Rs[1, 1] * dLam[4, j] + Rs[1, 2] * dLam[5, j]
            f2 = Rs[2, 0] * dLam[3, j] + Rs[2, 1] * dLam[4, j] + Rs[2, 2] * dLam[5, j]
            dY[0, j] = m0 + rs[1] * f2 - rs[2] * f1
            dY[1, j] = m1 + rs[2] * f0 - rs[0] * f2
            dY[2, j] = m2 + rs[0] * f1 - rs[1] * f0
            dY[3, j] = f0
            dY[4, j] = f1
            dY[5, j] = f2
        c = nact[k]
        for cc in range(c):
            j = act[k, cc]
            for i in range(6):
                acc = 0.0
                for m in range(6):
                    acc += Ac[i, m] * S[m, j]
                dY[i, j] -= acc
        # dQ += S^T dY (rows: the active coordinates)
        for cc in range(c):
            b = act[k, cc]
            for j in range(n):
                acc = 0.0
                for i in range(6):
                    acc += S[i, b] * dY[i, j]
                out[b, j] += acc
        if c > 0:
            # y_p = (ad^T)^p Y, mu = T^T Y, M = d(T^T Y)/dOmega
            Om = Oms[k]
            f = fs[k]
            g = gs[k]
            for i in range(6):
                yp[0, i] = Y[i]
            for p in range(1, 5):
                _adT_vec(Om, yp[p - 1], yp[p])
            for i in range(6):
                mu[i] = yp[0, i] + f[0] * yp[1, i] + f[1] * yp[2, i] + f[2] * yp[3, i] + f[3] * yp[4, i]
                cg[i] = g[0] * yp[1, i] + g[1] * yp[2, i] + g[2] * yp[3, i] + g[3] * yp[4, i]
            for p in range(4):
                _coad(yp[p], Ap[p])
            # Horner: M2 = B0 + adT (B1 + adT (B2 + adT B3)), B_j = sum_p f_{p+j+1} A_p
            for jj in range(3, -1, -1):
                for i in range(6):
                    for m in range(6):
                        acc = 0.0
                        for p in range(4 - jj):
                            acc += f[p + jj] * Ap[p, i, m]
                        Bm[i, m] = acc
                if jj == 3:
                    for i in range(6):
                        for m in range(6):
                            Mm[i, m] = Bm[i, m]
                else:
                    adT_apply(Om, Mm, T6)
                    for i in range(6):
                        for m in range(6):
                            Mm[i, m] = Bm[i, m] + T6[i, m]
            for i in range(6):
                for m in range(3):
                    Mm[i, m] += cg[i] * Om[m]
            _coad(mu, Ac)
            P1 = Phi1[k]
            P2 = Phi2[k]
            ch2 = _ZC * H[k] * H[k]
            for cc in range(c):
                j = act[k, cc]
                for i in range(6):
                    a = 0.0
                    u1 = 0.0
                    u2 = 0.0
                    for m in range(6):
                        a += Mm[i, m] * Z[m, j]
                        u1 += Ac[i, m] * P1[m, j]
                        u2 += Ac[i, m] * P2[m, j]
                    MZ[i, j] = a
                    U1[i, j] = u1
                    U2[i, j] = u2
            for cb in range(c):
                b = act[k, cb]
                for ci in range(c):
                    j = act[k, ci]
                    acc = 0.0
                    for i in range(6):
                        acc += Z[i, b] * MZ[i, j] + ch2 * (P2[i, b] * U1[i, j] - P1[i, b] * U2[i, j])
                    out[b, j] += acc
        # Lam = F_{k} + Y, dLam = dF_k + dY (node k is the start of interval k)
        for i in range(6):
            Lam[i] = F[k, i] + Y[i]
        dLam = dF[k]
        for i in range(6):
            for j in range(n):
                dLam[i, j] += dY[i, j]


@njit(cache=True, fastmath=FM)
def load_wrenches(u_e, has_grav, R, J, W, Ms, grav, pl_idx, pl_wrench, pl_spatial, F, dF):
    """Add the external loads' body wrenches to ``F`` (N, 6) and their derivatives to ``dF``
    (N, 6, n): gravity ``[0; u_e[0] W Ms_A R^T g]`` per node, then the point wrenches scaled by
    ``u_e`` (spatial ones ``R^T [m; f]``, turning with the section: ``dF = -omega x F``;
    local-frame ones constant), from the node rotations ``R`` and body Jacobians ``J``."""
    N = W.shape[0]
    n = J.shape[2]
    c = 0
    Fs = np.zeros(6)
    for k in range(N):
        for i in range(6):
            Fs[i] = 0.0
        if has_grav and u_e[0] != 0.0:
            wm = u_e[0] * W[k] * Ms[k, 3]
            if wm != 0.0:
                for i in range(3):
                    Fs[3 + i] += wm * (R[k, 0, i] * grav[0] + R[k, 1, i] * grav[1] + R[k, 2, i] * grav[2])
        c = 1 if has_grav else 0
        for p in range(pl_idx.shape[0]):
            s = u_e[c + p]
            if pl_idx[p] != k or s == 0.0:
                continue
            if pl_spatial[p]:
                for i in range(3):
                    Fs[i] += s * (R[k, 0, i] * pl_wrench[p, 0] + R[k, 1, i] * pl_wrench[p, 1] + R[k, 2, i] * pl_wrench[p, 2])
                    Fs[3 + i] += s * (R[k, 0, i] * pl_wrench[p, 3] + R[k, 1, i] * pl_wrench[p, 4] + R[k, 2, i] * pl_wrench[p, 5])
            else:
                for i in range(6):
                    F[k, i] += s * pl_wrench[p, i]
        a0, a1, a2, b0, b1, b2 = Fs[0], Fs[1], Fs[2], Fs[3], Fs[4], Fs[5]
        if a0 == 0.0 and a1 == 0.0 and a2 == 0.0 and b0 == 0.0 and b1 == 0.0 and b2 == 0.0:
            continue
        for i in range(6):
            F[k, i] += Fs[i]
        for j in range(n):
            w0, w1, w2 = J[k, 0, j], J[k, 1, j], J[k, 2, j]
            dF[k, 0, j] -= w1 * a2 - w2 * a1
            dF[k, 1, j] -= w2 * a0 - w0 * a2
            dF[k, 2, j] -= w0 * a1 - w1 * a0
            dF[k, 3, j] -= w1 * b2 - w2 * b1
            dF[k, 4, j] -= w2 * b0 - w0 * b2
            dF[k, 5, j] -= w0 * b1 - w1 * b0


@njit(cache=True, fastmath=FM)
def load_stiffness(q, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav,
                   pl_idx, pl_wrench, pl_spatial, F, dF, out):
    """``out = d(Be(q) u_e)/dq`` (n, n) [generalised force per unit of q], exact for the
    discrete model: the kinematics at ``q``, the loads' node wrenches (:func:`load_wrenches`)
    and one backward pass (:func:`wrench_stiffness`). ``u_e`` (n_e,): gravity's scale first
    (if ``has_grav``), then one per point load; ``F`` (N, 6), ``dF`` (N, 6, n) work arrays;
    ``R, r, J, Jd`` the kinematics work arrays (overwritten; ``Jd`` is not written)."""
    kinematics(q, np.zeros(q.shape[0]), H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, True, False)
    F[:, :] = 0.0
    dF[:, :, :] = 0.0
    out[:, :] = 0.0
    load_wrenches(u_e, has_grav, R, J, W, Ms, grav, pl_idx, pl_wrench, pl_spatial, F, dF)
    wrench_stiffness(q, H, Phi1, Phi2, xs1, xs2, F, dF, out)
