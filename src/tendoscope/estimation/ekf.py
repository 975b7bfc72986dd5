"""Extended Kalman filter (continuous-discrete) on the GVS model.

Prediction over a sample interval ``h`` (inputs interpolated linearly between the two
samples): one exponential-Euler step of the nonlinear model with its Jacobian ``J = df/dx``
at the estimate, ``x <- x + h phi1(h J) f(x, u_{k-1}) + h phi2(h J) (f(x, u_k) -
f(x, u_{k-1}))``, and the covariance
``P <- Phi P Phi^T + Qd`` with ``Phi = e^{h J}`` and
``Qd = int_0^h e^{J s} Qc e^{J^T s} ds``, all from one stable discretisation
(:func:`~tendoscope.estimation.filtering.ekf_step`). On a stiff step
(:data:`~tendoscope.estimation.filtering.STIFF_STEP`) the mean takes
:data:`~tendoscope.estimation.filtering.STIFF_SUBSTEPS` re-linearised substeps and
``Phi`` is the Jacobian of the step,
``I + h phi1(h J) J_1`` with ``J_1`` the linearisation at the predicted mean (the
stiff coordinates end on the quasi-static manifold of the end of the interval, not of its
start; :mod:`~tendoscope.estimation.filtering`, covariance on stiff bases); with an unknown
load it also takes the covariance of the step's second-order term along the load's uncertainty
(:mod:`~tendoscope.estimation.filtering`, curvature of a stiff step along the load). ``J`` is the model's exact
linearisation (:meth:`~tendoscope.model.system.System.jacobian`: stiffness, tendon-force,
damping, external-load stiffness and the inertial terms ``dM/dq qdd``, ``d(C qdot)/dq``,
``d(C qdot)/dqdot``, the unknown load included at its estimate) plus the exact load
columns ``M^-1 Bw``. With a load, its noise and decay at the estimate follow the
detectability-aware prior of
:meth:`~tendoscope.estimation.filter_systems.GVSSystem.load_prior` (no new noise along, and
an extra decay of, load directions the tendons see far less than the best one).

Correction with the tendon lengths ``y_a`` and their exact Jacobian ``H = [Ba^T, 0]``
(``d y_a / d q = Ba^T``): gain ``K = P H^T S^-1``, ``S = H P H^T + R``, state
``x <- x + K (y - h(x))`` and the covariance in **Joseph form**
``P <- (I - K H) P (I - K H)^T + K R K^T`` (symmetric positive definite by construction;
symmetrised against rounding). The innovation ``y - h(x)`` [m] and ``P`` are reported on every
:class:`~tendoscope.estimation.base.Estimate`.
"""

from __future__ import annotations

import numpy as np

from tendoscope.estimation.filtering import KalmanFilterBase, ekf_step, flow_matrices


class EKF(KalmanFilterBase):
    """Extended Kalman filter; parameters as :class:`~tendoscope.estimation.filtering.KalmanFilterBase`."""

    name = "ekf"

    def predict(self, h, u_a, u_e, u_a1, u_e1):
        # one model evaluation for J, f and the input change
        J, f0, df = self.system.linearise(self.x, u_a, u_e, u_a1, u_e1)
        stiff = self._stiff(J, h)
        # the model's own linearisation for the curvature term, whose side steps have no prior
        lin = (J.copy(), f0.copy(), df) if stiff and self.load is not None else (J, f0, df)
        Qc = self._load_prior(J, f0, h)   # the load's prior at this state (filter_systems)
        if not stiff:
            dx, Phi, Qd = ekf_step(J, Qc, f0, df, h)
            self.x = self.x + dx
            P = Phi @ self.P @ Phi.T + Qd
            self.P = 0.5 * (P + P.T)
            return
        # stiff: the mean over STIFF_SUBSTEPS re-linearised substeps; the covariance with the
        # Jacobian of the interval's step, I + G0 J_1, J_1 at the predicted mean
        # (filtering docstring)
        Phi, Qd, G0, _ = flow_matrices(J, Qc, h, df)
        dP = self._load_curvature(self.x, self.P, h, u_a, u_e, u_a1, u_e1, lin)
        self.x, J1 = self._substeps(self.x, J, f0, df, h, u_a, u_e, u_a1, u_e1)
        C = self._step_correction(G0, J1 - J, Phi, np.linalg.cholesky(self.P))
        if C is not None:
            Phi = Phi + C
        P = Phi @ self.P @ Phi.T + Qd
        if dP is not None:   # the step's curvature along the load (filtering docstring)
            P = P + dP
        self.P = 0.5 * (P + P.T)

    def correct(self, y):
        sysm = self.system
        H = sysm.H(self.x)
        nu = y - sysm.h(self.x)
        PHt = self.P @ H.T
        S = H @ PHt + self.R
        K = np.linalg.solve(S, PHt.T).T
        self.x = self.x + K @ nu
        IKH = np.eye(self.nx) - K @ H
        P = IKH @ self.P @ IKH.T + K @ self.R @ K.T
        self.P = 0.5 * (P + P.T)
        self.innovation = nu
        self.S = S
