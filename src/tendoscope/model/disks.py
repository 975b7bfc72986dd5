"""Disk-guided tendons with capstan friction (paper Section V.A, eqs. 23-26).

A :class:`~tendoscope.model.robot.DiskTendon` leaves the actuator through the base-plate hole
(``X = 0``, local offset ``base_offset``), runs in straight chords through the holes of
the guide disks at arc lengths ``X_1 < ... < X_nd`` (local offsets ``d_i = [0, y_i, z_i]``)
and is anchored at the last disk. :class:`DiskRouting` turns the node poses of a
:class:`~tendoscope.model.gvs.GVSModel` into the tendon's column of ``Ba`` and its length
change ``y_a``.

Geometry
--------
Contact points (spatial frame) ``p_0 = r(0) + R(0) d_0`` (base hole) and
``p_i = r(X_i) + R(X_i) d_i``; chords ``c_j = |p_{j+1} - p_j|`` with unit vectors
``e_j = (p_{j+1} - p_j) / c_j``, ``j = 0 .. nd-1`` (chord ``j`` ends at disk ``j+1``).
Tendon length ``l = sum_j c_j``; ``y_a = l(q) - l_rest`` [m], ``l_rest`` from the straight
rod (``r(X) = [X, 0, 0]``, ``R = I``); ``y_a < 0`` when the tendon is reeled in.

At disk ``i`` the unit vectors pointing *away from the disk* toward its neighbouring
contacts are ``v_L = -e_{i-1}`` (toward the actuator) and ``v_R = e_i`` (toward the
anchor). Wrap angle of an intermediate disk (eq. 23)::

    phi_i = acos(-v_L . v_R) = angle between e_{i-1} and e_i  (0 for a straight tendon)

evaluated as ``atan2(|e_{i-1} x e_i|, e_{i-1} . e_i)``: the same number as the clipped
``acos``, but accurate to machine precision for the small angles of a nearly straight
rod (``acos(1 - eps)`` loses half the digits, which would spoil finite-difference
Jacobians of ``Ba``).

Tension and forces (sign conventions)
-------------------------------------
``u_a`` is the actuator force, negative when pulling; tension ``T = -u_a >= 0``. The
tension in chord ``j`` is (capstan, eq. 23, friction opposing the tendon sliding toward
the actuator)::

    T_j = T exp(-mu sum_{m=1}^{j} phi_m),     T_0 = T (first chord, from the base hole).

A pulled tendon pulls each disk toward its neighbouring contacts, so the force *on the
rod* at disk ``i`` (eq. 24 with vectors pointing away from the disk) is::

    f_i = T_{i-1} v_L + T_i v_R          (intermediate disks)
    f_nd = T_{nd-1} v_L                  (anchor disk)

(the paper's eq. 24 writes ``v_L u_{a,i} + v_R u_{a,i+1}`` with ``u < 0``, i.e. with
its ``v`` pointing toward the disk). It is pulled into the local frame, ``R_i^T f_i``,
and applied at the hole: wrench about the centre line ``F_i = [d_i x f_loc; f_loc]``
(eq. 25), generalised force ``sum_i J(X_i)^T F_i`` (eq. 26). The base-hole force acts on
the clamped base (``J(0) = 0``) and does not enter. Since everything is linear in
``T = -u_a``, the column ``Ba`` returned by :meth:`DiskRouting.evaluate` is the
generalised force for ``u_a = +1`` (tension ``-1``), and the generalised force is
``Ba u_a`` -- the same convention as the continuous tendons of :mod:`tendoscope.model.gvs`.

Virtual work and power balance
------------------------------
With ``mu = 0`` all chord tensions equal ``T`` and the virtual work of the tendon on the
rod is ``-T dl``, hence ``d y_a / d q = Ba^T`` exactly (as for continuous tendons).

With ``mu > 0`` ``Ba`` is not a gradient. Let ``L_i = sum_{j >= i} c_j`` be the tendon
length between disk ``i`` and the anchor (``L_0 = l``) and
``w_i = -dL_i/dt`` the speed at which the tendon slides through disk ``i`` toward the
actuator (``w_0 = -dy_a/dt`` is the reel-in speed, ``w_nd = 0`` at the anchor). Summing
``f_i . dp_i/dt`` chord by chord gives the exact identity, for any ``q``, ``qdot``, ``mu``::

    T (-dy_a/dt)  -  (Ba u_a)^T qdot  =  sum_{i=1}^{nd-1} (T_{i-1} - T_i) w_i
    [actuator power]  [power into the rod]   [power dissipated by friction at the disks]

with ``(Ba u_a)^T qdot = -T Ba^T qdot``. The capstan drop ``T_{i-1} - T_i =
T_{i-1} (1 - exp(-mu phi_i)) >= 0``, so the dissipation is non-negative -- the actuator
power exceeds the power delivered to the rod -- whenever the tendon slides toward the
actuator at every intermediate disk (``w_i >= 0``: reeling in / loading), which is the
regime in which the one-directional capstan law of eq. 23 is physical. When the tendon
slides the other way (unloading) the friction would reverse; this model, like the
paper's, does not switch direction, and the identity then shows a negative
"dissipation". ``tests/test_disks.py`` checks the identity and its sign; the hysteretic
law (:mod:`tendoscope.model.friction`) reverses the friction with the sliding, and its
dissipation is non-negative in both directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from tendoscope.errors import InputError
from tendoscope.model.friction import contact_points
from tendoscope.model.tendons import DiskTendon

if TYPE_CHECKING:
    from tendoscope.model.robot import Rod


@dataclass
class DiskState:
    """Full disk-routing evaluation at one configuration (for a tension ``T`` [N]).

    Attributes
    ----------
    contacts : (nd+1, 3) contact points [m], spatial frame; row 0 is the base hole.
    chord : (nd,) chord lengths [m]; chord ``j`` runs from ``contacts[j]`` to ``contacts[j+1]``.
    e : (nd, 3) chord unit vectors (toward the anchor).
    phi : (nd-1,) wrap angles [rad] of the intermediate disks 1..nd-1.
    tension : (nd,) chord tensions [N] (``tension[0] = T``).
    force : (nd, 3) force on the rod at each disk [N], spatial frame.
    force_local : (nd, 3) the same in each disk's local frame.
    wrench : (nd, 6) ``[d x f_loc; f_loc]`` about the centre line [N*m; N].
    Ba : (n,) generalised force per unit ``u_a`` (tension -1) [m or m*rad per unit q].
    y_a : tendon length change [m] (deformed minus rest).
    length : tendon length [m] from the base hole to the anchor.
    """

    contacts: np.ndarray
    chord: np.ndarray
    e: np.ndarray
    phi: np.ndarray
    tension: np.ndarray
    force: np.ndarray
    force_local: np.ndarray
    wrench: np.ndarray
    Ba: np.ndarray | None
    y_a: float
    length: float


class DiskRouting:
    """Numerics of one :class:`~tendoscope.model.robot.DiskTendon` on a model grid.

    Parameters
    ----------
    tendon : DiskTendon
    Xn : (N,) sorted node arc lengths [m] of the model; node 0 must be ``X = 0`` and
        every disk ``X_i`` must be a node.
    rod : Rod
    """

    def __init__(self, tendon: DiskTendon, Xn, rod: Rod):
        Xn = np.asarray(Xn, dtype=float)
        L = rod.L
        if Xn.ndim != 1 or len(Xn) < 2 or abs(Xn[0]) > 1e-12 * L:
            raise InputError("disk_routing.Xn", Xn[:3], "sorted node arc lengths starting at X = 0")
        X = np.asarray(tendon.X, dtype=float)
        idx = np.searchsorted(Xn, X)
        idx = np.clip(idx, 0, len(Xn) - 1)
        # nearest node (searchsorted may point just past a node equal up to round-off)
        lo = np.clip(idx - 1, 0, len(Xn) - 1)
        idx = np.where(np.abs(Xn[lo] - X) < np.abs(Xn[idx] - X), lo, idx)
        bad = np.abs(Xn[idx] - X) > 1e-9 * L
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(f"disk_tendon.X[{i}]", X[i], "a disk arc length that is a model node")
        if np.any(idx == 0):
            raise InputError("disk_tendon.X", X, "disks at X > 0 (X = 0 is the base hole)")
        self.tendon = tendon
        self.mu = float(tendon.mu)
        self.nd = len(X)
        # friction states of the intermediate disks (tendoscope.model.friction): 1 is the
        # capstan law; a hysteretic tendon's states are set by FrictionStates
        self.s = np.ones(max(self.nd - 1, 0))
        self.X = X
        self.idx = idx.astype(np.int64)
        d = np.zeros((self.nd, 3))
        d[:, 1:] = np.asarray(tendon.offsets, dtype=float)
        self.d = d                                            # (nd, 3) local hole offsets [m]
        self.d0 = np.array([0.0, *tendon.base_offset])        # base hole offset [m]
        # rest geometry: straight rod r(X) = [X, 0, 0], R = I
        pts = np.vstack([self.d0, d + np.stack([X, 0 * X, 0 * X], axis=1)])
        # tendon length [m] from the base hole to the anchor on the straight rod
        self.rest_length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))

    # ------------------------------------------------------------------ geometry

    def contacts(self, R, r):
        """Contact points ``(nd+1, 3)`` [m] in the spatial frame (row 0: base hole)."""
        Ri = R[self.idx]
        P = r[self.idx] + np.einsum("kij,kj->ki", Ri, self.d)
        p0 = r[0] + R[0] @ self.d0
        return np.vstack([p0[None, :], P])

    def length(self, R, r) -> float:
        """Tendon length [m] (sum of straight chords) at node poses ``R``, ``r``."""
        return float(np.sum(np.linalg.norm(np.diff(self.contacts(R, r), axis=0), axis=1)))

    # ------------------------------------------------------------------ evaluation

    def evaluate_full(self, R, r, J=None, T: float = 1.0) -> DiskState:
        """Everything at node rotations ``R`` (N,3,3), positions ``r`` (N,3) [m] and body
        Jacobians ``J`` (N,6,n) (optional: without it ``Ba`` is ``None``); forces,
        tensions and wrenches for tension ``T`` [N] (``Ba`` is always per unit ``u_a``)."""
        Ri = R[self.idx]
        pts = self.contacts(R, r)
        seg = pts[1:] - pts[:-1]                               # (nd, 3)
        c = np.sqrt(np.einsum("ki,ki->k", seg, seg))
        e = seg / c[:, None]
        a, b = e[:-1], e[1:]
        # phi = acos(-v_L . v_R) with v_L = -e_{i-1}, v_R = e_i, computed stably
        phi = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ki,ki->k", a, b))
        tens = np.empty(self.nd)
        tens[0] = 1.0
        if self.nd > 1:
            tens[1:] = np.exp(-self.mu * np.cumsum(self.s * phi))
        # unit-tension forces on the rod: T_{i-1} v_L + T_i v_R, v_L = -e_{i-1}, v_R = e_i
        f = -tens[:, None] * e
        f[:-1] += tens[1:, None] * e[1:]
        fl = np.einsum("kji,kj->ki", Ri, f)                    # R^T f
        w = np.concatenate([np.cross(self.d, fl), fl], axis=1)  # (nd, 6)
        Ba = None
        if J is not None:
            Ba = -np.einsum("kij,ki->j", J[self.idx], w)       # u_a = +1  <=>  T = -1
        length = float(np.sum(c))
        T = float(T)
        return DiskState(pts, c, e, phi, T * tens, T * f, T * fl, T * w, Ba,
                         length - self.rest_length, length)

    def evaluate(self, R, r, J):
        """``(Ba_col (n,), y_a)``: generalised force per unit actuator force ``u_a`` and the
        length change [m] (deformed minus rest) at node poses ``R``, ``r`` and body Jacobians
        ``J`` (twist ``[omega; v]``, wrench ``[moment; force]``).

        Same numbers as :meth:`evaluate_full` (compiled kernel, a few microseconds)."""
        Ba = np.zeros(J.shape[2])
        length = _disk_kernel(R, r, J, self.idx, self.d, self.d0, self.mu, self.s, Ba)
        return Ba, length - self.rest_length

    def add_wrenches(self, R, r, J, u: float, F, dF):
        """Add this tendon's body wrenches at actuator force ``u`` [N] to ``F`` (N, 6) and their
        exact derivatives ``d/dq`` to ``dF`` (N, 6, n) (:func:`disk_wrench_jacobian`)."""
        disk_wrench_jacobian(R, r, J, self.idx, self.d, self.d0, self.mu, self.s, float(u), F, dF)

    def length_gradient(self, R, r, J):
        """Exact ``d y_a/dq`` (n,) at the node poses: ``sum_j e_j . d(p_{j+1} - p_j)/dq``,
        which is the frictionless ``Ba`` (all chord tensions equal: the virtual work of the
        module docstring). With ``mu > 0`` it differs from ``Ba^T``."""
        g = np.zeros(J.shape[2])
        _disk_kernel(R, r, J, self.idx, self.d, self.d0, 0.0, self.s, g)
        return g


@njit(cache=True)
def _disk_kernel(R, r, J, idx, d, d0, mu, s, Ba):
    """Compiled :meth:`DiskRouting.evaluate`: writes ``Ba`` (n,), returns the length [m].
    ``s`` (nd-1,): friction states of the intermediate disks (1: capstan)."""
    nd = idx.shape[0]
    n = J.shape[2]
    P = np.empty((nd + 1, 3))
    contact_points(R, r, idx, d, d0, P)
    e = np.empty((nd, 3))
    length = 0.0
    for k in range(nd):
        s0 = P[k + 1, 0] - P[k, 0]
        s1 = P[k + 1, 1] - P[k, 1]
        s2 = P[k + 1, 2] - P[k, 2]
        c = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        length += c
        e[k, 0], e[k, 1], e[k, 2] = s0 / c, s1 / c, s2 / c
    tens = np.empty(nd)
    tens[0] = 1.0
    acc = 0.0
    for k in range(nd - 1):
        a0, a1, a2 = e[k, 0], e[k, 1], e[k, 2]
        b0, b1, b2 = e[k + 1, 0], e[k + 1, 1], e[k + 1, 2]
        x0 = a1 * b2 - a2 * b1
        x1 = a2 * b0 - a0 * b2
        x2 = a0 * b1 - a1 * b0
        acc += s[k] * math.atan2(math.sqrt(x0 * x0 + x1 * x1 + x2 * x2), a0 * b0 + a1 * b1 + a2 * b2)
        tens[k + 1] = math.exp(-mu * acc)
    f = np.empty(3)
    w = np.empty(6)
    for k in range(nd):
        for a in range(3):
            f[a] = -tens[k] * e[k, a]
            if k + 1 < nd:
                f[a] += tens[k + 1] * e[k + 1, a]
        i = idx[k]
        for a in range(3):  # R^T f
            w[3 + a] = R[i, 0, a] * f[0] + R[i, 1, a] * f[1] + R[i, 2, a] * f[2]
        w[0] = d[k, 1] * w[5] - d[k, 2] * w[4]
        w[1] = d[k, 2] * w[3] - d[k, 0] * w[5]
        w[2] = d[k, 0] * w[4] - d[k, 1] * w[3]
        for j in range(n):
            s = 0.0
            for a in range(6):
                s += J[i, a, j] * w[a]
            Ba[j] -= s  # u_a = +1  <=>  T = -1
    return length


@njit(cache=True)
def disk_wrench_jacobian(R, r, J, idx, d, d0, mu, s, u, F, dF):
    """Add the body wrenches of one disk-guided tendon at actuator force ``u`` [N] (tension
    ``-u``) to ``F`` (N, 6) and their exact derivatives ``d/dq`` to ``dF`` (N, 6, n), from the
    node poses ``R``, ``r`` and body Jacobians ``J``: the wrench at disk ``k`` is ``-u [d_k x
    fl_k; fl_k]``, ``fl_k = R_k^T f_k`` (the forces of :func:`_disk_kernel`), and its
    derivative follows the contact points ``dp_k/dq = R_k (J_v + J_w x d_k)`` through the
    chord directions, the wrap angles (``phi = atan2(|a x b|, a . b)``; at a straight disk,
    ``|a x b| = 0``, the derivative of ``|a x b|`` is taken as 0, the mean of its one-sided
    ones), the capstan tensions ``T_k = exp(-mu sum s_m phi_m)`` (friction states ``s``
    held) and the rotation ``d(R^T)/dq_j = -[omega_j]x R^T``. Used with
    :func:`tendoscope.model._wrench_kernels.wrench_stiffness`."""
    nd = idx.shape[0]
    n = J.shape[2]
    P = np.empty((nd + 1, 3))
    contact_points(R, r, idx, d, d0, P)
    dP = np.zeros((nd + 1, 3, n))
    for k in range(nd):
        i = idx[k]
        for j in range(n):
            w0, w1, w2 = J[i, 0, j], J[i, 1, j], J[i, 2, j]
            v0 = J[i, 3, j] + w1 * d[k, 2] - w2 * d[k, 1]
            v1 = J[i, 4, j] + w2 * d[k, 0] - w0 * d[k, 2]
            v2 = J[i, 5, j] + w0 * d[k, 1] - w1 * d[k, 0]
            for a in range(3):
                dP[k + 1, a, j] = R[i, a, 0] * v0 + R[i, a, 1] * v1 + R[i, a, 2] * v2
    # base hole: node 0 is clamped (J = 0), dP[0] = 0
    e = np.empty((nd, 3))
    de = np.empty((nd, 3, n))
    for k in range(nd):
        s0 = P[k + 1, 0] - P[k, 0]
        s1 = P[k + 1, 1] - P[k, 1]
        s2 = P[k + 1, 2] - P[k, 2]
        c = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        e0, e1, e2 = s0 / c, s1 / c, s2 / c
        e[k, 0], e[k, 1], e[k, 2] = e0, e1, e2
        for j in range(n):
            g0 = (dP[k + 1, 0, j] - dP[k, 0, j]) / c
            g1 = (dP[k + 1, 1, j] - dP[k, 1, j]) / c
            g2 = (dP[k + 1, 2, j] - dP[k, 2, j]) / c
            eg = e0 * g0 + e1 * g1 + e2 * g2
            de[k, 0, j] = g0 - e0 * eg
            de[k, 1, j] = g1 - e1 * eg
            de[k, 2, j] = g2 - e2 * eg
    tens = np.empty(nd)
    dtens = np.zeros((nd, n))
    dacc = np.zeros(n)
    tens[0] = 1.0
    acc = 0.0
    for k in range(nd - 1):
        a0, a1, a2 = e[k, 0], e[k, 1], e[k, 2]
        b0, b1, b2 = e[k + 1, 0], e[k + 1, 1], e[k + 1, 2]
        x0 = a1 * b2 - a2 * b1
        x1 = a2 * b0 - a0 * b2
        x2 = a0 * b1 - a1 * b0
        sn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        co = a0 * b0 + a1 * b1 + a2 * b2
        acc += s[k] * math.atan2(sn, co)
        tens[k + 1] = math.exp(-mu * acc)
        rr = sn * sn + co * co
        # d|x| = ((b x x) . da + (x x a) . db) / |x|
        if sn > 0.0:
            p0, p1, p2 = (b1 * x2 - b2 * x1) / sn, (b2 * x0 - b0 * x2) / sn, (b0 * x1 - b1 * x0) / sn
            m0, m1, m2 = (x1 * a2 - x2 * a1) / sn, (x2 * a0 - x0 * a2) / sn, (x0 * a1 - x1 * a0) / sn
        else:
            p0 = p1 = p2 = m0 = m1 = m2 = 0.0
        for j in range(n):
            da0, da1, da2 = de[k, 0, j], de[k, 1, j], de[k, 2, j]
            db0, db1, db2 = de[k + 1, 0, j], de[k + 1, 1, j], de[k + 1, 2, j]
            ds = p0 * da0 + p1 * da1 + p2 * da2 + m0 * db0 + m1 * db1 + m2 * db2
            dco = b0 * da0 + b1 * da1 + b2 * da2 + a0 * db0 + a1 * db1 + a2 * db2
            dacc[j] += s[k] * (co * ds - sn * dco) / rr
            dtens[k + 1, j] = -mu * tens[k + 1] * dacc[j]
    f = np.empty(3)
    fl = np.empty(3)
    df = np.empty((3, n))
    dfl = np.empty(3)
    for k in range(nd):
        i = idx[k]
        for a in range(3):
            f[a] = -tens[k] * e[k, a]
            if k + 1 < nd:
                f[a] += tens[k + 1] * e[k + 1, a]
            for j in range(n):
                v = -dtens[k, j] * e[k, a] - tens[k] * de[k, a, j]
                if k + 1 < nd:
                    v += dtens[k + 1, j] * e[k + 1, a] + tens[k + 1] * de[k + 1, a, j]
                df[a, j] = v
        for a in range(3):  # R^T f
            fl[a] = R[i, 0, a] * f[0] + R[i, 1, a] * f[1] + R[i, 2, a] * f[2]
        F[i, 0] -= u * (d[k, 1] * fl[2] - d[k, 2] * fl[1])
        F[i, 1] -= u * (d[k, 2] * fl[0] - d[k, 0] * fl[2])
        F[i, 2] -= u * (d[k, 0] * fl[1] - d[k, 1] * fl[0])
        for a in range(3):
            F[i, 3 + a] -= u * fl[a]
        for j in range(n):
            w0, w1, w2 = J[i, 0, j], J[i, 1, j], J[i, 2, j]
            # d(R^T f) = R^T df - omega x (R^T f)
            for a in range(3):
                dfl[a] = R[i, 0, a] * df[0, j] + R[i, 1, a] * df[1, j] + R[i, 2, a] * df[2, j]
            dfl[0] -= w1 * fl[2] - w2 * fl[1]
            dfl[1] -= w2 * fl[0] - w0 * fl[2]
            dfl[2] -= w0 * fl[1] - w1 * fl[0]
            dF[i, 0, j] -= u * (d[k, 1] * dfl[2] - d[k, 2] * dfl[1])
            dF[i, 1, j] -= u * (d[k, 2] * dfl[0] - d[k, 0] * dfl[2])
            dF[i, 2, j] -= u * (d[k, 0] * dfl[1] - d[k, 1] * dfl[0])
            for a in range(3):
                dF[i, 3 + a, j] -= u * dfl[a]
