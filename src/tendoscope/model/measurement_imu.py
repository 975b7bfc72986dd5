"""A tip IMU: gravity direction and angular rate in the tip frame (``model.measurement_imu``).

:class:`TipIMU` predicts six readings of an inertial unit fixed to the tip cross-section
(arc length ``L``; its axes are the tip's cross-section frame, ``R_tip`` from the model's
kinematics):

``imu_gx, imu_gy, imu_gz`` [-]
    the direction of gravity in the tip frame, ``R_tip^T g / |g|`` (what an attitude filter
    or a resting accelerometer gives; the tip's own acceleration is left out, so use it on
    motions much slower than the accelerometer's filter);
``imu_wx, imu_wy, imu_wz`` [rad/s]
    the gyroscope: the tip's angular velocity in the tip frame, ``w = J_w(q) qdot`` (the
    angular rows of the body Jacobian).

Exact Jacobian: with ``dR/dq_i = R [J_w,i]x``, ``d(R^T g)/dq_i = (R^T g) x J_w,i``;
``dw/dqdot = J_w`` and ``dw/dq_i = (dJ_w/dq_i) qdot`` (the Jacobian's derivative along
``e_i`` from the model's ``Jdot`` recursion).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tendoscope.errors import InputError
from tendoscope.model.measurement import MeasurementBase

if TYPE_CHECKING:
    from tendoscope.model.gvs import GVSModel

IMU_COLUMNS = ("imu_gx", "imu_gy", "imu_gz", "imu_wx", "imu_wy", "imu_wz")
"""Recording columns of a tip IMU (gravity direction [-], then angular rate [rad/s])."""


class TipIMU(MeasurementBase):
    """A tip IMU of ``model`` (module docstring). ``std``: noise (6,) or a pair
    ``(gravity direction [-], rate [rad/s])``; ``gravity`` (3,) [m/s^2] the gravity vector in
    the base frame (default the model's loads; required when those have none)."""

    def __init__(self, model: GVSModel, std=(0.01, 0.02), gravity=None):
        s = np.asarray(std, dtype=float).reshape(-1)
        if s.size == 2:
            s = np.repeat(s, 3)
        super().__init__(model, IMU_COLUMNS, ("-",) * 3 + ("rad/s",) * 3, s)
        g = np.asarray(model.grav if gravity is None else gravity, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)) or not np.linalg.norm(g) > 0:
            raise InputError("imu.gravity", g.tolist(), "a non-zero gravity vector [m/s^2] (base frame)")
        self.g_hat = g / np.linalg.norm(g)

    def h(self, x):
        m = self.model
        n = m.n
        q = np.ascontiguousarray(x[:n], dtype=float)
        m._kin(q, want_J=True)
        R, J = m._R[-1], m._J[-1]
        return np.concatenate([R.T @ self.g_hat, J[:3] @ x[n:]])

    def H(self, x):
        m = self.model
        n = m.n
        q = np.ascontiguousarray(x[:n], dtype=float)
        qd = np.asarray(x[n:], dtype=float)
        m._kin(q, want_J=True)
        R, J = m._R[-1].copy(), m._J[-1].copy()
        gt = R.T @ self.g_hat
        out = np.zeros((6, 2 * n))
        out[:3, :n] = np.cross(gt[None, :], J[:3].T).T
        out[3:, n:] = J[:3]
        e = np.zeros(n)
        for i in range(n):
            e[:] = 0.0
            e[i] = 1.0
            m._kin(q, e, want_J=True, want_Jd=True)
            out[3:, i] = m._Jd[-1, :3] @ qd
        return out
