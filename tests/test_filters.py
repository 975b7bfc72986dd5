"""EKF and UKF (issue 10): they match filterpy 2.0 on a linear system, keep the covariance
symmetric positive definite over a 60 s run of a richer plant, are consistent (NEES, NIS) on
a run with known noise, and use the model's exact output Jacobian."""

import numpy as np
import pytest
import scipy.linalg
from filterpy.kalman import (
    KalmanFilter,
    MerweScaledSigmaPoints,
    SimplexSigmaPoints,
    UnscentedKalmanFilter,
)

from tendoscope.errors import InputError
from tendoscope.estimation.ekf import EKF
from tendoscope.estimation.filtering import GVSSystem, LinearSystem
from tendoscope.estimation.load import LoadAugmentation
from tendoscope.estimation.ukf import UKF
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import preset
from tendoscope.simulation.inputs import Waveform
from tendoscope.simulation.simulate import simulate

G = (0.0, 0.0, -9.81)

# a damped two-mass system with two position outputs
A = np.array([[0, 1, 0, 0], [-4, -0.4, 1, 0], [0, 0, 0, 1], [1, 0, -9, -0.2]], dtype=float)
B = np.array([[0], [1], [0], [0.5]])
C = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], dtype=float)
QC = np.diag([0.01, 0.1, 0.02, 0.2]) ** 2
RM = np.diag([0.05, 0.03]) ** 2
P0 = np.diag([0.5, 1.0, 0.3, 0.7]) ** 2
X0 = np.array([0.1, 0.0, -0.2, 0.0])


def _discrete(h):
    """Textbook first-order-hold discretisation (scipy): F, the input matrices [B0, B1] of
    ``x_k = F x_{k-1} + B0 u_{k-1} + B1 u_k`` (u linear between the samples) and Van Loan's Qd
    (well conditioned here: h |lambda| is small)."""
    N = 4
    M = np.zeros((2 * N, 2 * N))
    M[:N, :N] = -A * h
    M[:N, N:] = QC * h
    M[N:, N:] = A.T * h
    E = scipy.linalg.expm(M)
    F = E[N:, N:].T
    # [[A h, B h, 0], [0, 0, I], [0, 0, 0]]: G0 = int e^{A(h-s)} B ds, G1 = int e^{A(h-s)} B s/h ds
    Z = np.zeros((N + 2, N + 2))
    Z[:N, :N] = A * h
    Z[:N, N:N + 1] = B * h
    Z[N, N + 1] = 1.0
    Ez = scipy.linalg.expm(Z)
    G0, G1 = Ez[:N, N:N + 1], Ez[:N, N + 1:]
    return F, np.c_[G0 - G1, G1], F @ E[:N, N:]


@pytest.mark.parametrize("kind", ["ekf", "ukf-merwe", "ukf-simplex"])
def test_filters_match_filterpy_on_a_linear_system(kind):
    h = 0.01
    F, Bd, Qd = _discrete(h)
    rng = np.random.default_rng(0)
    K = 200
    t = np.arange(K) * h
    u = np.sin(3 * t)[:, None]
    y = rng.normal(size=(K, 2)) * 0.05
    sysm = LinearSystem(A, B, C)
    if kind == "ekf":
        ours = EKF(sysm, process_noise=QC, measurement_noise=RM, P0=P0, x0=X0)
        ref = KalmanFilter(4, 2, 2)
        ref.F, ref.B, ref.H, ref.Q, ref.R = F, Bd, C, Qd, RM
    else:
        pts = (MerweScaledSigmaPoints(4, 1.0, 2.0, 0.0) if kind == "ukf-merwe" else SimplexSigmaPoints(4))
        ours = UKF(sysm, process_noise=QC, measurement_noise=RM, P0=P0, x0=X0, points=kind[4:])
        ref = UnscentedKalmanFilter(4, 2, h, hx=lambda x: C @ x,
                                    fx=lambda x, dt, u=None: F @ x + Bd @ u, points=pts)
        ref.Q, ref.R = Qd, RM
        ref.sigmas_f = pts.sigma_points(X0, P0)   # filterpy corrects with the drawn points
    ref.x, ref.P = X0.copy(), P0.copy()
    err = 0.0
    for k in range(K):
        e = ours.update(t[k], y[k], u[k])
        if k:
            ref.predict(u=np.r_[u[k - 1], u[k]])
        ref.update(y[k])
        err = max(err, np.abs(e.q - ref.x).max(), np.abs(e.P - ref.P).max() / np.abs(ref.P).max())
        assert np.allclose(e.innovation, ref.y, rtol=0, atol=1e-10)
    assert err < 1e-10


def test_output_jacobian_is_exact_and_load_columns_match_finite_differences():
    """H = [Ba^T, 0] is d y_a / d q (central differences of the model's y_a), and the
    load columns of the Jacobian are d f / d w (f is linear in w)."""
    m = GVSModel(preset("paper-3tendon"), "ky=1,kz=1,ex=0", Loads(G))
    sysm = GVSSystem(m, LoadAugmentation(m, components=["Fy@0.25m", "Fz@0.25m"]))
    rng = np.random.default_rng(3)
    x = np.r_[0.4 * rng.normal(size=m.n), rng.normal(size=m.n), 0.1, -0.2]
    H = sysm.H(x)
    for j in range(m.n):
        d = np.zeros(sysm.nx)
        d[j] = 1e-6
        fd = (sysm.h(x + d) - sysm.h(x - d)) / 2e-6
        assert np.allclose(H[:, j], fd, rtol=1e-6, atol=1e-10)
    ua = np.array([-1.0, -0.5, 0.0])
    J = sysm.jacobian(x, ua)
    for j in range(2 * m.n, sysm.nx):
        d = np.zeros(sysm.nx)
        d[j] = 1e-3
        fd = (sysm.f(x + d, ua) - sysm.f(x - d, ua)) / 2e-3
        assert np.allclose(J[:, j], fd, rtol=1e-8, atol=1e-8 * np.abs(fd).max())


@pytest.fixture(scope="module")
def plant_run_60s():
    """60 s of a 3-DoF one-tendon plant (ky=2) pulled by a slow sine, 100 Hz."""
    plant = GVSModel(preset("paper-1tendon"), "ky=2", Loads(G))
    sim = simulate(plant, 60.0, Waveform("sine", 1, 3.0, 2.0), dt_out=0.01, rtol=1e-6, atol=1e-8)
    assert sim.success
    return sim


@pytest.mark.parametrize("cls", [EKF, UKF])
def test_covariance_stays_spd_over_a_60s_run(plant_run_60s, cls):
    sim = plant_run_60s
    m = GVSModel(preset("paper-1tendon"), "ky=1", Loads(G))   # observer poorer than the plant
    f = cls(m, load=LoadAugmentation(m))
    worst, sym = np.inf, 0.0
    for k in range(len(sim.t)):
        e = f.update(sim.t[k], sim.y_a[k], sim.u_a[k])
        assert e.status == "ok"
        sym = max(sym, np.abs(e.P - e.P.T).max())
        np.linalg.cholesky(e.P)          # raises if not positive definite
        worst = min(worst, np.linalg.eigvalsh(e.P).min())
    assert worst > 0 and sym == 0.0
    tip = np.array([m.tip(q)[0] for q in [f.x[:m.n]]])[0]
    assert np.linalg.norm(tip - sim.tip[-1]) < 0.01   # and it still tracks the plant


def test_nees_and_nis_are_consistent_with_known_noise():
    """Truth: the model itself (same basis, a consistency test of the filters' covariance
    bookkeeping, not of the model) driven by a random-walk tip force of known intensity,
    integrated by the stiff Radau integrator; tendon lengths with known white noise. Mean
    NEES over the run near nx and mean NIS near n_y (time-correlated samples: +-30 %)."""
    rng = np.random.default_rng(1)
    robot = preset("paper-1tendon")
    L = robot.rod.L
    plant = GVSModel(robot, "ky=1", Loads(G, (PointLoad(L, (0.0, 0.0, 1.0)),)))
    h, T = 0.01, 5.0
    K = int(round(T / h)) + 1
    sig_w, sig_y = 0.05, 2e-5
    w = np.cumsum(np.r_[0.0, rng.normal(size=K - 1) * sig_w * np.sqrt(h)])
    tk = np.arange(K) * h
    sim = simulate(plant, T, Waveform("sine", 1, 2.0, 3.0), lambda t: np.array([1.0, np.interp(t, tk, w)]),
                   dt_out=h, rtol=1e-8, atol=1e-10)
    assert sim.success and len(sim.t) == K
    y = sim.y_a + rng.normal(size=sim.y_a.shape) * sig_y
    truth = np.c_[sim.q, sim.qdot, w]
    m = GVSModel(robot, "ky=1", Loads(G))
    n = m.n
    for cls in (EKF, UKF):
        aug = LoadAugmentation(m, load_noise=sig_w, components=["Fz@0.25m"])
        f = cls(m, load=aug, process_noise=np.r_[np.full(2 * n, 1e-4), sig_w], measurement_noise=sig_y,
                P0=np.r_[np.full(n, 1e-3), np.full(n, 1e-2), 0.01], x0=truth[0, :2 * n])
        nees, nis = [], []
        for k in range(K):
            e = f.update(sim.t[k], y[k], sim.u_a[k])
            d = np.r_[e.q, e.qdot, e.load.values[2]] - truth[k]
            nees.append(d @ np.linalg.solve(e.P, d))
            nis.append(e.innovation @ np.linalg.solve(f.S, e.innovation))
        mean_nees, mean_nis = np.mean(nees[100:]), np.mean(nis[100:])
        assert 0.7 * f.nx < mean_nees < 1.3 * f.nx, (cls.name, mean_nees)
        assert 0.7 < mean_nis < 1.3, (cls.name, mean_nis)


def test_bad_filter_inputs_are_one_line_errors():
    m = GVSModel(preset("paper-1tendon"), "ky=1", Loads(G))
    with pytest.raises(InputError, match="measurement_noise"):
        EKF(m, measurement_noise=-1.0)
    with pytest.raises(InputError, match="process_noise"):
        UKF(m, process_noise=[1.0, 2.0])
    with pytest.raises(InputError, match="points"):
        UKF(m, points="julier")
    f = EKF(m)
    with pytest.raises(InputError, match="y_a"):
        f.update(0.0, [np.nan], [0.0])
    f.update(0.0, [0.0], [0.0])
    with pytest.raises(InputError, match="t"):
        f.update(0.0, [0.0], [0.0])


def test_a_failed_step_holds_the_estimate_and_restarts_the_covariance():
    m = GVSModel(preset("paper-1tendon"), "ky=1", Loads(G))
    f = UKF(m)
    f.update(0.0, [0.0], [0.0])
    x = f.x.copy()
    f.P = -np.eye(f.nx)          # not positive definite: the next Cholesky fails
    with pytest.warns(RuntimeWarning, match="covariance restarted"):
        e = f.update(0.01, [0.0], [0.0])
    assert e.status == "diverged" and np.array_equal(f.x, x) and np.array_equal(f.P, f.P0)
    assert f.update(0.02, [0.0], [0.0]).status == "ok"


class _SlavedMode(LinearSystem):
    """``s' = c``, ``z' = -lam (z - s^2 / 2)``: a stiff mode ``z`` slaved to a drifting
    slow one, quasi-static manifold ``z = s^2 / 2`` whose slope changes over the step."""

    def __init__(self, lam, c):
        super().__init__(np.zeros((2, 2)), np.zeros((2, 1)), np.array([[1.0, 0.0]]))
        self.lam, self.c = lam, c

    def f(self, x, u_a, u_e=None):
        return np.array([self.c, -self.lam * (x[1] - 0.5 * x[0] ** 2)])

    def f_many(self, X, u_a, u_e=None):
        return np.array([self.f(x, u_a) for x in X])

    def jacobian(self, x, u_a, u_e=None):
        return np.array([[0.0, 0.0], [self.lam * x[0], -self.lam]])


@pytest.mark.parametrize("cls", [EKF, UKF])
def test_stiff_step_covariance_follows_the_exact_flow_jacobian(cls):
    """On a stiff step (h lam = 100) the predicted covariance carries the Jacobian of the
    flow: the stiff coordinate ends on the manifold of the end of the interval. Closed form
    of ``dz(h)/ds(0) = s0 (1 - e^{-lam h}) + c (h - (1 - e^{-lam h}) / lam)``: 1.198 here; the
    frozen-Jacobian ``e^{h J}`` of before gave the slope at the start, 1.0 (17 % off, an EKF
    NEES of about 100 for 17 states on ``compliance:ky=5,ex=1`` in benchmarks/nees.py)."""
    lam, c, h, s0 = 1e4, 20.0, 0.01, 1.0
    sd_s = 1e-4
    f = cls(_SlavedMode(lam, c), process_noise=1e-12, measurement_noise=1.0,
            P0=np.array([sd_s, 1e-9]), x0=np.array([s0, 0.5 * s0**2]))
    f.predict(h, np.zeros(1), None, np.zeros(1), None)
    e = np.exp(-lam * h)
    exact = s0 * (1 - e) + c * (h - (1 - e) / lam)
    slope = f.P[1, 0] / f.P[0, 0]
    assert f.P[0, 0] == pytest.approx(sd_s**2, rel=1e-6)
    assert slope == pytest.approx(exact, rel=5e-3)
    assert f.x[0] == pytest.approx(s0 + c * h, rel=1e-12)
    # the mean of the stiff coordinate against the exact flow (quadrature): one second-order
    # step over h is 3 % off (c^2 h^2 / 2), the substeps of a stiff prediction 0.2 %
    import scipy.integrate

    z = np.exp(-lam * h) * 0.5 * s0**2 + scipy.integrate.quad(
        lambda tau: 0.5 * lam * np.exp(-lam * (h - tau)) * (s0 + c * tau) ** 2, 0.0, h, epsabs=1e-14, limit=200)[0]
    assert f.x[1] == pytest.approx(z, rel=5e-3)
