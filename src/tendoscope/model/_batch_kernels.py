"""Many forward-dynamics evaluations in one compiled call (numba). Private: use
:meth:`tendoscope.model.system.System._accel_many` and ``_output_many`` (the UKF's sigma points).

Each row is :func:`tendoscope.model._kernels.accelerations` at that state (the same
kernel; equal to round-off, the compiler may fuse multiply-adds differently once inlined):
the batch only removes the Python call per state (about 7 us of 25 us at 7 DoF).

Models with disk-guided tendons (:class:`~tendoscope.model.transmission.DiskTendons`, capstan
friction) have their own pair, :func:`accelerations_disks_many` and
:func:`tendon_lengths_disks_many`: the fused kernel's terms at each row, then the disk
tendons' columns of ``Ba`` and lengths by the compiled kernel of
:meth:`DiskRouting.evaluate <tendoscope.model.disks.DiskRouting.evaluate>` (the same
numbers as ``TendonTransmission.complete``), then ``qdd`` as ``System._accel`` solves it. The
disk data are the flat arrays of :meth:`TendonTransmission.disk_batch
<tendoscope.model.transmission.TendonTransmission.disk_batch>`. :func:`evaluate_packed_disks`
is one such row for ``GVSModel.evaluate`` (the disk columns in the same compiled call as the
rest of the model, not in Python).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tendoscope.model._kernels import (
    accelerations,
    dynamics_rhs,
    evaluate_all,
    evaluate_packed,
    kinematics,
    tendon_terms,
    unpack,
)
from tendoscope.model.disks import _disk_kernel
from tendoscope.model.friction import contact_points


@njit(cache=True)
def accelerations_many(Q, QD, u_a, UE, has_grav, args, K, D, work, out):
    """``out[p] = accelerations(Q[p], QD[p], u_a, UE[p], ...)`` for every row ``p``;
    ``args``, ``work`` the model's kernel argument and work tuples (in kernel order)."""
    for p in range(Q.shape[0]):
        out[p] = accelerations(Q[p], QD[p], u_a, UE[p], has_grav, *args, K, D, *work)


@njit(cache=True)
def tendon_lengths_many(Q, W_t, Phi_n, xsn, td, tdd, l0, Ba, ya, out):
    """``out[p] = y_a(Q[p])`` (P, n_t) of the continuous tendons
    (:func:`tendoscope.model._kernels.tendon_terms`; ``Ba`` (n, n_t), ``ya`` (n_t,) work)."""
    for p in range(Q.shape[0]):
        tendon_terms(Q[p], W_t, Phi_n, xsn, td, tdd, l0, Ba, ya)
        out[p] = ya


@njit(cache=True)
def _disk_length(R, r, idx, d, d0, P):
    """Tendon length [m] of one disk routing (the length of :func:`_disk_kernel`, the same
    operations; ``P`` (nd+1, 3) work)."""
    contact_points(R, r, idx, d, d0, P)
    length = 0.0
    for k in range(idx.shape[0]):
        s0 = P[k + 1, 0] - P[k, 0]
        s1 = P[k + 1, 1] - P[k, 1]
        s2 = P[k + 1, 2] - P[k, 2]
        length += math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    return length


@njit(cache=True)
def disk_columns(R, r, J, cc, Bc, yc, idx, d, d0, start, cols, rest, mu, s, Ba, ya, col):
    """``Ba`` (n, n_a), ``ya`` (n_a,) as ``TendonTransmission.complete``: the continuous
    columns ``cc`` from ``Bc``, ``yc``; disk tendon ``t`` (column ``cols[t]``, disks
    ``start[t]:start[t+1]`` of ``idx``, ``d``, friction states ``s[start[t]-t:start[t+1]-t-1]``)
    by :func:`_disk_kernel` (``col`` (n,) work)."""
    Ba[:, :] = 0.0
    ya[:] = 0.0
    for j in range(cc.shape[0]):
        c = cc[j]
        for i in range(Ba.shape[0]):
            Ba[i, c] = Bc[i, j]
        ya[c] = yc[j]
    for t in range(cols.shape[0]):
        a, b = start[t], start[t + 1]
        col[:] = 0.0
        length = _disk_kernel(R, r, J, idx[a:b], d[a:b], d0[t], mu[t], s[a - t:b - t - 1], col)
        c = cols[t]
        for i in range(Ba.shape[0]):
            Ba[i, c] = col[i]
        ya[c] = length - rest[t]


@njit(cache=True)
def evaluate_packed_disks(q, qd, want_C, u_e, P, I, M, C, Be, F, Bc, yc, cc, idx, d, d0, start, cols,
                          rest, mu, s, Ba, ya, z):
    """:func:`~tendoscope.model._kernels.evaluate_packed` (the continuous columns into ``Bc``,
    ``yc``), then the full ``Ba`` (n, n_a), ``ya`` (n_a,) by :func:`disk_columns` at the same
    kinematics and ``z = ya - Ba^T q`` (n_a,); the disk arrays as :func:`disk_columns`.
    Returns ``False`` (outputs not written) for a state ``evaluate_packed`` refuses."""
    if not evaluate_packed(q, qd, want_C, u_e, P, I, M, C, Be, F, Bc, yc, z[:0]):
        return False
    (H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0,
     pl_idx, pl_wrench, pl_spatial, Fg, Bpl, has_grav) = unpack(P, I)
    n = q.shape[0]
    disk_columns(R, r, J, cc, Bc, yc, idx, d, d0, start, cols, rest, mu, s, Ba, ya, np.empty(n))
    for k in range(z.shape[0]):
        acc = ya[k]
        for i in range(n):
            acc -= Ba[i, k] * q[i]
        z[k] = acc
    return True


@njit(cache=True)
def accelerations_disks_many(Q, QD, u_a, UE, P, I, K, D, cc, idx, d, d0, start, cols, rest, mu, s,
                             M, C, Bc, yc, Ba, ya, col, out):
    """``out[p] = qdd`` (eq. 14) at ``(Q[p], QD[p])`` under ``u_a`` and the external scales
    ``UE[p]`` for a linear-law model with disk tendons (``P``, ``I``: the model's packed
    arrays, :func:`~tendoscope.model._kernels.unpack`; ``K``, ``D`` its constant stiffness
    and damping; the disk arrays as :func:`disk_columns`; ``M``, ``C``, ``Bc``, ``yc``,
    ``Ba``, ``ya``, ``col`` work): ``M^-1 (Ba u_a + Be u_e - (C + D) qd - K q)``."""
    (H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0,
     pl_idx, pl_wrench, pl_spatial, Fg, Bpl, has_grav) = unpack(P, I)
    rhs = np.empty(Q.shape[1])
    for p in range(Q.shape[0]):
        q = Q[p]
        qd = QD[p]
        ue = UE[p]
        evaluate_all(q, qd, True, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn,
                     W_t, td, tdd, l0, pl_idx, pl_wrench, pl_spatial, M, C, Fg, Bpl, Bc, yc)
        disk_columns(R, r, J, cc, Bc, yc, idx, d, d0, start, cols, rest, mu, s, Ba, ya, col)
        dynamics_rhs(q, qd, u_a, ue, has_grav, K, D, C, Fg, Bpl, Ba, rhs)
        out[p] = np.linalg.solve(M, rhs)


@njit(cache=True)
def tendon_lengths_disks_many(Q, P, I, cc, idx, d, d0, start, cols, rest, Bc, yc, out):
    """``out[p] = y_a(Q[p])`` (P, n_a) [m] for a model with disk tendons: the continuous
    columns ``cc`` by :func:`~tendoscope.model._kernels.tendon_terms`, each disk tendon's
    chord length minus its rest length (``Bc``, ``yc`` work; arrays as
    :func:`accelerations_disks_many`)."""
    (H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, W, Ms, grav, Phi_n, xsn, W_t, td, tdd, l0,
     pl_idx, pl_wrench, pl_spatial, Fg, Bpl, has_grav) = unpack(P, I)
    n = Q.shape[1]
    zero = np.zeros(n)
    nd_max = 0
    for t in range(cols.shape[0]):
        nd_max = max(nd_max, start[t + 1] - start[t])
    Pc = np.empty((nd_max + 1, 3))
    for p in range(Q.shape[0]):
        q = Q[p]
        kinematics(q, zero, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, False, False)
        if cc.shape[0]:
            tendon_terms(q, W_t, Phi_n, xsn, td, tdd, l0, Bc, yc)
            for j in range(cc.shape[0]):
                out[p, cc[j]] = yc[j]
        for t in range(cols.shape[0]):
            a, b = start[t], start[t + 1]
            out[p, cols[t]] = _disk_length(R, r, idx[a:b], d[a:b], d0[t], Pc[:b - a + 1]) - rest[t]


def accelerations_disks(model, Q, QD, u_a, UE, db):
    """``qdd`` (P, n) at the rows of ``Q``, ``QD`` (P, n) for a linear-law ``model`` with disk
    tendons, ``db`` its transmission's :meth:`disk_batch
    <tendoscope.model.transmission.TendonTransmission.disk_batch>` (unchecked; what
    ``System._accel`` gives row by row, to round-off)."""
    cc, idx, d, d0, start, cols, rest, mu, s = db
    n, na, nc = model.n, model.n_a, cc.shape[0]
    out = np.empty(Q.shape)
    accelerations_disks_many(np.ascontiguousarray(Q), np.ascontiguousarray(QD), np.ascontiguousarray(u_a, dtype=float),
                             np.ascontiguousarray(UE, dtype=float), model._P, model._I, model.K, model.D,
                             cc, idx, d, d0, start, cols, rest, mu, s, np.empty((n, n)), np.empty((n, n)),
                             np.empty((n, nc)), np.empty(nc), np.empty((n, na)), np.empty(na), np.empty(n), out)
    return out


def tendon_lengths_disks(model, Q, db):
    """``y_a`` (P, n_a) [m] at the rows of ``Q`` (P, n) for a ``model`` with disk tendons
    (``db`` as :func:`accelerations_disks`; unchecked; what ``model.tendons(q)[1]`` gives)."""
    cc, idx, d, d0, start, cols, rest, _, _ = db
    n, nc = model.n, cc.shape[0]
    out = np.empty((Q.shape[0], model.n_a))
    tendon_lengths_disks_many(np.ascontiguousarray(Q), model._P, model._I, cc, idx, d, d0, start, cols,
                              rest, np.empty((n, nc)), np.empty(nc), out)
    return out
