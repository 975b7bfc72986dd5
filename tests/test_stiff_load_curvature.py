"""The EKF's and the UKF's stiff steps carry the curvature of the flow along an unknown input
(issue 19).

Toy: a slow mode ``s``, a stiff mode ``z`` that follows ``s + c w^2`` at rate ``lam``
(``lam h = 1000``) and an unknown constant input ``w``::

    s' = -a s + u,   z' = -lam (z - s - c w^2),   w' = 0

For fixed ``w`` the flow is affine in ``(s, z)``, so over one interval ``h``
``x(h) = L x(0) + kappa w^2 e_z + const`` in closed form (below), and for a Gaussian
``x(0) ~ N(m, P)`` its mean and covariance follow from the Gaussian moments
``E[w^2] = m_w^2 + P_ww``, ``Cov(x, w^2) = 2 m_w P_{:,w}``,
``Var(w^2) = 4 m_w^2 P_ww + 2 P_ww^2``. A linearised step misses ``2 kappa^2 P_ww^2`` in
the variance of ``z`` (and ``kappa P_ww`` in its mean), against a conditional variance of
``z`` given ``w`` of the same size: the whitened covariance is off by a factor of about 3
(``benchmarks/nees.py``: the EKF's NEES on ``compliance:ky=5,ex=1`` with the unknown tip
force, 35 for 17 states at process noise 1e-4 before, 20 with the curvature term). The
UKF's default simplex points have the wrong fourth moment along ``w`` (whitened ratios 0.015
and 1.39 here; NEES 27.5 on the benchmark); its symmetric points along the load on a stiff
step (:meth:`~tendoscope.estimation.ukf.UKF.load_sigma_points`) make the step exact here
(NEES 20.6).
"""

import numpy as np

from tendoscope.estimation.ekf import EKF
from tendoscope.estimation.filtering import LinearSystem
from tendoscope.estimation.ukf import UKF

A_SLOW, LAM, C, U, H = 1.0, 1e5, 1.0, 1.0, 0.01


class StiffToy(LinearSystem):
    """``[s, z, w]`` (module docstring); ``load_states`` names the unknown input."""

    load_states = slice(2, 3)

    def __init__(self):
        super().__init__(np.zeros((3, 3)), np.array([[1.0], [0.0], [0.0]]), np.array([[1.0, 0.0, 0.0]]))

    def f(self, x, u_a, u_e=None):
        s, z, w = x
        return np.array([-A_SLOW * s + float(np.asarray(u_a).ravel()[0]), -LAM * (z - s - C * w * w), 0.0])

    def f_many(self, X, u_a, u_e=None):
        return np.array([self.f(x, u_a) for x in X])

    def jacobian(self, x, u_a, u_e=None):
        return np.array([[-A_SLOW, 0.0, 0.0], [LAM, -LAM, 2.0 * LAM * C * x[2]], [0.0, 0.0, 0.0]])

    linear_part = jacobian

    def linearise(self, x, u_a, u_e, u_a1, u_e1):
        f0 = self.f(x, u_a)
        return self.jacobian(x, u_a), f0, self.f(x, u_a1) - f0


def closed_form(m, P):
    """Exact mean and covariance of ``x(H)`` for ``x(0) ~ N(m, P)`` (module docstring)."""
    ea, el = np.exp(-A_SLOW * H), np.exp(-LAM * H)
    s_inf = U / A_SLOW
    beta = LAM * (ea - el) / (LAM - A_SLOW)   # z(h) from s(t) = s_inf + (s0 - s_inf) e^{-a t}
    Lm = np.array([[ea, 0.0, 0.0], [beta, el, 0.0], [0.0, 0.0, 1.0]])
    const = np.array([(1 - ea) * s_inf, (1 - el) * s_inf - beta * s_inf, 0.0])
    kappa = C * (1 - el)
    ez = np.array([0.0, 1.0, 0.0])
    mw, Pww = m[2], P[2, 2]
    mean = Lm @ m + const + kappa * (mw * mw + Pww) * ez
    g = Lm @ (2.0 * mw * P[:, 2])
    cov = (Lm @ P @ Lm.T + kappa * (np.outer(ez, g) + np.outer(g, ez))
           + kappa**2 * (4 * mw * mw * Pww + 2 * Pww**2) * np.outer(ez, ez))
    return mean, cov


def test_stiff_step_carries_curvature_along_unknown_input():
    m = np.array([0.2, 0.3, 1.0])
    sd = np.array([1e-2, 1e-3, 0.1])
    corr = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.5, 0.0, 1.0]])
    P = corr * np.outer(sd, sd)
    f = EKF(StiffToy(), process_noise=1e-12, P0=P, measurement_noise=1.0)
    f.x = m.copy()
    f.predict(H, [U], None, [U], None)
    mean, cov = closed_form(m, P)
    # the step is stiff (lam h = 1000 > STIFF_STEP): the path under test
    assert f._rate * H > 20
    Lc = np.linalg.cholesky(cov)
    W = np.linalg.solve(Lc, np.linalg.solve(Lc, f.P).T)   # cov^-1/2 P cov^-T/2: identity if exact
    ratios = np.linalg.eigvalsh(0.5 * (W + W.T))
    assert np.allclose(ratios, 1.0, rtol=0, atol=1e-6), ratios
    # the mean is the step of the mean (the second-order mean term kappa P_ww is left out:
    # filtering.KalmanFilterBase._load_curvature), exact but for that term
    kappa = C * (1 - np.exp(-LAM * H))
    assert np.allclose(f.x + kappa * P[2, 2] * np.array([0.0, 1.0, 0.0]), mean, rtol=0, atol=1e-12)


def test_no_unknown_input_no_change():
    """A system without ``load_states`` takes the linearised step (nothing added)."""

    class NoLoad(StiffToy):
        load_states = None

    m = np.array([0.2, 0.3, 1.0])
    P = np.diag([1e-4, 1e-6, 1e-2])
    a, b = EKF(StiffToy(), process_noise=1e-12, P0=P), EKF(NoLoad(), process_noise=1e-12, P0=P)
    for f in (a, b):
        f.x = m.copy()
        f.predict(H, [U], None, [U], None)
    # the linearised step misses exactly 2 kappa^2 P_ww^2 in Var(z)
    kappa = C * (1 - np.exp(-LAM * H))
    assert np.isclose(a.P[1, 1] - b.P[1, 1], 2 * kappa**2 * P[2, 2] ** 2, rtol=1e-9)
    assert np.array_equal(a.x, b.x)
    assert np.allclose(np.delete(np.delete(a.P - b.P, 1, 0), 1, 1), 0.0, atol=1e-18)


def _toy_start():
    m = np.array([0.2, 0.3, 1.0])
    sd = np.array([1e-2, 1e-3, 0.1])
    corr = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0], [0.5, 0.0, 1.0]])
    return m, corr * np.outer(sd, sd)


def test_ukf_stiff_step_is_exact_along_unknown_input():
    """The toy's flow is affine in ``(s, z)`` and quadratic in ``w``: the UKF's points along
    the load (Gauss-Hermite, fourth moment 3) give the closed-form mean and covariance."""
    m, P = _toy_start()
    f = UKF(StiffToy(), process_noise=1e-12, P0=P, measurement_noise=1.0)
    f.x = m.copy()
    f.predict(H, [U], None, [U], None)
    assert f._rate * H > 20
    mean, cov = closed_form(m, P)
    Lc = np.linalg.cholesky(cov)
    W = np.linalg.solve(Lc, np.linalg.solve(Lc, f.P).T)
    ratios = np.linalg.eigvalsh(0.5 * (W + W.T))
    assert np.allclose(ratios, 1.0, rtol=0, atol=1e-6), ratios
    # the points carry the second-order mean term kappa P_ww themselves
    assert np.allclose(np.linalg.solve(Lc, f.x - mean), 0.0, atol=1e-9)


def test_load_sigma_points_match_mean_covariance_and_fourth_moment():
    """Mean and covariance of ``P`` for one to four load components, weights positive; for
    up to three components every fourth moment of the load is a Gaussian's, along any
    direction of the load's subspace (not only its Cholesky axes): ``E[(u . z)^4] = 3`` for
    whitened load coordinates ``z`` and random unit ``u``, so a step quadratic in the load,
    ``z^T H z / 2`` with a full ``H``, gets the Gaussian variance ``tr(H H) / 2`` (the
    earlier points along each ``v_j`` alone gave half of it with two components)."""
    rng = np.random.default_rng(0)
    m, P = _toy_start()
    f = UKF(StiffToy(), process_noise=1e-12, P0=P, measurement_noise=1.0)
    for N, w in ((3, slice(2, 3)), (7, slice(1, 3)), (8, slice(5, 8)), (9, slice(0, 4))):
        nw = w.stop - w.start
        A = rng.normal(size=(N, N))
        Pn = A @ A.T + 0.1 * np.eye(N)
        x = rng.normal(size=N)
        X, Wt = f.load_sigma_points(x, Pn, w)
        npts = N + 1 + (nw if nw > 3 else 2 * nw * nw - nw)   # 2 n_w^2 load points
        assert len(X) == npts and np.all(Wt > 0)
        assert np.isclose(Wt.sum(), 1.0)
        assert np.allclose(Wt @ X, x, atol=1e-12)
        D = X - x
        assert np.allclose((D.T * Wt) @ D, Pn, atol=1e-10)
        if nw > 3:
            continue
        Lw = np.linalg.cholesky(Pn[w, w])
        Z = np.linalg.solve(Lw, D[:, w].T).T          # whitened load coordinates
        assert np.allclose((Z.T * Wt) @ Z, np.eye(nw), atol=1e-10)
        for _ in range(5):
            u = rng.normal(size=nw)
            u /= np.linalg.norm(u)
            assert np.isclose(Wt @ (Z @ u) ** 4, 3.0)
            H = rng.normal(size=(nw, nw))
            H = H + H.T
            q = 0.5 * np.einsum("ki,ij,kj->k", Z, H, Z)
            var = Wt @ (q - Wt @ q) ** 2
            assert np.isclose(var, 0.5 * np.trace(H @ H))
    X, Wt = f.load_sigma_points(m, P, slice(2, 3))
    e = (X - m)[:, 2] / np.sqrt(P[2, 2])
    assert np.isclose(Wt @ e**4, 3.0)
