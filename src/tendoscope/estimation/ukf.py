"""Unscented Kalman filter (continuous-discrete) on the GVS model.

Sigma points (``points``):

- ``"merwe"``: the scaled unscented transform (Van der Merwe), ``2 N + 1`` points
  ``x``, ``x +- (sqrt((N + lambda) P))_i`` (columns of the lower Cholesky factor),
  ``lambda = alpha^2 (N + kappa) - N``, weights ``Wm_0 = lambda / (N + lambda)``,
  ``Wc_0 = Wm_0 + 1 - alpha^2 + beta``, ``W_i = 1 / (2 (N + lambda))``; defaults
  ``alpha = UKF_ALPHA``, ``beta = 2``, ``kappa = 3 - N`` clipped at 0;
- ``"simplex"`` (default, :data:`UKF_POINTS`): the ``N + 1`` spherical-simplex points of
  Moireau and Chapelle (as filterpy's ``SimplexSigmaPoints``), weights ``1 / (N + 1)``:
  they match the mean and covariance like the ``2 N + 1`` set, with half the model
  evaluations (the model call dominates the update time).

Prediction over ``h`` (inputs interpolated linearly between the samples): every sigma point
goes through the compiled model ``f`` and one exponential-Euler step
``X_i <- X_i + h phi1(h A) f(X_i, u_{k-1}) + h phi2(h A) df`` whose linear part ``A`` (the
EKF's Jacobian at the mean: stiffness, tendon-force, load-stiffness and damping terms and
the load columns; the SDC matrix alone, without the tendon-force and load derivatives, left
the stiff modes of ``ky=4,ex=4`` explicit and the NEES at 56 for 21 states) and input change
``df = f(x, u_k) - f(x, u_{k-1})`` at the mean are shared by all points: ``A`` only makes
the step stable for the stiff rod modes (exact for linear systems); the nonlinearity is in
``f(X_i)``. On a stiff step (:data:`~tendoscope.estimation.filtering.STIFF_STEP`) the points
also carry the local error of the single step at the mean (the mean over
:data:`~tendoscope.estimation.filtering.STIFF_SUBSTEPS` re-linearised substeps minus the
single step's) and the change of ``A`` along the step, ``+ h phi1(h A) (J_1 - A) (X_i -
x)`` with ``J_1`` the linearisation at the predicted mean: the stiff coordinates end on the
quasi-static manifold of the end of the interval (:mod:`~tendoscope.estimation.filtering`,
covariance on stiff bases). Where the points' nonlinear residual through the frozen step,
``h phi1(h A) (f(X_i) - f(x) - A (X_i - x))``, exceeds
:data:`~tendoscope.estimation.filtering.STEP_CORRECTION_MAX` times their linear step
``Phi (X_i - x)`` (Frobenius norms over the points), the points take the linear step (the
EKF's covariance for that sample): from the straight start of the shipped example on
``compliance:ky=5,ex=1`` the first correction leaves the mean off the stiff manifold, the
points' stiff forces through ``M(q)^-1`` differ by 1e6-1e7 1/s^2 from the linearisation and
the frozen step threw them to 1e4-1e5 (diverged at every sample); there it fires in the
first 5 samples only. With an unknown load (:class:`~tendoscope.estimation.load.LoadAugmentation`)
the ``"simplex"`` points of a stiff step are replaced by :meth:`UKF.load_sigma_points`:
symmetric points along the load's regression directions (the stiff coordinates' manifold
is curved in the load, and the simplex set's fourth moment along the load is not a
Gaussian's: NEES 27.5 for 17 states on ``compliance:ky=5,ex=1``, ``benchmarks/nees.py``
at process noise 1e-4, seeds 1-3; 20.6 with them; :mod:`~tendoscope.estimation.filtering`,
curvature of a stiff step along the load). Mean and covariance from the weighted points
plus ``Qd`` (stable discretisation, :func:`~tendoscope.estimation.filtering.flow_matrices`);
with a load, the noise and decay of the detectability-aware load prior at the mean
(:meth:`~tendoscope.estimation.filter_systems.GVSSystem.load_prior`), shared by the points.
Correction: sigma points redrawn from the predicted mean and covariance (so they carry
``Qd``, as filterpy 2.0 does) through ``h = y_a(q)``, ``S = Pyy + R``,
``K = Pxy S^-1``, ``x <- x + K (y - y_hat)``, ``P <- P - K S K^T`` (symmetrised; a failing
Cholesky factorisation on the next prediction is reported as ``diverged`` and the estimate
held).
"""

from __future__ import annotations

import numpy as np

from tendoscope.errors import InputError
from tendoscope.estimation.filtering import STEP_CORRECTION_MAX, KalmanFilterBase, flow_matrices

UKF_POINTS = "simplex"
"""Default sigma-point set (see the module docstring)."""

UKF_ALPHA = 1.0
"""Default sigma-point spread ``alpha`` (1: the points sit at ``sqrt(N + kappa)`` standard
deviations, all weights positive with ``kappa >= 0``; small values put the points close to
the mean and give a large negative centre weight)."""

LOAD_POINT_SPREAD2 = 3.0
"""``c^2`` of the load's symmetric points on a stiff step (:meth:`UKF.load_sigma_points`): 3,
the Gauss-Hermite abscissa ``sqrt(3)`` of the degree-5 rule on the load's subspace (up to
:data:`LOAD_POINT_DEGREE5_MAX` components; beyond, ``3 n_w / 2`` along each direction only,
so that the other points' weights stay positive)."""

LOAD_POINT_DEGREE5_MAX = 3
"""Largest number of load components for which the load's points are the fully symmetric
degree-5 rule (``+- c v_i`` and ``+- c (v_i +- v_j)``, its weights positive for ``n_w <= 3``):
every fourth moment of the load, cross moments included, that of a Gaussian."""


class UKF(KalmanFilterBase):
    """Unscented Kalman filter; parameters as
    :class:`~tendoscope.estimation.filtering.KalmanFilterBase` plus the sigma-point set
    ``points`` (``"simplex"`` or ``"merwe"``) and the ``"merwe"`` parameters ``alpha``,
    ``beta``, ``kappa`` (default ``max(3 - N, 0)``)."""

    name = "ukf"

    def __init__(self, model, process_noise=None, measurement_noise=None, P0=None, x0=None, load=None,
                 points: str = UKF_POINTS, alpha: float = UKF_ALPHA, beta: float = 2.0,
                 kappa: float | None = None, measurement=None):
        if points not in ("simplex", "merwe"):
            raise InputError("points", points, "'simplex' or 'merwe'")
        self.points = points
        kw = {} if measurement_noise is None else {"measurement_noise": measurement_noise}
        super().__init__(model, process_noise, P0=P0, x0=x0, load=load, measurement=measurement, **kw)
        N = self.nx
        kappa = max(3.0 - N, 0.0) if kappa is None else float(kappa)
        if not (np.isfinite(alpha) and alpha > 0):
            raise InputError("alpha", alpha, "a sigma-point spread > 0")
        lam = alpha**2 * (N + kappa) - N
        if not N + lam > 0:
            raise InputError("kappa", kappa, f"N + lambda > 0 (N = {N})")
        self.lam = lam
        self.Wm = np.full(2 * N + 1, 0.5 / (N + lam))
        self.Wc = self.Wm.copy()
        self.Wm[0] = lam / (N + lam)
        self.Wc[0] = self.Wm[0] + 1.0 - alpha**2 + beta
        if points == "simplex":
            self.Wm = self.Wc = np.full(N + 1, 1.0 / (N + 1))
            self._simplex = _simplex_directions(N)
        self._load_simplex = None

    def sigma_points(self, x, P):
        """Sigma points (rows) of mean ``x`` and covariance ``P``."""
        N = self.nx
        if self.points == "simplex":
            return x + (np.linalg.cholesky(P) @ self._simplex).T
        Lc = np.linalg.cholesky((N + self.lam) * P)
        X = np.empty((2 * N + 1, N))
        X[0] = x
        X[1:N + 1] = x + Lc.T
        X[N + 1:] = x - Lc.T
        return X

    def load_sigma_points(self, x, P, w):
        """``(X, W)``: the sigma points (rows) and weights of a stiff step with the load states
        ``w`` (module docstring, stiff steps with a load). With the load's states first, the
        lower Cholesky factor of ``P`` has the load's regression directions ``v_j = P_{:,w}
        L_w^-T e_j`` as its first ``n_w`` columns and a factor ``L_r`` of the rest of the
        spread (``P - V V^T``, the load at its mean) as the others. The load's points, ``c =
        sqrt(3)`` (:data:`LOAD_POINT_SPREAD2`):

        - ``n_w <= 3`` (:data:`LOAD_POINT_DEGREE5_MAX`): the fully symmetric degree-5 rule,
          ``x +- c v_i`` (weight ``(4 - n_w) / 18`` each) and ``x +- c (v_i +- v_j)``, ``i <
          j`` (weight ``1 / 36`` each): mean, covariance and every fourth moment of the load
          (cross moments ``E[z_i^2 z_j^2] = 1`` included) those of a Gaussian, so a step
          quadratic in the load gets its exact mean and covariance whatever the load's
          coordinates; for one component the three-point Gauss-Hermite rule.
        - more components: ``x +- c v_j`` with ``c^2 = 3 n_w / 2`` (weight ``1 / 2 c^2``),
          mean and covariance matched, fourth moments not.

        The rest of the spread is the :func:`_simplex_directions` set of ``L_r`` scaled by ``1
        / sqrt(a)``, ``a`` the weight left to it (``a / (N - n_w + 1)`` each)."""
        N = len(x)
        idx = np.arange(N)
        lw = idx[w]
        perm = np.r_[lw, np.delete(idx, lw)]
        nw = len(lw)
        Lp = np.linalg.cholesky(P[np.ix_(perm, perm)])
        Lc = np.empty_like(Lp)
        Lc[perm] = Lp                      # rows back in the state's order
        V = Lc[:, :nw].T                   # the load's regression directions (rows)
        if nw <= LOAD_POINT_DEGREE5_MAX:
            c = np.sqrt(LOAD_POINT_SPREAD2)
            pairs = [V[i] + s * V[j] for i in range(nw) for j in range(i + 1, nw)
                     for s in (1.0, -1.0)]
            D = np.vstack([V] + ([np.array(pairs)] if pairs else []))
            wd = np.r_[np.full(nw, (4.0 - nw) / 18.0), np.full(len(pairs), 1.0 / 36.0)]
        else:
            c = np.sqrt(1.5 * nw)
            D = V
            wd = np.full(nw, 0.5 / c**2)
        a = 1.0 - 2.0 * wd.sum()
        nr = N - nw
        S = self._load_simplex
        if S is None or S.shape[0] != nr:
            S = self._load_simplex = _simplex_directions(nr)
        nd = len(D)
        X = np.empty((2 * nd + nr + 1, N))
        X[:nd] = x + c * D
        X[nd:2 * nd] = x - c * D
        X[2 * nd:] = x + (Lc[:, nw:] @ S).T / np.sqrt(a)
        W = np.r_[wd, wd, np.full(nr + 1, a / (nr + 1))]
        return X, W

    def predict(self, h, u_a, u_e, u_a1, u_e1):
        sysm = self.system
        A, f0, dF = sysm.linearise(self.x, u_a, u_e, u_a1, u_e1)   # one model evaluation
        Qc = self._load_prior(A, f0, h)   # the load's prior at this state (filter_systems)
        stiff = self._stiff(A, h)
        w = self._load_states() if stiff and self.points == "simplex" else None
        if w is not None:   # symmetric points along the load (module docstring)
            X, Wm = self.load_sigma_points(self.x, self.P, w)
            Wc = Wm
        else:
            X, Wm, Wc = self.sigma_points(self.x, self.P), self.Wm, self.Wc
        F = sysm.f_many(X, u_a, u_e)
        Phi, Qd, G0, g1 = flow_matrices(A, Qc, h, dF)
        Xf = X + F @ G0.T + g1
        if stiff:
            # the mean's local error, from STIFF_SUBSTEPS substeps at the mean, shared by the
            # points, and the change of the shared A along the step, G0 (J_1 - A) (X_i -
            # x_{k-1}) (filtering docstring, covariance on stiff bases)
            x_sub, J1 = self._substeps(self.x, A, f0, dF, h, u_a, u_e, u_a1, u_e1)
            D0 = X - self.x
            # the points' nonlinear residual through the frozen step, G0 (f(X_i) - f(x) -
            # A (X_i - x)): where it is not small against the linear step Phi (X_i - x), the
            # points sit where the mean's stiff linearisation does not hold (a start far from
            # the stiff manifold) and the frozen step throws them off; they take the linear
            # step there (the EKF's covariance for this sample)
            R = Xf - (self.x + G0 @ f0 + g1) - D0 @ Phi.T
            if np.linalg.norm(R) > STEP_CORRECTION_MAX * np.linalg.norm(D0 @ Phi.T):
                Xf -= R
            Xf += x_sub - (self.x + G0 @ f0 + g1)
            C = self._step_correction(G0, J1 - A, Phi, D0.T)
            if C is not None:
                Xf += D0 @ C.T
        x = Wm @ Xf
        D = Xf - x
        P = (D.T * Wc) @ D + Qd
        self.x = x
        self.P = 0.5 * (P + P.T)

    def correct(self, y):
        sysm = self.system
        X = self.sigma_points(self.x, self.P)  # redrawn: they carry Qd too
        Y = sysm.h_many(X)
        yp = self.Wm @ Y
        Dy = Y - yp
        Dx = X - self.Wm @ X
        S = (Dy.T * self.Wc) @ Dy + self.R
        Pxy = (Dx.T * self.Wc) @ Dy
        K = np.linalg.solve(S, Pxy.T).T
        nu = y - yp
        self.x = self.x + K @ nu
        P = self.P - K @ S @ K.T
        self.P = 0.5 * (P + P.T)
        self.innovation = nu
        self.S = S


def _simplex_directions(n):
    """``sqrt(n) I*`` (n, n + 1): the unit spherical simplex of Moireau and Chapelle."""
    lam = n / (n + 1)
    Ist = np.array([[-1.0 / np.sqrt(2 * lam), 1.0 / np.sqrt(2 * lam)]])
    for d in range(2, n + 1):
        row = np.full((1, Ist.shape[1] + 1), 1.0 / np.sqrt(lam * d * (d + 1)))
        row[0, -1] = -d / np.sqrt(lam * d * (d + 1))
        Ist = np.r_[np.c_[Ist, np.zeros(Ist.shape[0])], row]
    return np.sqrt(n) * Ist
