"""Compiled exact derivatives of the inertial node wrenches (numba): the inertial part of the
forward dynamics' Jacobian and of the base wrench's. Private: use
:meth:`tendoscope.model.system.System.jacobian` and
:meth:`tendoscope.model.measurement_wrench.BaseWrench.H`.

The base wrench is the spatial sum ``W = sum_k Ad_k^-T w_k`` of the node wrenches
``w_k = E_k - B_k`` (body frame ``[moment; force]``): the external loads ``E_k`` and the
inertial wrench ``B_k = mu_k eta'_k - ad(eta_k)^T mu_k eta_k`` with ``mu_k`` the node's
diagonal inertia, ``eta = J qdot``, ``eta' = J qdd + Jdot qdot`` and ``qdd`` the forward
dynamics. Its derivative needs, besides ``J`` and ``Jdot``:

- ``d eta/dq = Jdot + ad(eta) J``. The body Jacobian is the pulled-back Maurer-Cartan form of
  the node pose ``g_k(q)``, so ``d_j J_i - d_i J_j = ad(J_i) J_j`` (exact for the discrete
  model, whose ``J`` is the exact derivative of its pose) and ``(dJ/dq_i) qdot = Jdot e_i +
  ad(eta) J_i``;
- ``d eta'/dq`` (at fixed ``qdd``) ``= Jddot + ad(eta') J + ad(eta) Jdot``: partial derivatives
  commute with the time derivative along the motion, so ``d eta'/dq_i = d/dt (d eta/dq_i)``,
  with ``Jddot = d(Jdot)/dt`` along ``(qdot, qdd)``;
- ``d eta'/dqdot = 2 Jdot + ad(eta) J`` (``Jdot qdot`` is quadratic in ``qdot``).

``Jddot`` comes from the kinematics recursion differentiated once more in time
(:func:`kinematics2`): with ``A_k = Ad^-1(exp Omega_k)``, ``S_k = T(Omega_k) Z_k`` and
``s_k = S_k qdot`` (``dA_k/dt = -A_k ad(s_k)``)::

    J_k  = A_k U_k,                  U_k = J_{k-1} + S_k
    Jd_k = A_k V_k,                  V_k = Jd_{k-1} + Sd_k - ad(s_k) U_k
    Jdd_k = A_k (Vd_k - ad(s_k) V_k), Vd_k = Jdd_{k-1} + Sdd_k - ad(sd_k) U_k - ad(s_k) (Jd_{k-1} + Sd_k)

``sd_k = Sd_k qdot + S_k qdd``; ``Sd = Td Z + T Zd``, ``Sdd = Tdd Z + 2 Td Zd + T Zdd`` with
``T = I + sum f_m ad(Omega)^m`` and its two time derivatives by Horner's rule
(``f_m' = g_m theta'``-type chain rule: ``df_m/dt = g_m c1``, ``d2f_m/dt2 = h_m c1^2 + g_m c2``,
``c1 = omega . omega'``, ``c2 = |omega'|^2 + omega . omega''``, ``g_m = f_m'/theta``,
``h_m = g_m'/theta``), ``Omega' = Z qdot``, ``Omega'' = Zd qdot + Z qdd`` and the Magnus
step's ``Zd``, ``Zdd`` (``Z`` is affine in ``q``).

Of the spatial wrench, ``d(Ad_k^-T w)/dq = Ad_k^-T (dw/dq - A(w) J_k)`` with ``A(y) x =
ad(x)^T y``. The forward dynamics' derivative ``dqdd/dx = -M^-1 d rho/dx`` of the residual
``rho = M qdd + C qdot + D qdot + K q - Ba u_a - Be u_e`` uses the same node wrenches: ``M qdd
+ C qdot - Be u_e = -sum J_k^T w_k``, whose ``d/dq`` is the backward pass of
:func:`tendoscope.model._wrench_kernels.wrench_stiffness` over ``(w_k, dw_k/dq)``; this
module returns ``M``, ``d(M qdd + C qdot)/dqdot = sum J_k^T dB_k/dqdot`` and the wrench's
partial derivatives; ``System._residual_jacobian`` assembles ``d rho/d[q, qd]`` (the EKF's
dynamics Jacobian, :meth:`~tendoscope.model.system.System.jacobian`) and ``BaseWrench.H``
the wrench's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tendoscope.model._kernels import (
    _ZC,
    _mm,
    _mv,
    base_pose,
    kinematics,
    magnus_step,
    magnus_z_col,
    strain_pair,
)
from tendoscope.model._wrench_kernels import _coad, load_wrenches
from tendoscope.model.lie import (
    _SF,
    FM,
    SERIES_THRESHOLD,
    Adinv_apply,
    ad_apply,
    adT_apply,
    tangent_coeffs,
)


@njit(cache=True, fastmath=FM)
def tangent_coeffs2(t, f, g, hc):
    """``f_m``, ``g_m = f_m'(t)/t`` (:func:`tendoscope.model.lie.tangent_coeffs`) and
    ``hc_m = g_m'(t)/t`` of the tangent operator's coefficients: the power series below
    :data:`~tendoscope.model.lie.SERIES_THRESHOLD`, the closed forms above
    (``h = (f'' - g)/t^2``)."""
    tangent_coeffs(t, f, g)
    t2 = t * t
    if t < SERIES_THRESHOLD:
        for i in range(4):
            c = _SF[i]
            acc = 0.0
            for k in range(c.shape[0] - 1, 1, -1):
                acc = acc * t2 + 2.0 * k * (2.0 * k - 2.0) * c[k]
            hc[i] = acc
        return
    s, co = math.sin(t), math.cos(t)
    for i in range(4):
        if i == 0:
            p, N, N1, N2 = 2, 4.0 - 4.0 * co - t * s, 3.0 * s - t * co, 2.0 * co + t * s
        elif i == 1:
            p, N, N1, N2 = 3, 4.0 * t - 5.0 * s + t * co, 4.0 - 4.0 * co - t * s, 3.0 * s - t * co
        elif i == 2:
            p, N, N1, N2 = 4, 2.0 - 2.0 * co - t * s, s - t * co, t * s
        else:
            p, N, N1, N2 = 5, 2.0 * t - 3.0 * s + t * co, 2.0 - 2.0 * co - t * s, s - t * co
        tp = t ** p
        fpp = 0.5 * (N2 / tp - 2.0 * p * N1 / (tp * t) + p * (p + 1.0) * N / (tp * t2))
        hc[i] = (fpp - g[i]) / t2


@njit(cache=True, inline="always", fastmath=FM)
def _magnus_z(x1, x2, P1, P2, hh, ch2, out, t1, t2):
    """``out = hh (P1 + P2) + ch2 (ad(x1) P2 - ad(x2) P1)`` (6, n): the Magnus twist's
    ``dOmega/dq`` at the strains ``x1, x2`` (``hh = h/2``), or with ``hh = 0`` and their rates
    its time derivatives (:func:`tendoscope.model._kernels.magnus_z_col` column by column;
    ``t1``, ``t2`` (6,) work)."""
    for j in range(P1.shape[1]):
        magnus_z_col(x1, x2, P1, P2, j, hh, ch2, out[:, j], t1, t2)


@njit(cache=True, fastmath=FM)
def kinematics2(q, qd, qdd, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, Jdd):
    """Node poses ``R`` (N, 3, 3), ``r`` (N, 3) [m], body Jacobians ``J`` (N, 6, n), ``Jd =
    dJ/dt`` along ``qd`` and ``Jdd = d2J/dt2`` along the motion ``(qd, qdd)`` (module
    docstring), exact for the discrete model (same Magnus step as
    :func:`tendoscope.model._kernels.kinematics`)."""
    n = q.shape[0]
    N = H.shape[0] + 1
    base_pose(R, r)
    J[0, :, :] = 0.0
    Jd[0, :, :] = 0.0
    Jdd[0, :, :] = 0.0
    xi1 = np.empty(6)
    xi2 = np.empty(6)
    p1 = np.empty(6)
    p2 = np.empty(6)
    a1 = np.empty(6)
    a2 = np.empty(6)
    tmp = np.empty(6)
    z6 = np.zeros(6)
    Om = np.empty(6)
    Omd = np.empty(6)
    Omdd = np.empty(6)
    s = np.empty(6)
    sd = np.empty(6)
    Rs = np.empty((3, 3))
    rs = np.empty(3)
    f = np.empty(4)
    g = np.empty(4)
    hc = np.empty(4)
    Z = np.empty((6, n))
    Zd = np.empty((6, n))
    Zdd = np.empty((6, n))
    S = np.empty((6, n))
    Sd = np.empty((6, n))
    Sdd = np.empty((6, n))
    U = np.empty((6, n))
    Ud = np.empty((6, n))
    V = np.empty((6, n))
    Y1 = np.empty((6, n))
    Y2 = np.empty((6, n))
    Y3 = np.empty((6, n))
    Hm = np.empty((6, 6))
    Hd = np.empty((6, 6))
    Hdd = np.empty((6, 6))
    T = np.empty((6, 6))
    Td = np.empty((6, 6))
    Tdd = np.empty((6, 6))
    M1 = np.empty((6, 6))
    for k in range(1, N):
        h = H[k - 1]
        P1 = Phi1[k - 1]
        P2 = Phi2[k - 1]
        theta = magnus_step(q, k, h, P1, P2, xs1[k - 1], xs2[k - 1], R, r, xi1, xi2, Om, Rs, rs, tmp)
        strain_pair(P1, P2, z6, z6, qd, p1, p2)
        strain_pair(P1, P2, z6, z6, qdd, a1, a2)
        ch2 = _ZC * h * h
        hh = 0.5 * h
        # Z = dOmega/dq and its time derivatives (Z is affine in q)
        _magnus_z(xi1, xi2, P1, P2, hh, ch2, Z, s, sd)     # s, sd: work here, set below
        _magnus_z(p1, p2, P1, P2, 0.0, ch2, Zd, s, sd)
        _magnus_z(a1, a2, P1, P2, 0.0, ch2, Zdd, s, sd)
        _mv(Z, qd, Omd)
        _mv(Zd, qd, Omdd)
        _mv(Z, qdd, tmp)
        for i in range(6):
            Omdd[i] += tmp[i]
        tangent_coeffs2(theta, f, g, hc)
        c1 = Om[0] * Omd[0] + Om[1] * Omd[1] + Om[2] * Omd[2]
        c2 = (Omd[0] * Omd[0] + Omd[1] * Omd[1] + Omd[2] * Omd[2]
              + Om[0] * Omdd[0] + Om[1] * Omdd[1] + Om[2] * Omdd[2])
        # Horner: H <- c I + ad(Om) H from H_4 = f_4 I; T = I + ad(Om) H_1; two time derivatives
        for i in range(6):
            for j in range(6):
                d = 1.0 if i == j else 0.0
                Hm[i, j] = f[3] * d
                Hd[i, j] = g[3] * c1 * d
                Hdd[i, j] = (hc[3] * c1 * c1 + g[3] * c2) * d
        for lev in range(2, -2, -1):
            if lev >= 0:
                cf, cfd, cfdd = f[lev], g[lev] * c1, hc[lev] * c1 * c1 + g[lev] * c2
            else:
                cf, cfd, cfdd = 1.0, 0.0, 0.0
            # Hdd' = cfdd I + ad(Omdd) H + 2 ad(Omd) Hd + ad(Om) Hdd
            ad_apply(Om, Hdd, Tdd)
            ad_apply(Omd, Hd, M1)
            for i in range(6):
                for j in range(6):
                    Tdd[i, j] += 2.0 * M1[i, j]
            ad_apply(Omdd, Hm, M1)
            for i in range(6):
                for j in range(6):
                    Tdd[i, j] += M1[i, j] + (cfdd if i == j else 0.0)
            # Hd' = cfd I + ad(Omd) H + ad(Om) Hd
            ad_apply(Om, Hd, Td)
            ad_apply(Omd, Hm, M1)
            for i in range(6):
                for j in range(6):
                    Td[i, j] += M1[i, j] + (cfd if i == j else 0.0)
            # H' = cf I + ad(Om) H
            ad_apply(Om, Hm, T)
            for i in range(6):
                T[i, i] += cf
            for i in range(6):
                for j in range(6):
                    Hm[i, j] = T[i, j]
                    Hd[i, j] = Td[i, j]
                    Hdd[i, j] = Tdd[i, j]
        # S = T Z, Sd = Td Z + T Zd, Sdd = Tdd Z + 2 Td Zd + T Zdd
        _mm(T, Z, S, 1.0, False)
        _mm(Td, Z, Sd, 1.0, False)
        _mm(T, Zd, Sd, 1.0, True)
        _mm(Tdd, Z, Sdd, 1.0, False)
        _mm(Td, Zd, Sdd, 2.0, True)
        _mm(T, Zdd, Sdd, 1.0, True)
        _mv(S, qd, s)
        _mv(Sd, qd, sd)
        _mv(S, qdd, tmp)
        for i in range(6):
            sd[i] += tmp[i]
        for i in range(6):
            for j in range(n):
                U[i, j] = J[k - 1, i, j] + S[i, j]
                Ud[i, j] = Jd[k - 1, i, j] + Sd[i, j]
        ad_apply(s, U, Y1)
        for i in range(6):
            for j in range(n):
                V[i, j] = Ud[i, j] - Y1[i, j]
        ad_apply(sd, U, Y1)
        ad_apply(s, Ud, Y2)
        ad_apply(s, V, Y3)
        for i in range(6):
            for j in range(n):
                Y1[i, j] = Jdd[k - 1, i, j] + Sdd[i, j] - Y1[i, j] - Y2[i, j] - Y3[i, j]
        Adinv_apply(Rs, rs, U, J[k])
        Adinv_apply(Rs, rs, V, Jd[k])
        Adinv_apply(Rs, rs, Y1, Jdd[k])


@njit(cache=True, inline="always", fastmath=FM)
def _adinvT_add(R, r, Y, out, c0, c):
    """``out[:, c0:c0+m] += c Ad_g^-T Y`` for ``Y`` (6, m), ``g = (R, r)``: a body wrench
    ``[a; b]`` to the spatial frame at the origin, ``[R a + r x R b; R b]``."""
    for j in range(Y.shape[1]):
        a0, a1, a2, b0, b1, b2 = Y[0, j], Y[1, j], Y[2, j], Y[3, j], Y[4, j], Y[5, j]
        f0 = R[0, 0] * b0 + R[0, 1] * b1 + R[0, 2] * b2
        f1 = R[1, 0] * b0 + R[1, 1] * b1 + R[1, 2] * b2
        f2 = R[2, 0] * b0 + R[2, 1] * b1 + R[2, 2] * b2
        m0 = R[0, 0] * a0 + R[0, 1] * a1 + R[0, 2] * a2 + r[1] * f2 - r[2] * f1
        m1 = R[1, 0] * a0 + R[1, 1] * a1 + R[1, 2] * a2 + r[2] * f0 - r[0] * f2
        m2 = R[2, 0] * a0 + R[2, 1] * a1 + R[2, 2] * a2 + r[0] * f1 - r[1] * f0
        out[0, c0 + j] += c * m0
        out[1, c0 + j] += c * m1
        out[2, c0 + j] += c * m2
        out[3, c0 + j] += c * f0
        out[4, c0 + j] += c * f1
        out[5, c0 + j] += c * f2


@njit(cache=True, inline="always", fastmath=FM)
def _gyro(mu, eta, Ap, X, Y1, Y2):
    """``Y1 = A(p) X + ad(eta)^T (mu X)`` (6, m), the derivative of the gyroscopic wrench
    ``ad(eta)^T p`` (``p = mu eta``, ``Ap = A(p)``) along ``d eta = X`` (``Y2`` work)."""
    for i in range(6):
        for j in range(X.shape[1]):
            Y1[i, j] = mu[i] * X[i, j]
    adT_apply(eta, Y1, Y2)
    _mm(Ap, X, Y1, 1.0, False)
    for i in range(6):
        for j in range(X.shape[1]):
            Y1[i, j] += Y2[i, j]


@njit(cache=True, fastmath=FM)
def _node_inertial(mu, eta, al, Jk, Jdk, Peta, Pal, B, dB, dBv, Y1, Y2, Ap, tmp):
    """The inertial body wrench ``B = mu al - ad(eta)^T mu eta`` (6,) of one node of diagonal
    inertia ``mu`` (6,), its ``dB/dq`` at fixed ``qdd`` (``mu Pal - A(p) Peta - ad(eta)^T (mu
    Peta)``, ``p = mu eta``) and ``dB/dqd`` (``mu (Jd + Peta) - A(p) J - ad(eta)^T (mu J)``),
    from ``Peta = d eta/dq`` and ``Pal = d al/dq`` (module docstring)."""
    n = Jk.shape[1]
    pm = np.empty(6)
    for i in range(6):
        pm[i] = mu[i] * eta[i]
    adT_apply(eta, pm.reshape(6, 1), tmp.reshape(6, 1))
    for i in range(6):
        B[i] = mu[i] * al[i] - tmp[i]
    _coad(pm, Ap)
    _gyro(mu, eta, Ap, Peta, Y1, Y2)
    for i in range(6):
        for j in range(n):
            dB[i, j] = mu[i] * Pal[i, j] - Y1[i, j]
    _gyro(mu, eta, Ap, Jk, Y1, Y2)
    for i in range(6):
        for j in range(n):
            dBv[i, j] = mu[i] * (Jdk[i, j] + Peta[i, j]) - Y1[i, j]


@njit(cache=True, fastmath=FM)
def inertial_wrench_terms(rates, q, qd, qdd, u_e, has_grav, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd,
                          Jdd, Wm, Msm, grav, pl_idx, pl_wrench, pl_spatial, F, dF, Hx, Wa, M, Cv, Wb):
    """The node wrenches and the partial derivatives of the base wrench at ``(q, qd)`` and the
    accelerations ``qdd`` (module docstring). One node inertia ``mu_k = Wm_k Msm_k`` (the
    model's lumped one: rod and spacer disks) for the dynamics and the balance alike.
    Writes ``F`` (N, 6) the body wrenches ``w_k = E_k - B_k``, ``dF`` (N, 6, n) their
    ``d/dq`` at fixed ``qdd``; ``Hx`` (6, 2n)
    the base wrench's partial ``d/d[q, qd]`` at fixed ``qdd``; ``Wa`` (6, n) its ``d/dqdd``;
    ``M`` (n, n) the mass matrix ``sum J^T mu J``; ``Cv`` (n, n) ``d(M qdd + C qd)/dqd``; ``Wb``
    (6,) the base wrench ``sum Ad^-T w_k`` (rod on base, spatial frame, about the origin, rows
    ``[moment; force]``; no tendon terms). The loads as
    :func:`tendoscope.model._wrench_kernels.load_wrenches`. ``R, r, J, Jd, Jdd`` are written
    (:func:`kinematics2`). ``rates`` false: the quasi-static balance (``qd``, ``qdd`` not read;
    only ``R, r, J``, the loads' wrenches, ``Hx`` and ``Wb`` are written)."""
    n = q.shape[0]
    N = Wm.shape[0]
    if rates:
        kinematics2(q, qd, qdd, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, Jdd)
    else:
        kinematics(q, np.zeros(n), H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, True, False)
    F[:, :] = 0.0
    dF[:, :, :] = 0.0
    Hx[:, :] = 0.0
    Wa[:, :] = 0.0
    M[:, :] = 0.0
    Cv[:, :] = 0.0
    Wb[:] = 0.0
    load_wrenches(u_e, has_grav, R, J, Wm, Msm, grav, pl_idx, pl_wrench, pl_spatial, F, dF)
    mu = np.empty(6)
    eta = np.empty(6)
    al = np.empty(6)
    B = np.empty(6)
    tmp = np.empty(6)
    Ap = np.empty((6, 6))
    Peta = np.empty((6, n))
    Pal = np.empty((6, n))
    muJ = np.empty((6, n))
    Y1 = np.empty((6, n))
    Y2 = np.empty((6, n))
    dB = np.empty((6, n))
    dBv = np.empty((6, n))
    for k in range(N):
        Jk = J[k]
        Jdk = Jd[k]
        nz = False
        for i in range(6):
            mu[i] = Wm[k] * Msm[k, i]
            if mu[i] != 0.0:
                nz = True
        if rates and nz and k > 0:
            _mv(Jk, qd, eta)
            _mv(Jk, qdd, al)
            _mv(Jdk, qd, tmp)
            for i in range(6):
                al[i] += tmp[i]
            # Peta = Jd + ad(eta) J;  Pal = Jdd + ad(al) J + ad(eta) Jd
            ad_apply(eta, Jk, Y1)
            ad_apply(al, Jk, Y2)
            for i in range(6):
                for j in range(n):
                    Peta[i, j] = Jdk[i, j] + Y1[i, j]
                    Pal[i, j] = Jdd[k, i, j] + Y2[i, j]
            ad_apply(eta, Jdk, Y2)
            for i in range(6):
                for j in range(n):
                    Pal[i, j] += Y2[i, j]
            _node_inertial(mu, eta, al, Jk, Jdk, Peta, Pal, B, dB, dBv, Y1, Y2, Ap, tmp)
            for i in range(6):
                F[k, i] -= B[i]
                for j in range(n):
                    dF[k, i, j] -= dB[i, j]
                    muJ[i, j] = mu[i] * Jk[i, j]
            for a in range(n):
                for b in range(n):
                    am = 0.0
                    ac = 0.0
                    for i in range(6):
                        am += Jk[i, a] * muJ[i, b]
                        ac += Jk[i, a] * dBv[i, b]
                    M[a, b] += am
                    Cv[a, b] += ac
            _adinvT_add(R[k], r[k], muJ, Wa, 0, -1.0)
            _adinvT_add(R[k], r[k], dBv, Hx, n, -1.0)
        # d(Ad^-T w)/dq = Ad^-T (dw/dq - A(w) J)
        _coad(F[k], Ap)
        _mm(Ap, Jk, Y1, 1.0, False)
        for i in range(6):
            for j in range(n):
                Y1[i, j] = dF[k, i, j] - Y1[i, j]
        _adinvT_add(R[k], r[k], Y1, Hx, 0, 1.0)
        _adinvT_add(R[k], r[k], F[k].reshape(6, 1), Wb.reshape(6, 1), 0, 1.0)
