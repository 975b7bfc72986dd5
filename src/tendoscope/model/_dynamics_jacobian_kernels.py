"""Compiled derivatives of the inertial forces (numba). Private: use
:meth:`tendoscope.model.system.System.jacobian`.

The equations of motion are ``M(q) qdd + C(q, qdot) qdot + K q + D qdot = Ba u_a + Be u_e``
with the inertial part (:func:`tendoscope.model._kernels.assemble_dynamics`)::

    T(q, qdot, a) = M(q) a + C(q, qdot) qdot
                  = sum_k W_k J_k^T (Ms_k etad_k - ad(eta_k)^T Ms_k eta_k),
    eta_k = J_k qdot,  etad_k = J_k a + Jd_k qdot

(``Ms ad(eta) eta = 0``). The forward dynamics' Jacobian needs ``dT/dq`` at ``a = qdd`` (the
``dM/dq qdd`` and ``d(C qdot)/dq`` terms) and ``dT/dqdot`` (``= d(C qdot)/dqdot``, not ``C``).
Both are taken here by the **complex step**, ``dT/dq_j = Im T(q + i s e_j) / s`` with
``s = 1e-8``: exact to rounding (no difference is formed), one O(N) pass per column through a
twist-level recursion written for complex numbers:

* forward, base to tip, over the Magnus intervals of :func:`~tendoscope.model._kernels.kinematics`
  (``Omega_k``, ``T(Omega_k)``, ``A_k = Ad^-1(exp Omega_k)``)::

      eta_k  = A_k (eta_{k-1} + T Omd),
      etad_k = A_k (etad_{k-1} + T Oma + Tdot(Omd) Omd + T Zd qdot - ad(T Omd) eta_{k-1}),

  ``Omd = Z qdot``, ``Oma = Z a`` (``Z = dOmega/dq``), ``Zd qdot = 2 c h^2 ad(P1 qdot) P2 qdot``;
* backward, tip to base: ``mu_k = A_k^T (W_k F_k + mu_{k+1})`` and
  ``T = sum_k Z_k^T T(Omega_k)^T mu_k``.

The scalar functions of ``theta`` are the power series in ``theta^2`` / closed forms of
:mod:`tendoscope.model.lie` (even in ``theta``, hence analytic in ``theta^2`` and correct for
a complex ``theta`` at the straight rod). The recursion is a separate implementation of the
kinematics: its value ``T`` agrees with ``M a + C qdot`` of the model kernels to rounding.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

from tendoscope.model._kernels import _ZC
from tendoscope.model.lie import _SA, _SB, _SF, FM, SERIES_THRESHOLD

STEP = 1e-8
"""Complex-step size: the truncation error is ``STEP^2 |T'''| / 6`` relative, below rounding
(no difference is formed, so no cancellation); not smaller, because powers of a purely
imaginary part (a strain component that is zero at ``q``) would underflow into subnormal
numbers, which are about a hundred times slower."""


@njit(cache=True, inline="always", fastmath=FM)
def _cpoly(c, t2):
    acc = 0.0 + 0.0j
    for k in range(c.shape[0] - 1, -1, -1):
        acc = acc * t2 + c[k]
    return acc


@njit(cache=True, inline="always", fastmath=FM)
def _cdpoly_over_t(c, t2):
    acc = 0.0 + 0.0j
    for k in range(c.shape[0] - 1, 0, -1):
        acc = acc * t2 + 2.0 * k * c[k]
    return acc


@njit(cache=True, fastmath=FM)
def _ccoeffs(w0, w1, w2, ab, f, g):
    """``ab = (a, b)`` of the exponential and ``f1..f4``, ``g1..g4`` of the tangent operator
    (:func:`tendoscope.model.lie.exp_coeffs`, :func:`~tendoscope.model.lie.tangent_coeffs`)
    at ``theta^2 = w . w`` (complex)."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    t = cmath.sqrt(t2)
    if t.real < SERIES_THRESHOLD:
        ab[0] = _cpoly(_SA, t2)
        ab[1] = _cpoly(_SB, t2)
        for i in range(4):
            f[i] = _cpoly(_SF[i], t2)
            g[i] = _cdpoly_over_t(_SF[i], t2)
        return
    s, c = cmath.sin(t), cmath.cos(t)
    t3 = t2 * t
    t4 = t3 * t
    t5 = t4 * t
    t6 = t5 * t
    ab[0] = (1.0 - c) / t2
    ab[1] = (t - s) / t3
    n1 = 4.0 - 4.0 * c - t * s
    d1 = 3.0 * s - t * c
    n2 = 4.0 * t - 5.0 * s + t * c
    d2 = 4.0 - 4.0 * c - t * s
    n3 = 2.0 - 2.0 * c - t * s
    d3 = s - t * c
    n4 = 2.0 * t - 3.0 * s + t * c
    d4 = 2.0 - 2.0 * c - t * s
    f[0] = n1 / (2.0 * t2)
    f[1] = n2 / (2.0 * t3)
    f[2] = n3 / (2.0 * t4)
    f[3] = n4 / (2.0 * t5)
    g[0] = (d1 / (2.0 * t2) - 2.0 * n1 / (2.0 * t3)) / t
    g[1] = (d2 / (2.0 * t3) - 3.0 * n2 / (2.0 * t4)) / t
    g[2] = (d3 / (2.0 * t4) - 4.0 * n3 / (2.0 * t5)) / t
    g[3] = (d4 / (2.0 * t5) - 5.0 * n4 / (2.0 * t6)) / t


@njit(cache=True, inline="always", fastmath=FM)
def _ad(x, y, out):
    """``out = ad_x y`` (6-vectors, ``out`` not aliasing ``y``)."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, b0, b1, b2 = y[0], y[1], y[2], y[3], y[4], y[5]
    out[0] = w1 * a2 - w2 * a1
    out[1] = w2 * a0 - w0 * a2
    out[2] = w0 * a1 - w1 * a0
    out[3] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
    out[4] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
    out[5] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0


@njit(cache=True, inline="always", fastmath=FM)
def _adT(x, y, out):
    """``out = ad_x^T y`` (6-vectors): top ``-w^ a - v^ b``, bottom ``-w^ b``."""
    w0, w1, w2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0, a1, a2, b0, b1, b2 = y[0], y[1], y[2], y[3], y[4], y[5]
    out[0] = -(w1 * a2 - w2 * a1) - (v1 * b2 - v2 * b1)
    out[1] = -(w2 * a0 - w0 * a2) - (v2 * b0 - v0 * b2)
    out[2] = -(w0 * a1 - w1 * a0) - (v0 * b1 - v1 * b0)
    out[3] = -(w1 * b2 - w2 * b1)
    out[4] = -(w2 * b0 - w0 * b2)
    out[5] = -(w0 * b1 - w1 * b0)


@njit(cache=True, fastmath=FM)
def _tangent(Om, f, y, out, tmp):
    """``out = T(Omega) y = y + sum_m f_m ad^m y`` (Horner)."""
    for i in range(6):
        out[i] = f[3] * y[i]
    for m in range(2, -1, -1):
        _ad(Om, out, tmp)
        for i in range(6):
            out[i] = tmp[i] + f[m] * y[i]
    _ad(Om, out, tmp)
    for i in range(6):
        out[i] = tmp[i] + y[i]


@njit(cache=True, fastmath=FM)
def _tangent_T(Om, f, y, out, tmp):
    """``out = T(Omega)^T y``."""
    for i in range(6):
        out[i] = f[3] * y[i]
    for m in range(2, -1, -1):
        _adT(Om, out, tmp)
        for i in range(6):
            out[i] = tmp[i] + f[m] * y[i]
    _adT(Om, out, tmp)
    for i in range(6):
        out[i] = tmp[i] + y[i]


@njit(cache=True, fastmath=FM)
def _tangent_dot(Om, f, g, Od, y, out, Y, U, tmp):
    """``out = Tdot y``, the derivative of ``T(Omega) y`` along ``dOmega = Od``:
    ``sum_m g_m (w . w_d) ad^m y + f_m sum_l ad^l ad_Od ad^(m-1-l) y``."""
    wd = Om[0] * Od[0] + Om[1] * Od[1] + Om[2] * Od[2]
    for i in range(6):
        Y[0, i] = y[i]
    for m in range(1, 5):
        _ad(Om, Y[m - 1], Y[m])
    for m in range(4):
        _ad(Od, Y[m], U[m])
    # V_1 = U_0, V_(m+1) = ad V_m + U_m
    for i in range(6):
        out[i] = g[0] * wd * Y[1, i] + g[1] * wd * Y[2, i] + g[2] * wd * Y[3, i] + g[3] * wd * Y[4, i]
        tmp[i] = U[0, i]
    for i in range(6):
        out[i] += f[0] * tmp[i]
    for m in range(1, 4):
        _ad(Om, tmp, Y[0])
        for i in range(6):
            tmp[i] = Y[0, i] + U[m, i]
            out[i] += f[m] * tmp[i]


@njit(cache=True, fastmath=FM)
def _geometry(q, H, Phi1, Phi2, xs1, xs2, xi1s, xi2s, Oms, Rs, rs, fs, gs, ab):
    """Per interval ``k``: the collocation strains ``xi1, xi2``, ``Omega_k``, ``exp Omega_k``
    ``(R, r)`` and the tangent coefficients ``f``, ``g`` at complex ``q``."""
    n = q.shape[0]
    N = H.shape[0] + 1
    t1 = np.empty(6, dtype=np.complex128)
    for k in range(1, N):
        h = H[k - 1]
        P1 = Phi1[k - 1]
        P2 = Phi2[k - 1]
        xi1 = xi1s[k]
        xi2 = xi2s[k]
        for i in range(6):
            x1 = xs1[k - 1, i] + 0.0j
            x2 = xs2[k - 1, i] + 0.0j
            for j in range(n):
                x1 += P1[i, j] * q[j]
                x2 += P2[i, j] * q[j]
            xi1[i] = x1
            xi2[i] = x2
        ch2 = _ZC * h * h
        hh = 0.5 * h
        Om = Oms[k]
        _ad(xi1, xi2, t1)
        for i in range(6):
            Om[i] = hh * (xi1[i] + xi2[i]) + ch2 * t1[i]
        w0, w1, w2 = Om[0], Om[1], Om[2]
        v0, v1, v2 = Om[3], Om[4], Om[5]
        _ccoeffs(w0, w1, w2, ab, fs[k], gs[k])
        # exp(Omega): R = I + sinc W + a W^2, r = (I + a W + b W^2) v (lie.expmap)
        ca, cb = ab[0], ab[1]
        t2s = w0 * w0 + w1 * w1 + w2 * w2
        sinc = 1.0 - t2s * cb
        ww = (w0, w1, w2)
        vv = (v0, v1, v2)
        wv = w0 * v0 + w1 * v1 + w2 * v2
        cx = (w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0)
        R = Rs[k]
        r = rs[k]
        for i in range(3):
            for j in range(3):
                R[i, j] = (1.0 if i == j else 0.0) + ca * (ww[i] * ww[j] - (t2s if i == j else 0.0))
            r[i] = vv[i] + ca * cx[i] + cb * (ww[i] * wv - t2s * vv[i])
        R[0, 1] -= sinc * w2
        R[0, 2] += sinc * w1
        R[1, 0] += sinc * w2
        R[1, 2] -= sinc * w0
        R[2, 0] -= sinc * w1
        R[2, 1] += sinc * w0


@njit(cache=True, fastmath=FM)
def _inertia(qd, a, H, Phi1, Phi2, W, Ms, xi1s, xi2s, Oms, Rs, rs, fs, gs, eta, etad, out):
    """``out = T`` (n,) from the :func:`_geometry` arrays at complex ``qd``, ``a``."""
    n = qd.shape[0]
    N = H.shape[0] + 1
    cz = 0.0 + 0.0j
    p1 = np.empty(6, dtype=np.complex128)
    p2 = np.empty(6, dtype=np.complex128)
    o1 = np.empty(6, dtype=np.complex128)
    o2 = np.empty(6, dtype=np.complex128)
    Od = np.empty(6, dtype=np.complex128)
    Oa = np.empty(6, dtype=np.complex128)
    t1 = np.empty(6, dtype=np.complex128)
    t2 = np.empty(6, dtype=np.complex128)
    t3 = np.empty(6, dtype=np.complex128)
    sq = np.empty(6, dtype=np.complex128)
    acc6 = np.empty(6, dtype=np.complex128)
    Y = np.empty((5, 6), dtype=np.complex128)
    U = np.empty((4, 6), dtype=np.complex128)
    for i in range(6):
        eta[0, i] = cz
        etad[0, i] = cz
    for k in range(1, N):
        h = H[k - 1]
        P1 = Phi1[k - 1]
        P2 = Phi2[k - 1]
        xi1 = xi1s[k]
        xi2 = xi2s[k]
        for i in range(6):
            b1 = cz
            b2 = cz
            c1 = cz
            c2 = cz
            for j in range(n):
                b1 += P1[i, j] * qd[j]
                b2 += P2[i, j] * qd[j]
                c1 += P1[i, j] * a[j]
                c2 += P2[i, j] * a[j]
            p1[i] = b1
            p2[i] = b2
            o1[i] = c1
            o2[i] = c2
        ch2 = _ZC * h * h
        hh = 0.5 * h
        Om = Oms[k]
        f = fs[k]
        # Omd = Z qd, Oma = Z a with Z = hh (P1 + P2) + ch2 (ad(xi1) P2 - ad(xi2) P1)
        _ad(xi1, p2, t1)
        _ad(xi2, p1, t2)
        for i in range(6):
            Od[i] = hh * (p1[i] + p2[i]) + ch2 * (t1[i] - t2[i])
        _ad(xi1, o2, t1)
        _ad(xi2, o1, t2)
        for i in range(6):
            Oa[i] = hh * (o1[i] + o2[i]) + ch2 * (t1[i] - t2[i])
        # sq = T Omd; acc = etad_{k-1} + T Oma + Tdot(Omd) Omd + T Zd qd - ad(sq) eta_{k-1}
        _tangent(Om, f, Od, sq, t1)
        _tangent(Om, f, Oa, acc6, t1)
        _tangent_dot(Om, f, gs[k], Od, Od, t2, Y, U, t1)
        _ad(p1, p2, t3)
        for i in range(6):
            t3[i] = 2.0 * ch2 * t3[i]
        _tangent(Om, f, t3, t1, o1)
        _ad(sq, eta[k - 1], o2)
        for i in range(6):
            acc6[i] += etad[k - 1, i] + t2[i] + t1[i] - o2[i]
            t3[i] = eta[k - 1, i] + sq[i]
        _adinv(Rs[k], rs[k], t3, eta[k])
        _adinv(Rs[k], rs[k], acc6, etad[k])
    # backward: wrenches F_k, mu_k = A_k^T (W_k F_k + mu_{k+1}), T += Z_k^T T_k^T mu_k
    for j in range(n):
        out[j] = cz
    mu = np.zeros(6, dtype=np.complex128)
    for k in range(N - 1, 0, -1):
        for i in range(6):
            t1[i] = Ms[k, i] * eta[k, i]
        _adT(eta[k], t1, t2)
        for i in range(6):
            mu[i] += W[k] * (Ms[k, i] * etad[k, i] - t2[i])
        # mu <- A_k^T mu = [R m + r x (R f); R f]
        R = Rs[k]
        r = rs[k]
        for i in range(3):
            t1[i] = R[i, 0] * mu[0] + R[i, 1] * mu[1] + R[i, 2] * mu[2]
            t1[3 + i] = R[i, 0] * mu[3] + R[i, 1] * mu[4] + R[i, 2] * mu[5]
        mu[0] = t1[0] + r[1] * t1[5] - r[2] * t1[4]
        mu[1] = t1[1] + r[2] * t1[3] - r[0] * t1[5]
        mu[2] = t1[2] + r[0] * t1[4] - r[1] * t1[3]
        mu[3] = t1[3]
        mu[4] = t1[4]
        mu[5] = t1[5]
        _tangent_T(Oms[k], fs[k], mu, t2, t1)
        # Z^T t2 = hh (P1 + P2)^T t2 + ch2 (P2^T ad(xi1)^T t2 - P1^T ad(xi2)^T t2)
        h = H[k - 1]
        ch2 = _ZC * h * h
        hh = 0.5 * h
        _adT(xi1s[k], t2, o1)
        _adT(xi2s[k], t2, o2)
        P1 = Phi1[k - 1]
        P2 = Phi2[k - 1]
        for i in range(6):
            t2[i] = hh * t2[i]
            o1[i] = ch2 * o1[i]
            o2[i] = ch2 * o2[i]
        for j in range(n):
            acc = cz
            for i in range(6):
                acc += P1[i, j] * (t2[i] - o2[i]) + P2[i, j] * (t2[i] + o1[i])
            out[j] += acc


@njit(cache=True)
def _work(N):
    c = np.complex128
    return (np.zeros((N, 6), dtype=c), np.zeros((N, 6), dtype=c), np.zeros((N, 6), dtype=c),
            np.zeros((N, 3, 3), dtype=c), np.zeros((N, 3), dtype=c), np.zeros((N, 4), dtype=c),
            np.zeros((N, 4), dtype=c), np.zeros(2, dtype=c), np.zeros((N, 6), dtype=c),
            np.zeros((N, 6), dtype=c))


@njit(cache=True, fastmath=FM)
def inertial_force(q, qd, a, H, Phi1, Phi2, xs1, xs2, W, Ms, out):
    """``out = T(q, qdot, a) = M(q) a + C(q, qdot) qdot`` (n,) for complex ``q``, ``qd``,
    ``a`` (module docstring; ``W``, ``Ms`` the model's inertia weights and section inertia)."""
    xi1s, xi2s, Oms, Rs, rs, fs, gs, ab, eta, etad = _work(H.shape[0] + 1)
    _geometry(q, H, Phi1, Phi2, xs1, xs2, xi1s, xi2s, Oms, Rs, rs, fs, gs, ab)
    _inertia(qd, a, H, Phi1, Phi2, W, Ms, xi1s, xi2s, Oms, Rs, rs, fs, gs, eta, etad, out)
    return out


@njit(cache=True, inline="always", fastmath=FM)
def _adinv(R, r, y, out):
    """``out = Ad_g^-1 y``: top ``R^T a``, bottom ``R^T (b - r^ a)``."""
    a0, a1, a2 = y[0], y[1], y[2]
    b0 = y[3] - (r[1] * a2 - r[2] * a1)
    b1 = y[4] - (r[2] * a0 - r[0] * a2)
    b2 = y[5] - (r[0] * a1 - r[1] * a0)
    for i in range(3):
        out[i] = R[0, i] * a0 + R[1, i] * a1 + R[2, i] * a2
        out[3 + i] = R[0, i] * b0 + R[1, i] * b1 + R[2, i] * b2


@njit(cache=True, fastmath=FM)
def inertial_jacobians(q, qd, a, H, Phi1, Phi2, xs1, xs2, W, Ms, dTq, dTqd):
    """``dTq = dT/dq`` and ``dTqd = dT/dqdot`` (n, n) of ``T = M(q) a + C(q, qdot) qdot``
    at real ``q``, ``qd``, ``a`` by the complex step (module docstring): ``n`` passes with the
    geometry at ``q + i s e_j``, and ``n`` passes of the rate recursion alone on the geometry
    at ``q``."""
    n = q.shape[0]
    xi1s, xi2s, Oms, Rs, rs, fs, gs, ab, eta, etad = _work(H.shape[0] + 1)
    qc = q + 0.0j
    qdc = qd + 0.0j
    ac = a + 0.0j
    out = np.empty(n, dtype=np.complex128)
    for j in range(n):
        qc[j] += 1j * STEP
        _geometry(qc, H, Phi1, Phi2, xs1, xs2, xi1s, xi2s, Oms, Rs, rs, fs, gs, ab)
        _inertia(qdc, ac, H, Phi1, Phi2, W, Ms, xi1s, xi2s, Oms, Rs, rs, fs, gs, eta, etad, out)
        qc[j] = q[j]
        for i in range(n):
            dTq[i, j] = out[i].imag / STEP
    _geometry(qc, H, Phi1, Phi2, xs1, xs2, xi1s, xi2s, Oms, Rs, rs, fs, gs, ab)
    for j in range(n):
        qdc[j] += 1j * STEP
        _inertia(qdc, ac, H, Phi1, Phi2, W, Ms, xi1s, xi2s, Oms, Rs, rs, fs, gs, eta, etad, out)
        qdc[j] = qd[j]
        for i in range(n):
            dTqd[i, j] = out[i].imag / STEP


@njit(cache=True, fastmath=FM)
def stretch_damping_jacobian(q, qd, W, Phi_n, xsn, ds, out):
    """``out = d(D(q) qdot)/dq`` (n, n) of the incompressible law's Kelvin-Voigt damping
    ``D(q) = sum W Phi^T diag(ds s(e)) Phi`` (:func:`tendoscope.model._kernels.stretch_stiffness`,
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
    for k in range(N):
        w = W[k]
        if w == 0.0:
            continue
        P = Phi_n[k]
        for i in range(6):
            a = xsn[k, i]
            b = 0.0
            for j in range(n):
                a += P[i, j] * q[j]
                b += P[i, j] * qd[j]
            xi[i] = a
            c[i] = b
        e = math.sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5])
        ie = 1.0 / e
        for i in range(6):
            ds_de = -3.0 * ie * ie * ie * ie if i < 3 else -ie * ie
            c[i] *= w * ds[k, i] * ds_de
        for a in range(n):
            acc = 0.0
            acd = 0.0
            for i in range(6):
                acc += P[i, a] * c[i]
            ca[a] = acc
            for i in range(3, 6):
                acd += xi[i] * P[i, a]
            de[a] = acd * ie
        for a in range(n):
            if ca[a] == 0.0:
                continue
            for b in range(n):
                out[a, b] += ca[a] * de[b]
