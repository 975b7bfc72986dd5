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
along ``qdot = e_i`` (its time derivative along a unit rate is the partial derivative).
One call runs the recursion ``n + 1`` times inside compiled code (no Python per
coordinate, no copies); before, :meth:`~tendoscope.model.system.System.load_jacobian` called
``GVSModel.jacobian`` once per coordinate from Python (about 1.6 ms at 7 DoF, most of an
EKF update).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tendoscope.model._kernels import kinematics
from tendoscope.model.lie import FM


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
    # (dJ/dq_i)^T F: the Jdot recursion along e_i
    for i in range(n):
        e[:] = 0.0
        e[i] = 1.0
        kinematics(q, e, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, True, True)
        for k in range(N):
            for m in range(6):
                f = Fb[k, m]
                if f == 0.0:
                    continue
                for j in range(n):
                    out[j, i] += Jd[k, m, j] * f
