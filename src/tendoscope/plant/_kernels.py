"""Compiled time stepping of the independent plant (see :mod:`tendoscope.plant.rod`).

Array layout follows PyElastica: vectors are ``(3, n)``, frames ``(3, 3, n)`` with the rows
of ``Q[:, :, k]`` the directors ``d1, d2, d3`` of element ``k`` in spatial coordinates
(``Q v`` maps a spatial vector to material components). ``n`` elements, ``n + 1`` nodes,
``n - 1`` interior (Voronoi) nodes.

Nothing here imports tendoscope's model: the strain measures, the internal forces and the
Verlet step are PyElastica's own kernels (``elastica.rod.cosserat_rod``,
``elastica._calculus``, ``elastica._linalg``, ``elastica._rotations``) with two additions:
the Kelvin-Voigt strain-rate stresses and the linear constitutive law option.
"""

from __future__ import annotations

import math

import numpy as np
from elastica._calculus import difference_kernel, quadrature_kernel
from elastica._linalg import _batch_cross, _batch_matmul, _batch_matvec
from elastica._rotations import _get_rotation_matrix
from elastica.rod.cosserat_rod import (
    _compute_bending_twist_strains,
    _compute_dilatation_rate,
    _compute_shear_stretch_strains,
)
from numba import njit

from tendoscope.plant.friction import update_states

LAW_NATIVE = 0
LAW_LINEAR = 1


@njit(cache=True)
def _log_so3(R):
    """Rotation vector ``w`` with ``R = exp([w]x)`` (angle < pi)."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    th = math.acos(c)
    v0 = 0.5 * (R[2, 1] - R[1, 2])
    v1 = 0.5 * (R[0, 2] - R[2, 0])
    v2 = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sin(th)
    f = 1.0 if th < 1e-7 else th / s
    return np.array([v0 * f, v1 * f, v2 * f])


@njit(cache=True)
def _exp_so3(w):
    th = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    K = np.zeros((3, 3))
    K[0, 1], K[0, 2], K[1, 2] = -w[2], w[1], -w[0]
    K[1, 0], K[2, 0], K[2, 1] = w[2], -w[1], w[0]
    if th < 1e-9:
        return np.eye(3) + K
    a = math.sin(th) / th
    b = (1.0 - math.cos(th)) / (th * th)
    return np.eye(3) + a * K + b * (K @ K)


@njit(cache=True)
def node_frames(Q, nodes, out):
    """Frames (lab -> material) at the nodes ``nodes``: node 0 the base element's frame,
    interior node k the half-way rotation between elements k-1 and k, the tip node the
    last element's frame extrapolated by half the last relative rotation."""
    n = Q.shape[2]
    for j in range(nodes.shape[0]):
        k = nodes[j]
        if k == 0:
            out[:, :, j] = Q[:, :, 0]
            continue
        if k < n:
            a, b = k - 1, k
        else:
            a, b = n - 2, n - 1
        Qa = np.ascontiguousarray(Q[:, :, a])
        Qb = np.ascontiguousarray(Q[:, :, b])
        w = _log_so3(Qb @ Qa.T)
        ref = Qa if k < n else Qb
        out[:, :, j] = _exp_so3(0.5 * w) @ ref


@njit(cache=True)
def tendon_geometry(x, Q, nodes, d, p0, frames, P):
    """Contact points ``P`` (nd+1, 3) [m]: row 0 the base hole ``p0``, row j+1 the hole
    ``d[j] = (y, z)`` (local frame) at node ``nodes[j]``. Returns the length [m]."""
    node_frames(Q, nodes, frames)
    P[0, :] = p0
    length = 0.0
    for j in range(nodes.shape[0]):
        k = nodes[j]
        for a in range(3):
            P[j + 1, a] = x[a, k] + frames[0, a, j] * d[j, 0] + frames[1, a, j] * d[j, 1]
        s = 0.0
        for a in range(3):
            s += (P[j + 1, a] - P[j, a]) ** 2
        length += math.sqrt(s)
    return length


@njit(cache=True)
def apply_tendon(x, Q, nodes, d, p0, mu, T, frames, P, F, C, s=None):
    """Add the forces ``F`` (3, n+1) [N, spatial] and couples ``C`` (3, n) [N*m, material
    frames] of one tendon at tension ``T`` [N]: straight chords between the holes, force
    ``T_{i-1} v_L + T_i v_R`` at each hole (paper eq. 24, ``v`` pointing away from the
    hole), chord tensions ``T_j = T exp(-mu sum_{m<=j} phi_m)`` with ``phi`` the angle
    between consecutive chords (eq. 23; the same law as :mod:`tendoscope.model.disks`);
    with friction states ``s`` (nd,) per hole row (:mod:`tendoscope.plant.friction`) the
    exponent is ``-mu sum s_m phi_m``.
    The moment of a hole force about its node goes to the adjacent element(s).
    Returns the tendon length [m]."""
    nd = nodes.shape[0]
    n = Q.shape[2]
    length = tendon_geometry(x, Q, nodes, d, p0, frames, P)
    e = np.empty((nd, 3))
    for j in range(nd):
        c = 0.0
        for a in range(3):
            e[j, a] = P[j + 1, a] - P[j, a]
            c += e[j, a] ** 2
        c = math.sqrt(c)
        for a in range(3):
            e[j, a] /= c
    tens = np.empty(nd)
    tens[0] = T
    acc = 0.0
    for j in range(nd - 1):
        a0, a1, a2 = e[j, 0], e[j, 1], e[j, 2]
        b0, b1, b2 = e[j + 1, 0], e[j + 1, 1], e[j + 1, 2]
        x0 = a1 * b2 - a2 * b1
        x1 = a2 * b0 - a0 * b2
        x2 = a0 * b1 - a1 * b0
        ph = math.atan2(math.sqrt(x0 * x0 + x1 * x1 + x2 * x2), a0 * b0 + a1 * b1 + a2 * b2)
        acc += ph if s is None else s[j] * ph
        tens[j + 1] = T * math.exp(-mu * acc)
    f = np.empty(3)
    m = np.empty(3)
    for j in range(nd):
        k = nodes[j]
        for a in range(3):
            f[a] = -tens[j] * e[j, a]
            if j + 1 < nd:
                f[a] += tens[j + 1] * e[j + 1, a]
            F[a, k] += f[a]
        # lever arm (spatial) from the node to the hole
        l0 = P[j + 1, 0] - x[0, k]
        l1 = P[j + 1, 1] - x[1, k]
        l2 = P[j + 1, 2] - x[2, k]
        m[0] = l1 * f[2] - l2 * f[1]
        m[1] = l2 * f[0] - l0 * f[2]
        m[2] = l0 * f[1] - l1 * f[0]
        if k >= n:
            for a in range(3):
                C[a, n - 1] += Q[a, 0, n - 1] * m[0] + Q[a, 1, n - 1] * m[1] + Q[a, 2, n - 1] * m[2]
        else:
            for el in (k - 1, k):
                for a in range(3):
                    C[a, el] += 0.5 * (Q[a, 0, el] * m[0] + Q[a, 1, el] * m[1] + Q[a, 2, el] * m[2])
    return length


@njit(cache=True)
def internal_forces(law, x, v, Q, omega, volume, lengths, tangents, radius, rest_lengths,
                    rest_vor, dil, vdil, dil_rate, sigma, rest_sigma, S, kappa, rest_kappa, B,
                    Dsig, Dkap, sig_prev, kap_prev, inv_dt, J, Fint, Tint):
    """Internal forces ``Fint`` (3, n+1) and torques ``Tint`` (3, n) of the discrete
    Cosserat rod (Gazzola et al. 2018, as in ``elastica.rod.cosserat_rod``), with the
    stresses ``n = S (sigma - sigma0) + Dsig sigma_dot`` and
    ``m = B (kappa - kappa0) + Dkap kappa_dot`` (Kelvin-Voigt; the rates are the strain
    changes since the previous call divided by its time step, ``inv_dt = 1/dt``; 0 on the
    first call. With position Verlet the strain change between two force evaluations is
    exactly the one the velocities of the step produce).

    ``law``: :data:`LAW_NATIVE` PyElastica's law (force ``Q^T n / e``, couple
    ``m / e_v^3``, inertia ``J / e``); :data:`LAW_LINEAR` tendoscope's linear law (no
    stretch factors: the section stiffness does not follow the stretch).
    """
    _compute_shear_stretch_strains(x, volume, lengths, tangents, radius, rest_lengths,
                                   rest_vor, dil, vdil, Q, sigma)
    _compute_bending_twist_strains(Q, rest_vor, kappa)
    n = sigma.shape[1]
    nv = kappa.shape[1]
    ns = np.empty((3, n))
    mc = np.empty((3, nv))
    for i in range(3):
        for k in range(n):
            rate = (sigma[i, k] - sig_prev[i, k]) * inv_dt
            sig_prev[i, k] = sigma[i, k]
            ns[i, k] = S[i, i, k] * (sigma[i, k] - rest_sigma[i, k]) + Dsig[i, k] * rate
        for k in range(nv):
            rate = (kappa[i, k] - kap_prev[i, k]) * inv_dt
            kap_prev[i, k] = kappa[i, k]
            mc[i, k] = B[i, i, k] * (kappa[i, k] - rest_kappa[i, k]) + Dkap[i, k] * rate
    # Q^T n (/ e)
    qn = np.zeros((3, n))
    for i in range(3):
        for j in range(3):
            for k in range(n):
                qn[i, k] += Q[j, i, k] * ns[j, k]
    if law == LAW_NATIVE:
        for i in range(3):
            for k in range(n):
                qn[i, k] /= dil[k]
    Fint[:] = difference_kernel(qn)
    if law == LAW_NATIVE:
        inv3 = 1.0 / vdil**3
    else:
        inv3 = np.ones(nv)
    bend2 = difference_kernel(mc * inv3)
    bend3 = quadrature_kernel(_batch_cross(kappa, mc) * rest_vor * inv3)
    qt = _batch_matvec(Q, tangents)
    if law == LAW_LINEAR:
        qt = qt * dil           # e Q t = Q dr/dX
    shear = _batch_cross(qt, ns) * rest_lengths
    Jw = _batch_matvec(J, omega)
    if law == LAW_NATIVE:
        Jw = Jw / dil
    lagr = _batch_cross(Jw, omega)
    for i in range(3):
        for k in range(n):
            Tint[i, k] = bend2[i, k] + bend3[i, k] + shear[i, k] + lagr[i, k]
    if law == LAW_NATIVE:
        _compute_dilatation_rate(x, v, lengths, rest_lengths, dil_rate)
        for i in range(3):
            for k in range(n):
                Tint[i, k] += Jw[i, k] * dil_rate[k] / dil[k]


@njit(cache=True)
def kinematic_half(h, x, Q, v, omega, Q0, xfix):
    """Half kinematic step of position Verlet with the base clamp: nodes 0 and 1 at
    ``xfix`` (the ghost element inside the base and the origin), element 0 frame ``Q0``."""
    for i in range(3):
        for k in range(x.shape[1]):
            x[i, k] += h * v[i, k]
    R = _get_rotation_matrix(h, omega)
    Q[:] = _batch_matmul(R, Q)
    for i in range(3):
        x[i, 0] = xfix[i, 0]
        x[i, 1] = xfix[i, 1]
        for j in range(3):
            Q[i, j, 0] = Q0[i, j]


@njit(cache=True)
def advance(nsteps, dt, T0, T1, law, vdamp, x, Q, v, omega, Q0, xfix, mass, J, Jinv, volume, lengths,
            tangents, radius, rest_lengths, rest_vor, dil, vdil, dil_rate, sigma, rest_sigma, S,
            kappa, rest_kappa, B, Dsig, Dkap, sig_prev, kap_prev, started, Fext, Mnode,
            t_start, t_nodes, t_d, t_p0, t_mu, frames, P, Fint, Tint, F, C, lengths_out,
            t_delta, t_s, t_L):
    """``nsteps`` position-Verlet steps of size ``dt`` [s]. Tendon ``i`` has tension
    ``T0[i] + (T1[i] - T0[i]) s`` [N] with ``s`` going linearly from 0 to 1 over the steps;
    ``Fext`` (3, n+1) constant nodal forces [N, spatial], ``Mnode`` (3, n+1) constant nodal
    moments [N*m, spatial]; ``vdamp`` [1/s] an optional velocity damping (0 for the
    physical dynamics; used only to relax to equilibrium). Tendon ``i`` uses the rows
    ``t_start[i]:t_start[i+1]`` of ``t_nodes``/``t_d`` (and of its friction states ``t_s``
    and distal lengths ``t_L``, updated after every step from the new hole positions when
    its pre-sliding length ``t_delta[i] > 0``, :mod:`tendoscope.plant.friction`). Writes the
    tendon lengths [m] at the end of the steps into ``lengths_out``."""
    n = Q.shape[2]
    nt = t_mu.shape[0]
    fac = math.exp(-vdamp * dt)
    for step in range(nsteps):
        s = (step + 0.5) / nsteps
        kinematic_half(0.5 * dt, x, Q, v, omega, Q0, xfix)
        inv_dt = 1.0 / dt if started[0] else 0.0
        started[0] = True
        internal_forces(law, x, v, Q, omega, volume, lengths, tangents, radius, rest_lengths,
                        rest_vor, dil, vdil, dil_rate, sigma, rest_sigma, S, kappa, rest_kappa,
                        B, Dsig, Dkap, sig_prev, kap_prev, inv_dt, J, Fint, Tint)
        F[:] = Fext
        C[:] = 0.0
        for k in range(n + 1):
            m0, m1, m2 = Mnode[0, k], Mnode[1, k], Mnode[2, k]
            if m0 == 0.0 and m1 == 0.0 and m2 == 0.0:
                continue
            if k == n:
                for a in range(3):
                    C[a, n - 1] += Q[a, 0, n - 1] * m0 + Q[a, 1, n - 1] * m1 + Q[a, 2, n - 1] * m2
            elif k > 0:
                for el in (k - 1, k):
                    for a in range(3):
                        C[a, el] += 0.5 * (Q[a, 0, el] * m0 + Q[a, 1, el] * m1 + Q[a, 2, el] * m2)
        for i in range(nt):
            a, b = t_start[i], t_start[i + 1]
            T = T0[i] + (T1[i] - T0[i]) * s
            lengths_out[i] = apply_tendon(x, Q, t_nodes[a:b], t_d[a:b], t_p0[i], t_mu[i], T,
                                          frames[:, :, a:b], P[a + i:b + i + 1], F, C, t_s[a:b])
            update_states(P[a + i:b + i + 1], b - a, t_delta[i], t_s[a:b], t_L[a:b])
        for i in range(3):
            for k in range(n + 1):
                v[i, k] = fac * (v[i, k] + dt * (Fint[i, k] + F[i, k]) / mass[k])
        for k in range(n):
            sc = dil[k] if law == LAW_NATIVE else 1.0
            for i in range(3):
                acc = 0.0
                for j in range(3):
                    acc += Jinv[i, j, k] * (Tint[j, k] + C[j, k])
                omega[i, k] = fac * (omega[i, k] + dt * sc * acc)
        for i in range(3):
            v[i, 0] = 0.0
            v[i, 1] = 0.0
            omega[i, 0] = 0.0
        kinematic_half(0.5 * dt, x, Q, v, omega, Q0, xfix)
    # tendon lengths at the final configuration
    for i in range(nt):
        a, b = t_start[i], t_start[i + 1]
        lengths_out[i] = tendon_geometry(x, Q, t_nodes[a:b], t_d[a:b], t_p0[i],
                                         frames[:, :, a:b], P[a + i:b + i + 1])
