"""Numeric kernels of the GVS model (numba). Private: use :class:`tendoscope.model.gvs.GVSModel`.

Grid layout: ``N`` nodes ``X_0 = 0 < X_1 < ... < X_{N-1} = L`` (Gauss points, the end points
and any inserted load/disk points). Interval ``k`` (``1..N-1``) of length ``H[k-1]`` is
advanced by one 4th-order Zanna-collocation Magnus step using ``Phi`` and ``xi_star`` at
``X_{k-1} + (1/2 -+ sqrt(3)/6) H``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tendoscope.model.lie import (
    FM,
    ad_apply,
    ad_vec,
    adT_apply,
    expmap,
    tangent_coeffs,
)

_ZC = math.sqrt(3.0) / 12.0


@njit(cache=True, inline="always", fastmath=FM)
def _ad_col(x, Y, j, out):
    """``out = ad_x @ Y[:, j]``."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, b0, b1, b2 = Y[0, j], Y[1, j], Y[2, j], Y[3, j], Y[4, j], Y[5, j]
    out[0] = w1 * a2 - w2 * a1
    out[1] = w2 * a0 - w0 * a2
    out[2] = w0 * a1 - w1 * a0
    out[3] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
    out[4] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
    out[5] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0


@njit(cache=True, inline="always", fastmath=FM)
def _adinv_col(R, r, y, out, k, j):
    """``out[k, :, j] = Ad_g^-1 @ y`` with ``g = (R, r)``."""
    a0, a1, a2 = y[0], y[1], y[2]
    b0 = y[3] - (r[1] * a2 - r[2] * a1)
    b1 = y[4] - (r[2] * a0 - r[0] * a2)
    b2 = y[5] - (r[0] * a1 - r[1] * a0)
    for i in range(3):
        out[k, i, j] = R[0, i] * a0 + R[1, i] * a1 + R[2, i] * a2
        out[k, 3 + i, j] = R[0, i] * b0 + R[1, i] * b1 + R[2, i] * b2


@njit(cache=True, inline="always", fastmath=FM)
def _skew_add(X, w0, w1, w2, c):
    """``X += c w^`` for a 3x3 ``X``."""
    X[0, 1] -= c * w2
    X[0, 2] += c * w1
    X[1, 0] += c * w2
    X[1, 2] -= c * w0
    X[2, 0] -= c * w1
    X[2, 1] += c * w0


@njit(cache=True, inline="always", fastmath=FM)
def _cross_cols(w0, w1, w2, Y, out, add):
    """``out (+)= w^ Y`` for a 3x3 ``Y`` (column-wise cross products)."""
    for c in range(3):
        a0, a1, a2 = Y[0, c], Y[1, c], Y[2, c]
        x0 = w1 * a2 - w2 * a1
        x1 = w2 * a0 - w0 * a2
        x2 = w0 * a1 - w1 * a0
        if add:
            out[0, c] += x0
            out[1, c] += x1
            out[2, c] += x2
        else:
            out[0, c] = x0
            out[1, c] = x1
            out[2, c] = x2


@njit(cache=True, fastmath=FM)
def node_strain(P, xs, q, xi):
    """``xi = P q + xs`` (6,) at one node: ``P`` (6, n) basis values, ``xs`` (6,) rest strain."""
    n = q.shape[0]
    for i in range(6):
        a = xs[i]
        for j in range(n):
            a += P[i, j] * q[j]
        xi[i] = a


@njit(cache=True, inline="always", fastmath=FM)
def base_pose(R, r):
    """The clamped base: ``R[0] = I``, ``r[0] = 0``."""
    for i in range(3):
        for j in range(3):
            R[0, i, j] = 1.0 if i == j else 0.0
        r[0, i] = 0.0


@njit(cache=True, inline="always", fastmath=FM)
def strain_pair(P1, P2, x1s, x2s, v, o1, o2):
    """``o1 = P1 v + x1s``, ``o2 = P2 v + x2s`` (6,) in one pass: the strains at an interval's
    two collocation points, or with zero ``x1s``, ``x2s`` their rates along ``v``."""
    for i in range(6):
        a = x1s[i]
        b = x2s[i]
        for j in range(v.shape[0]):
            a += P1[i, j] * v[j]
            b += P2[i, j] * v[j]
        o1[i] = a
        o2[i] = b


@njit(cache=True, inline="always", fastmath=FM)
def magnus_twist(q, h, P1, P2, x1s, x2s, xi1, xi2, Om, Rs, rs, tmp):
    """One interval's Magnus twist (module docstring; length ``h``, basis ``P1``, ``P2`` (6, n)
    and rest strains ``x1s``, ``x2s`` (6,) at its two collocation points): the strains
    ``xi1``, ``xi2`` (6,), the twist ``Om = h/2 (xi1 + xi2) + c h^2 ad(xi1) xi2``
    (``c = sqrt(3)/12``) and its exponential ``(Rs, rs)``. Returns ``theta = |omega|``."""
    strain_pair(P1, P2, x1s, x2s, q, xi1, xi2)
    ad_vec(xi1, xi2, tmp)
    ch2 = _ZC * h * h
    hh = 0.5 * h
    for i in range(6):
        Om[i] = hh * (xi1[i] + xi2[i]) + ch2 * tmp[i]
    return expmap(Om, Rs, rs)


@njit(cache=True, inline="always", fastmath=FM)
def magnus_z_col(x1, x2, P1, P2, j, hh, ch2, out, t1, t2):
    """Column ``j`` of the Magnus twist's ``dOmega/dq = hh (P1 + P2) + ch2 (ad(x1) P2 -
    ad(x2) P1)`` into ``out`` (6,) at the strains ``x1, x2`` (``hh = h/2``, ``ch2 = c h^2``),
    or with ``hh = 0`` and the strains' rates, its time derivative; ``t1``, ``t2`` (6,) work."""
    _ad_col(x1, P2, j, t1)
    _ad_col(x2, P1, j, t2)
    for i in range(6):
        out[i] = hh * (P1[i, j] + P2[i, j]) + ch2 * (t1[i] - t2[i])


@njit(cache=True, inline="always", fastmath=FM)
def magnus_step(q, k, h, P1, P2, x1s, x2s, R, r, xi1, xi2, Om, Rs, rs, tmp):
    """Interval ``k`` (``1..N-1``) of the Magnus recursion: its twist (:func:`magnus_twist`:
    the strains ``xi1``, ``xi2``, ``Om`` and ``(Rs, rs) = exp(Om)``) and the node pose
    ``R[k], r[k] = g_(k-1) exp(Om)``. Returns ``theta = |omega|``."""
    theta = magnus_twist(q, h, P1, P2, x1s, x2s, xi1, xi2, Om, Rs, rs, tmp)
    for i in range(3):
        acc = r[k - 1, i]
        for m in range(3):
            acc += R[k - 1, i, m] * rs[m]
        r[k, i] = acc
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += R[k - 1, i, m] * Rs[m, j]
            R[k, i, j] = acc
    return theta


@njit(cache=True, fastmath=FM)
def kinematics(q, qd, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, want_J, want_Jd):
    """Recursive kinematics.

    Writes for every node: rotation ``R`` (N,3,3) and position ``r`` (N,3) of the
    cross-section frame in the spatial frame [m]; if ``want_J`` the body Jacobian
    ``J`` (N,6,n) (``eta = J qdot``, body-frame twist [rad/s, m/s]); if ``want_Jd`` its time
    derivative ``Jd = dJ/dt`` along ``qdot`` (full matrix, exact for the discrete model).

    The tangent operator ``T(Omega) = I + sum f_i ad^i`` and its time derivative are built
    once per interval as 3x3 blocks (``[[a, 0], [b, a]]``, by Horner's rule) and applied
    column by column, so each column of ``J``, ``Jd`` costs one fused pass.
    """
    n = q.shape[0]
    N = H.shape[0] + 1
    base_pose(R, r)
    if want_J:
        J[0, :, :] = 0.0
    if want_Jd:
        Jd[0, :, :] = 0.0
    xi1 = np.empty(6)
    xi2 = np.empty(6)
    z6 = np.zeros(6)
    tmp = np.empty(6)
    Om = np.empty(6)
    Rs = np.empty((3, 3))
    rs = np.empty(3)
    f = np.empty(4)
    g = np.empty(4)
    p1 = np.empty(6)
    p2 = np.empty(6)
    Omd = np.empty(6)
    t1 = np.empty(6)
    t2 = np.empty(6)
    t3 = np.empty(6)
    s0 = s1 = s2 = s3 = s4 = s5 = 0.0
    Na = np.empty((3, 3))
    Nb = np.empty((3, 3))
    Tw = np.empty((3, 3))
    Tv = np.empty((3, 3))
    Uw = np.empty((3, 3))
    Uv = np.empty((3, 3))
    for k in range(1, N):
        h = H[k - 1]
        P1 = Phi1[k - 1]
        P2 = Phi2[k - 1]
        theta = magnus_step(q, k, h, P1, P2, xs1[k - 1], xs2[k - 1], R, r, xi1, xi2, Om, Rs, rs, tmp)
        if not want_J:
            continue
        ch2 = _ZC * h * h
        hh = 0.5 * h
        w0, w1, w2, v0, v1, v2 = Om[0], Om[1], Om[2], Om[3], Om[4], Om[5]
        wdot = 0.0
        e0 = e1 = e2 = u0 = u1 = u2 = 0.0
        if want_Jd:
            # p1 = Phi1 qd, p2 = Phi2 qd, Omd = Z qd = dOmega/dt
            strain_pair(P1, P2, z6, z6, qd, p1, p2)
            ad_vec(xi1, p2, t1)
            ad_vec(xi2, p1, t2)
            for i in range(6):
                Omd[i] = hh * (p1[i] + p2[i]) + ch2 * (t1[i] - t2[i])
            wdot = w0 * Omd[0] + w1 * Omd[1] + w2 * Omd[2]
            e0, e1, e2, u0, u1, u2 = Omd[0], Omd[1], Omd[2], Omd[3], Omd[4], Omd[5]
        tangent_coeffs(theta, f, g)
        # Horner form T = I + ad H_1, H_m = f_m I + ad H_(m+1) (m = 3, 2, 1), H_4 = f_4 I, all of
        # block form [[a, 0], [b, a]] (3x3 a: Tw, b: Tv); Tdot (Uw, Uv) by the product rule with
        # d(ad_Om)/dt = ad_Omd and d f_m/dt = g_m wdot.
        f4 = f[3]
        fd4 = g[3] * wdot
        for i in range(3):
            for j in range(3):
                Tw[i, j] = f[2] if i == j else 0.0
                Tv[i, j] = 0.0
                Uw[i, j] = g[2] * wdot if i == j else 0.0
                Uv[i, j] = 0.0
        _skew_add(Tw, w0, w1, w2, f4)
        _skew_add(Tv, v0, v1, v2, f4)
        if want_Jd:
            _skew_add(Uw, e0, e1, e2, f4)
            _skew_add(Uw, w0, w1, w2, fd4)
            _skew_add(Uv, u0, u1, u2, f4)
            _skew_add(Uv, v0, v1, v2, fd4)
        for m in range(2, -1, -1):
            cm = 1.0 if m == 0 else f[m - 1]
            cdm = 0.0 if m == 0 else g[m - 1] * wdot
            if want_Jd:
                _cross_cols(e0, e1, e2, Tw, Na, False)
                _cross_cols(w0, w1, w2, Uw, Na, True)
                _cross_cols(u0, u1, u2, Tw, Nb, False)
                _cross_cols(e0, e1, e2, Tv, Nb, True)
                _cross_cols(v0, v1, v2, Uw, Nb, True)
                _cross_cols(w0, w1, w2, Uv, Nb, True)
                for i in range(3):
                    for j in range(3):
                        Uw[i, j] = Na[i, j] + (cdm if i == j else 0.0)
                        Uv[i, j] = Nb[i, j]
            _cross_cols(w0, w1, w2, Tw, Na, False)
            _cross_cols(v0, v1, v2, Tw, Nb, False)
            _cross_cols(w0, w1, w2, Tv, Nb, True)
            for i in range(3):
                for j in range(3):
                    Tw[i, j] = Na[i, j] + (cm if i == j else 0.0)
                    Tv[i, j] = Nb[i, j]
        if want_Jd:
            # Sq = S qd = T Omd
            s0 = Tw[0, 0] * e0 + Tw[0, 1] * e1 + Tw[0, 2] * e2
            s1 = Tw[1, 0] * e0 + Tw[1, 1] * e1 + Tw[1, 2] * e2
            s2 = Tw[2, 0] * e0 + Tw[2, 1] * e1 + Tw[2, 2] * e2
            s3 = Tv[0, 0] * e0 + Tv[0, 1] * e1 + Tv[0, 2] * e2 \
                + Tw[0, 0] * u0 + Tw[0, 1] * u1 + Tw[0, 2] * u2
            s4 = Tv[1, 0] * e0 + Tv[1, 1] * e1 + Tv[1, 2] * e2 \
                + Tw[1, 0] * u0 + Tw[1, 1] * u1 + Tw[1, 2] * u2
            s5 = Tv[2, 0] * e0 + Tv[2, 1] * e1 + Tv[2, 2] * e2 \
                + Tw[2, 0] * u0 + Tw[2, 1] * u1 + Tw[2, 2] * u2
        for j in range(n):
            magnus_z_col(xi1, xi2, P1, P2, j, hh, ch2, tmp, t1, t2)   # Z = dOmega/dq column
            # S = T Z; Jt = J_{k-1} + S; J_k = Ad^-1 Jt
            for i in range(3):
                sa = Tw[i, 0] * tmp[0] + Tw[i, 1] * tmp[1] + Tw[i, 2] * tmp[2]
                sb = Tv[i, 0] * tmp[0] + Tv[i, 1] * tmp[1] + Tv[i, 2] * tmp[2] \
                    + Tw[i, 0] * tmp[3] + Tw[i, 1] * tmp[4] + Tw[i, 2] * tmp[5]
                t1[i] = J[k - 1, i, j] + sa
                t1[3 + i] = J[k - 1, 3 + i, j] + sb
            _adinv_col(Rs, rs, t1, J, k, j)
            if not want_Jd:
                continue
            # Zd = ch2 (ad(p1) P2 - ad(p2) P1);  Sd = Tdot Z + T Zd
            _ad_col(p1, P2, j, t2)
            _ad_col(p2, P1, j, t3)
            for i in range(6):
                t2[i] = ch2 * (t2[i] - t3[i])
            # Jd_k = Ad^-1 (Jd_{k-1} + Sd - ad(Sq) Jt)
            a0, a1, a2, b0, b1, b2 = t1[0], t1[1], t1[2], t1[3], t1[4], t1[5]
            t3[0] = s1 * a2 - s2 * a1
            t3[1] = s2 * a0 - s0 * a2
            t3[2] = s0 * a1 - s1 * a0
            t3[3] = s4 * a2 - s5 * a1 + s1 * b2 - s2 * b1
            t3[4] = s5 * a0 - s3 * a2 + s2 * b0 - s0 * b2
            t3[5] = s3 * a1 - s4 * a0 + s0 * b1 - s1 * b0
            for i in range(3):
                da = Uw[i, 0] * tmp[0] + Uw[i, 1] * tmp[1] + Uw[i, 2] * tmp[2] \
                    + Tw[i, 0] * t2[0] + Tw[i, 1] * t2[1] + Tw[i, 2] * t2[2]
                db = Uv[i, 0] * tmp[0] + Uv[i, 1] * tmp[1] + Uv[i, 2] * tmp[2] \
                    + Uw[i, 0] * tmp[3] + Uw[i, 1] * tmp[4] + Uw[i, 2] * tmp[5] \
                    + Tv[i, 0] * t2[0] + Tv[i, 1] * t2[1] + Tv[i, 2] * t2[2] \
                    + Tw[i, 0] * t2[3] + Tw[i, 1] * t2[4] + Tw[i, 2] * t2[5]
                t1[i] = Jd[k - 1, i, j] + da - t3[i]
                t1[3 + i] = Jd[k - 1, 3 + i, j] + db - t3[3 + i]
            _adinv_col(Rs, rs, t1, Jd, k, j)


@njit(cache=True, inline="always", fastmath=FM)
def _tendon_tangent(xi, td, tdd, node, k):
    """Continuous tendon ``k`` at ``node`` of strain ``xi``: its hole offset ``d`` (local
    frame [m]), ``|p|`` and the unit tangent ``t = p/|p|`` of ``p = v + w x d + d'``, as
    ``(d0, d1, d2, |p|, t0, t1, t2)`` (:func:`tendon_terms`, :func:`tendon_force_jacobian`)."""
    d0, d1, d2 = td[node, k, 0], td[node, k, 1], td[node, k, 2]
    p0 = xi[3] + xi[1] * d2 - xi[2] * d1 + tdd[node, k, 0]
    p1 = xi[4] + xi[2] * d0 - xi[0] * d2 + tdd[node, k, 1]
    p2 = xi[5] + xi[0] * d1 - xi[1] * d0 + tdd[node, k, 2]
    nrm = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    return d0, d1, d2, nrm, p0 / nrm, p1 / nrm, p2 / nrm


@njit(cache=True, inline="always", fastmath=FM)
def _mv(A, x, out):
    """``out = A x`` for ``A`` (6, m)."""
    for i in range(6):
        acc = 0.0
        for j in range(x.shape[0]):
            acc += A[i, j] * x[j]
        out[i] = acc


@njit(cache=True, inline="always", fastmath=FM)
def _mm(A, B, out, c, add):
    """``out (+)= c A B`` for ``A`` (6, 6), ``B`` (6, m)."""
    for i in range(6):
        for j in range(B.shape[1]):
            acc = 0.0
            for m in range(6):
                acc += A[i, m] * B[m, j]
            if add:
                out[i, j] += c * acc
            else:
                out[i, j] = c * acc


@njit(cache=True, fastmath=FM)
def tendon_terms(q, W_t, Phi_n, xsn, td, tdd, l0, Ba, ya):
    """Continuous tendons (paper eqs. 11-13) at the nodes.

    ``W_t`` (N, nt) tendon quadrature weights [m]; ``td``/``tdd`` (N, nt, 3) the hole
    offset ``d`` [m] and ``d' = dd/dX`` [-] in the local frame; ``l0`` (nt,) rest lengths.
    Writes ``Ba`` (n, nt) and ``ya`` (nt,) = deformed minus rest path length [m].
    """
    N = Phi_n.shape[0]
    n = q.shape[0]
    nt = W_t.shape[1]
    xi = np.empty(6)
    Ba[:, :] = 0.0
    for k in range(nt):
        ya[k] = -l0[k]
    for node in range(N):
        P = Phi_n[node]
        have = False
        for k in range(nt):
            if W_t[node, k] != 0.0:
                have = True
        if not have:
            continue
        node_strain(P, xsn[node], q, xi)
        for k in range(nt):
            w = W_t[node, k]
            if w == 0.0:
                continue
            d0, d1, d2, nrm, t0, t1, t2 = _tendon_tangent(xi, td, tdd, node, k)
            a0 = d1 * t2 - d2 * t1
            a1 = d2 * t0 - d0 * t2
            a2 = d0 * t1 - d1 * t0
            ya[k] += w * nrm
            for j in range(n):   # along the rows of P (contiguous in j)
                acc = (P[0, j] * a0 + P[1, j] * a1 + P[2, j] * a2 + P[3, j] * t0
                       + P[4, j] * t1 + P[5, j] * t2)
                Ba[j, k] += w * acc


@njit(cache=True, fastmath=FM)
def tendon_force_jacobian(q, u, W_t, Phi_n, xsn, td, tdd, out):
    """``out = d(Ba(q) u)/dq`` (n, n) for the continuous tendons (exact): per node
    ``Phi^T G6 Phi`` with ``G6 = sum_k w_k u_k [d^ dt; dt]``, ``dt = (I - t t^T)/|p| [-d^, I]``
    the derivative of the unit tangent ``t = p/|p|``, ``p = v + w x d + d'`` (no allocation
    in the node loop)."""
    N = Phi_n.shape[0]
    n = q.shape[0]
    nt = W_t.shape[1]
    xi = np.empty(6)
    G6 = np.empty((6, 6))
    dt = np.empty((3, 6))
    GP = np.empty((6, n))
    out[:, :] = 0.0
    for node in range(N):
        P = Phi_n[node]
        have = False
        for k in range(nt):
            if W_t[node, k] != 0.0 and u[k] != 0.0:
                have = True
        if not have:
            continue
        node_strain(P, xsn[node], q, xi)
        G6[:, :] = 0.0
        for k in range(nt):
            w = W_t[node, k]
            if w == 0.0 or u[k] == 0.0:
                continue
            d0, d1, d2, nrm, t0, t1, t2 = _tendon_tangent(xi, td, tdd, node, k)
            # dt = Pm [-d^, I], Pm = (I - t t^T)/|p|; -d^ = [[0, d2, -d1], [-d2, 0, d0], [d1, -d0, 0]]
            tv = (t0, t1, t2)
            for a in range(3):
                m0 = ((1.0 if a == 0 else 0.0) - tv[a] * t0) / nrm
                m1 = ((1.0 if a == 1 else 0.0) - tv[a] * t1) / nrm
                m2 = ((1.0 if a == 2 else 0.0) - tv[a] * t2) / nrm
                dt[a, 0] = m1 * (-d2) + m2 * d1
                dt[a, 1] = m0 * d2 + m2 * (-d0)
                dt[a, 2] = m0 * (-d1) + m1 * d0
                dt[a, 3] = m0
                dt[a, 4] = m1
                dt[a, 5] = m2
            c = w * u[k]
            for j in range(6):   # G6 += c [d^ dt; dt], d^ x = d x x
                x0, x1, x2 = dt[0, j], dt[1, j], dt[2, j]
                G6[0, j] += c * (d1 * x2 - d2 * x1)
                G6[1, j] += c * (d2 * x0 - d0 * x2)
                G6[2, j] += c * (d0 * x1 - d1 * x0)
                G6[3, j] += c * x0
                G6[4, j] += c * x1
                G6[5, j] += c * x2
        for i in range(6):
            for b in range(n):
                acc = 0.0
                for m in range(6):
                    acc += G6[i, m] * P[m, b]
                GP[i, b] = acc
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for i in range(6):
                    acc += P[i, a] * GP[i, b]
                out[a, b] += acc


@njit(cache=True, fastmath=FM)
def assemble_dynamics(qd, W, Ms, R, J, Jd, grav, M, C, Fg):
    """Mass matrix ``M = sum W J^T Ms J``, Coriolis matrix
    ``C = sum W J^T (Ms Jd + (Ms ad_eta - ad_eta^T Ms) J)`` with ``eta = J qd`` (so
    ``C qd`` is exact and ``dM/dt - 2 C`` is skew-symmetric) and gravity
    ``Fg = sum W J^T [0; rho A R^T g]`` [N or N*m per unit of q].

    ``Ms`` (N, 6) is the diagonal of the cross-section inertia ``rho diag(I, A)``.
    Pass ``C`` of shape (0, 0) to skip it (then ``Jd`` is not read).
    """
    N = W.shape[0]
    n = J.shape[2]
    want_C = C.shape[0] > 0
    M[:, :] = 0.0
    if want_C:
        C[:, :] = 0.0
    Fg[:] = 0.0
    MsJ = np.empty((6, n))
    Y = np.empty((6, n))
    T1 = np.empty((6, n))
    eta = np.empty(6)
    loc = np.empty(3)
    gnz = grav[0] != 0.0 or grav[1] != 0.0 or grav[2] != 0.0
    for k in range(N):
        w = W[k]
        if w == 0.0:
            continue
        Jk = J[k]
        for i in range(6):
            c = w * Ms[k, i]
            for j in range(n):
                MsJ[i, j] = c * Jk[i, j]
        # M += Jk^T MsJ, row by row: the six-term sum runs along the rows of MsJ, contiguous
        # in b (vectorised); the upper triangle only, mirrored at the end
        for a in range(n):
            j0, j1, j2, j3, j4, j5 = Jk[0, a], Jk[1, a], Jk[2, a], Jk[3, a], Jk[4, a], Jk[5, a]
            for b in range(a, n):
                M[a, b] += (j0 * MsJ[0, b] + j1 * MsJ[1, b] + j2 * MsJ[2, b]
                            + j3 * MsJ[3, b] + j4 * MsJ[4, b] + j5 * MsJ[5, b])
        if gnz:
            for i in range(3):
                loc[i] = Ms[k, 3] * (R[k, 0, i] * grav[0] + R[k, 1, i] * grav[1] + R[k, 2, i] * grav[2])
            for j in range(n):
                Fg[j] += w * (Jk[3, j] * loc[0] + Jk[4, j] * loc[1] + Jk[5, j] * loc[2])
        if want_C:
            Jdk = Jd[k]
            _mv(Jk, qd, eta)
            # Y = w (Ms Jd + Ms ad_eta J - ad_eta^T (Ms J)) (MsJ carries w)
            ad_apply(eta, Jk, Y)
            adT_apply(eta, MsJ, T1)
            for i in range(6):
                c = w * Ms[k, i]
                for j in range(n):
                    Y[i, j] = c * (Jdk[i, j] + Y[i, j]) - T1[i, j]
            for a in range(n):
                j0, j1, j2, j3, j4, j5 = Jk[0, a], Jk[1, a], Jk[2, a], Jk[3, a], Jk[4, a], Jk[5, a]
                for b in range(n):
                    C[a, b] += (j0 * Y[0, b] + j1 * Y[1, b] + j2 * Y[2, b]
                                + j3 * Y[3, b] + j4 * Y[4, b] + j5 * Y[5, b])
    for a in range(n):
        for b in range(a):
            M[a, b] = M[b, a]


@njit(cache=True, fastmath=FM)
def point_wrenches(idx, wrench, spatial, R, J, out):
    """Generalised forces of point wrenches, one column each: ``out[:, j] = J(X_j)^T F_j``
    with ``F_j = [R^T m; R^T f]`` for a spatial-frame wrench ``[m; f]`` (moment about the
    cross-section origin), or ``F_j`` itself when given in the local frame."""
    n = J.shape[2]
    F = np.empty(6)
    for c in range(idx.shape[0]):
        k = idx[c]
        if spatial[c]:
            for i in range(3):
                F[i] = R[k, 0, i] * wrench[c, 0] + R[k, 1, i] * wrench[c, 1] + R[k, 2, i] * wrench[c, 2]
                F[3 + i] = R[k, 0, i] * wrench[c, 3] + R[k, 1, i] * wrench[c, 4] + R[k, 2, i] * wrench[c, 5]
        else:
            for i in range(6):
                F[i] = wrench[c, i]
        for j in range(n):
            acc = 0.0
            for i in range(6):
                acc += J[k, i, j] * F[i]
            out[j, c] = acc


@njit(cache=True, fastmath=FM)
def evaluate_all(q, qd, want_C, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn,
                 W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Ba, ya):
    """One fused call: kinematics, ``M``, ``C`` (if ``want_C``), gravity ``Fg``, point-load
    columns ``Bpl`` and continuous-tendon ``Ba``, ``ya`` (see the individual kernels)."""
    kinematics(q, qd, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, True, want_C)
    if want_C:
        assemble_dynamics(qd, W, Ms, R, J, Jd, grav, M, C, Fg)
    else:
        assemble_dynamics(qd, W, Ms, R, J, Jd, grav, M, C[:0, :0], Fg)
    if pl_idx.shape[0] > 0:
        point_wrenches(pl_idx, pl_wrench, pl_spatial, R, J, Bpl)
    if W_t.shape[1] > 0:
        tendon_terms(q, W_t, Phi_n, xsn, td, tdd, l0, Ba, ya)


@njit(cache=True, fastmath=FM)
def evaluate_state(q, qd, want_C, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav,
                   Phi_n, xsn, W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Ba,
                   ya, Be, F, z):
    """:func:`evaluate_all` plus what ``GVSModel.evaluate`` returns from it: ``Be`` (n, n_e)
    (gravity's column, then the point loads'), ``F = Be u_e`` (n,) and, for ``z`` of shape
    (n_c,), ``z = ya - Ba^T q`` (pass ``z`` of shape (0,) when other tendons complete ``Ba``).
    ``Fg``, ``Bpl`` are work arrays here."""
    evaluate_all(q, qd, want_C, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn,
                 W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Ba, ya)
    n = q.shape[0]
    c0 = 1 if has_grav else 0
    for i in range(n):
        acc = 0.0
        if has_grav:
            Be[i, 0] = Fg[i]
            acc += Fg[i] * u_e[0]
        for j in range(Bpl.shape[1]):
            Be[i, c0 + j] = Bpl[i, j]
            acc += Bpl[i, j] * u_e[c0 + j]
        F[i] = acc
    for k in range(z.shape[0]):
        acc = ya[k]
        for i in range(n):
            acc -= Ba[i, k] * q[i]
        z[k] = acc


@njit(cache=True, inline="always", fastmath=FM)
def dynamics_rhs(q, qd, u_a, u_e, has_grav, K, D, C, Fg, Bpl, Ba, rhs):
    """``rhs = Ba u_a + Be u_e - (C + D) qd - K q`` (n,), the right-hand side of eq. 14
    (``Be u_e`` from gravity's column ``Fg`` and the point loads' ``Bpl``)."""
    n = q.shape[0]
    c0 = 1 if has_grav else 0
    for i in range(n):
        acc = 0.0
        if has_grav:
            acc += Fg[i] * u_e[0]
        for j in range(Bpl.shape[1]):
            acc += Bpl[i, j] * u_e[c0 + j]
        for j in range(Ba.shape[1]):
            acc += Ba[i, j] * u_a[j]
        for j in range(n):
            acc -= (C[i, j] + D[i, j]) * qd[j] + K[i, j] * q[j]
        rhs[i] = acc


@njit(cache=True, fastmath=FM)
def accelerations(q, qd, u_a, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav,
                  Phi_n, xsn, W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, K, D, M, C, Fg,
                  Bpl, Ba, ya):
    """Forward dynamics (eq. 14) for models whose tendons are all continuous:
    ``qdd = M^-1 (Ba u_a + Be u_e - (C + D) qd - K q)``."""
    evaluate_all(q, qd, True, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn,
                 W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Ba, ya)
    rhs = np.empty(q.shape[0])
    dynamics_rhs(q, qd, u_a, u_e, has_grav, K, D, C, Fg, Bpl, Ba, rhs)
    return np.linalg.solve(M, rhs)


@njit(cache=True, fastmath=FM)
def sdc_matrices(q, qd, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td,
                 tdd, l0, pl_idx, pl_wrench, pl_spatial, K, D, has_grav, M, C, Fg, Bpl, Ba, ya,
                 A, B, Cy, z):
    """SDC form (paper eq. 15) for models whose tendons are all continuous: writes
    ``A`` (2n, 2n), ``B`` (2n, n_a + n_e), ``Cy = [Ba^T, 0]`` (n_a, 2n) and ``z = z_a``."""
    evaluate_all(q, qd, True, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn,
                 W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Ba, ya)
    n = q.shape[0]
    na = Ba.shape[1]
    ne = B.shape[1] - na
    rhs = np.empty((n, 2 * n + na + ne))
    for i in range(n):
        for j in range(n):
            rhs[i, j] = K[i, j]
            rhs[i, n + j] = C[i, j] + D[i, j]
        for j in range(na):
            rhs[i, 2 * n + j] = Ba[i, j]
        c0 = 2 * n + na
        if has_grav:
            rhs[i, c0] = Fg[i]
            c0 += 1
        for j in range(Bpl.shape[1]):
            rhs[i, c0 + j] = Bpl[i, j]
    sol = np.linalg.solve(M, rhs)
    A[:, :] = 0.0
    B[:, :] = 0.0
    Cy[:, :] = 0.0
    for i in range(n):
        A[i, n + i] = 1.0
        for j in range(2 * n):
            A[n + i, j] = -sol[i, j]
        for j in range(na + ne):
            B[n + i, j] = sol[i, 2 * n + j]
    for k in range(na):
        acc = ya[k]
        for i in range(n):
            Cy[k, i] = Ba[i, k]
            acc -= Ba[i, k] * q[i]
        z[k] = acc


@njit(cache=True, inline="always", fastmath=FM)
def _active(P, act):
    """The coordinates whose basis ``P`` (6, n) is non-zero at a node, into ``act``; returns
    their count."""
    na = 0
    for a in range(P.shape[1]):
        for i in range(6):
            if P[i, a] != 0.0:
                act[na] = a
                na += 1
                break
    return na


@njit(cache=True, inline="always", fastmath=FM)
def _stretch_outer(P, c, xi, ie, act, na, ca, de, out):
    """``out += (P^T c) (de/dq)^T`` over the active coordinates ``act[:na]``: the stretch's
    ``de/dq_b = v . P_v[:, b] / e`` (``ie = 1/e``, ``v = xi[3:]``) times a section force's
    ``d/de`` ``c`` (6,) (:func:`stretch_stiffness`, :func:`stretch_damping_jacobian`)."""
    for ia in range(na):
        a = act[ia]
        acc = 0.0
        acd = 0.0
        for i in range(6):
            acc += P[i, a] * c[i]
        ca[a] = acc
        for i in range(3, 6):
            acd += xi[i] * P[i, a]
        de[a] = acd * ie
    for ia in range(na):
        a = act[ia]
        for ib in range(na):
            out[a, act[ib]] += ca[a] * de[act[ib]]


@njit(cache=True, fastmath=FM)
def stretch_stiffness(q, W, Phi_n, xsn, ks, ds, want_jac, K, D, dKq):
    """The incompressible law (docs/constitutive-law.md) at ``q``: with ``xi = Phi q + xi*``,
    the stretch ``e = |v|`` and the section factors ``s = (e^-3, e^-3, e^-3, e^-1, e^-1, e^-1)``
    at every node of weight ``W > 0``, writes

    - ``K = sum W Phi^T diag(ks s) Phi`` (n, n), so ``K q`` is the elastic force,
    - ``D = sum W Phi^T diag(ds s) Phi`` (n, n), the Kelvin-Voigt damping,
    - if ``want_jac``, ``dKq = (dK/dq) q`` (n, n) with
      ``dKq[a, b] = sum W (Phi^T diag(ks ds/de) Phi q)_a de/dq_b``,
      ``de/dq_b = v . Phi_v[:, b] / e`` (so ``d(K q)/dq = K + dKq``).

    ``ks``, ``ds`` (N, 6) are the diagonals of the rest section stiffness ``diag(G J, E I,
    E I, E A, G A, G A)`` and damping ``Ds``. Returns the smallest stretch ``e`` [-], or
    ``-1.0`` (outputs unfinished) at the first node whose ``e`` is not finite and > 0.
    """
    N = W.shape[0]
    n = q.shape[0]
    K[:, :] = 0.0
    D[:, :] = 0.0
    if want_jac:
        dKq[:, :] = 0.0
    xi = np.empty(6)
    kd = np.empty(6)
    dd = np.empty(6)
    c = np.empty(6)
    ca = np.empty(n)
    de = np.empty(n)
    act = np.empty(n, dtype=np.int64)   # the coordinates whose basis is non-zero at the node
    emin = math.inf
    for k in range(N):
        w = W[k]
        if w == 0.0:
            continue
        P = Phi_n[k]
        na = _active(P, act)
        node_strain(P, xsn[k], q, xi)
        e = math.sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5])
        if not (e > 0.0 and e < math.inf):
            return -1.0
        emin = min(emin, e)
        ie = 1.0 / e
        ie3 = ie * ie * ie
        for i in range(6):
            s = ie3 if i < 3 else ie
            kd[i] = w * ks[k, i] * s
            dd[i] = w * ds[k, i] * s
        for ia in range(na):
            a = act[ia]
            for ib in range(ia, na):
                b = act[ib]
                acck = 0.0
                accd = 0.0
                for i in range(6):
                    pp = P[i, a] * P[i, b]
                    acck += pp * kd[i]
                    accd += pp * dd[i]
                K[a, b] += acck
                D[a, b] += accd
        if not want_jac:
            continue
        # c = d(section force)/de = ks ds/de (xi - xi*), ds/de = (-3 e^-4, -e^-2)
        for i in range(6):
            ds_de = -3.0 * ie3 * ie if i < 3 else -ie * ie
            c[i] = w * ks[k, i] * ds_de * (xi[i] - xsn[k, i])
        _stretch_outer(P, c, xi, ie, act, na, ca, de, dKq)
    for a in range(n):
        for b in range(a):
            K[a, b] = K[b, a]
            D[a, b] = D[b, a]
    return emin


@njit(cache=True, fastmath=FM)
def stretch_force(q, W, Phi_n, xsn, ks, out):
    """``out = K(q) q`` (n,) of the incompressible law (:func:`stretch_stiffness`) without
    forming ``K``: ``sum W Phi^T diag(ks s) (Phi q)`` in ``O(N n)``. Returns the smallest stretch
    ``e`` [-], or ``-1.0`` (``out`` unfinished) as :func:`stretch_stiffness` does."""
    N = W.shape[0]
    n = q.shape[0]
    out[:] = 0.0
    xi = np.empty(6)
    pq = np.empty(6)
    emin = math.inf
    for k in range(N):
        w = W[k]
        if w == 0.0:
            continue
        P = Phi_n[k]
        for i in range(6):   # Phi q, then xi = Phi q + xi* (Phi q kept exact for the force)
            a = 0.0
            for j in range(n):
                a += P[i, j] * q[j]
            pq[i] = a
            xi[i] = a + xsn[k, i]
        e = math.sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5])
        if not (e > 0.0 and e < math.inf):
            return -1.0
        emin = min(emin, e)
        ie = 1.0 / e
        ie3 = ie * ie * ie
        for i in range(6):
            s = ie3 if i < 3 else ie
            pq[i] *= w * ks[k, i] * s
        for a in range(n):
            acc = 0.0
            for i in range(6):
                acc += P[i, a] * pq[i]
            out[a] += acc
    return emin


@njit(cache=True, fastmath=FM)
def stretch_damping_jacobian(q, qd, W, Phi_n, xsn, ds, out):
    """``out = (dD/dq) qdot`` (n, n), the derivative ``d(D(q) qdot)/dq`` of the incompressible
    law's Kelvin-Voigt damping ``D(q) = sum W Phi^T diag(ds s(e)) Phi`` (:func:`stretch_stiffness`,
    ``s = (e^-3, e^-3, e^-3, e^-1, e^-1, e^-1)``, stretch ``e = |v|``), exact:
    ``out[a, b] = sum W (Phi^T diag(ds ds/de) Phi qdot)_a de/dq_b``,
    ``de/dq_b = v . Phi_v[:, b] / e``. Nodes of zero weight are skipped; the stretch is
    checked by the caller's model evaluation."""
    N = W.shape[0]
    n = q.shape[0]
    out[:, :] = 0.0
    xi = np.empty(6)
    c = np.empty(6)
    ca = np.empty(n)
    de = np.empty(n)
    act = np.empty(n, dtype=np.int64)
    zs = np.zeros(6)
    for k in range(N):
        w = W[k]
        if w == 0.0:
            continue
        P = Phi_n[k]
        node_strain(P, xsn[k], q, xi)
        node_strain(P, zs, qd, c)
        e = math.sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5])
        ie = 1.0 / e
        for i in range(6):
            ds_de = -3.0 * ie * ie * ie * ie if i < 3 else -ie * ie
            c[i] *= w * ds[k, i] * ds_de
        _stretch_outer(P, c, xi, ie, act, _active(P, act), ca, de, out)


# --------------------------------------------------------------------------- packed arrays


@njit(cache=True, inline="always")
def _seg(P, I, f, size):
    o = I[8 + f]
    return P[o:o + size]


@njit(cache=True, inline="always")
def unpack(P, I):
    """The :class:`~tendoscope.model.discretisation.KernelArgs` and the ``Fg``, ``Bpl`` work
    arrays as views of the packed buffers ``P`` (float64), ``I`` (int64) of
    :func:`~tendoscope.model.discretisation.pack_kernel_arrays` (no copy):
    ``(H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0, pl_idx,
    pl_wrench, pl_spatial, Fg, Bpl, has_grav)``."""
    N, n, nc, npl = I[0], I[1], I[2], I[3]
    m = N - 1
    H = _seg(P, I, 1, m)
    Phi1 = _seg(P, I, 2, m * 6 * n).reshape((m, 6, n))
    Phi2 = _seg(P, I, 3, m * 6 * n).reshape((m, 6, n))
    xs1 = _seg(P, I, 4, m * 6).reshape((m, 6))
    xs2 = _seg(P, I, 5, m * 6).reshape((m, 6))
    R = _seg(P, I, 6, N * 9).reshape((N, 3, 3))
    r = _seg(P, I, 7, N * 3).reshape((N, 3))
    J = _seg(P, I, 8, N * 6 * n).reshape((N, 6, n))
    Jd = _seg(P, I, 9, N * 6 * n).reshape((N, 6, n))
    W = _seg(P, I, 10, N)
    Ms = _seg(P, I, 11, N * 6).reshape((N, 6))
    grav = _seg(P, I, 12, 3)
    Phi_n = _seg(P, I, 13, N * 6 * n).reshape((N, 6, n))
    xsn = _seg(P, I, 14, N * 6).reshape((N, 6))
    W_t = _seg(P, I, 15, N * nc).reshape((N, nc))
    td = _seg(P, I, 16, N * nc * 3).reshape((N, nc, 3))
    tdd = _seg(P, I, 17, N * nc * 3).reshape((N, nc, 3))
    l0 = _seg(P, I, 18, nc)
    pl_wrench = _seg(P, I, 19, npl * 6).reshape((npl, 6))
    Fg = _seg(P, I, 20, n)
    Bpl = _seg(P, I, 21, n * npl).reshape((n, npl))
    o = 8 + 22
    pl_idx = I[o:o + npl]
    pl_spatial = I[o + npl:o + 2 * npl]
    return (H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0,
            pl_idx, pl_wrench, pl_spatial, Fg, Bpl, I[4] != 0)


@njit(cache=True, inline="always")
def state_in_range(q, qd, lim):
    """Whether every ``|q_i|``, ``|qd_i|`` is ``<= lim`` (false for NaN: the comparison)."""
    for i in range(q.shape[0]):
        if not (abs(q[i]) <= lim and abs(qd[i]) <= lim):
            return False
    return True


@njit(cache=True, fastmath=FM)
def evaluate_packed(q, qd, want_C, u_e, P, I, M, C, Be, F, Ba, ya, z):
    """:func:`evaluate_state` on the packed model arrays (:func:`unpack`), after checking
    that ``q``, ``qd`` are finite and within ``P[0]`` (the state bound): returns ``False``
    (outputs not written) if not, else ``True``."""
    if not state_in_range(q, qd, P[0]):
        return False
    (H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0,
     pl_idx, pl_wrench, pl_spatial, Fg, Bpl, has_grav) = unpack(P, I)
    evaluate_state(q, qd, want_C, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav,
                   Phi_n, xsn, W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Ba,
                   ya, Be, F, z)
    return True


@njit(cache=True, fastmath=FM)
def accelerations_packed(q, qd, u_a, u_e, P, I, K, D, M, C, Ba, ya):
    """:func:`accelerations` on the packed model arrays (:func:`unpack`; ``M``, ``C``,
    ``Ba``, ``ya`` work), unchecked."""
    (H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0,
     pl_idx, pl_wrench, pl_spatial, Fg, Bpl, has_grav) = unpack(P, I)
    return accelerations(q, qd, u_a, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms,
                         grav, Phi_n, xsn, W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, K, D,
                         M, C, Fg, Bpl, Ba, ya)
