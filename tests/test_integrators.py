"""Tests of tendoscope.simulation.integrators, each against an independent exact answer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from tendoscope.errors import InputError
from tendoscope.simulation.integrators import (
    INTEGRATORS,
    RECOMMENDED,
    RK4,
    RK45,
    Adaptive,
    Implicit,
    Integrator,
    Radau5,
    Solution,
    Stiff,
    UsesJacobian,
    get_integrator,
)

# ---------------------------------------------------------------- problems

A_OSC = np.array([[0.0, 1.0], [-4.0, -0.4]])  # damped oscillator, x = [q, qdot]


def lin(A):
    def f(t, x):
        return A @ x

    return f


def stiff_matrix():
    """Symmetric 2x2 matrix with eigenvalues -1 and -1e5 in a rotated basis."""
    c, s = math.cos(0.3), math.sin(0.3)
    Q = np.array([[c, -s], [s, c]])
    return Q @ np.diag([-1.0, -1e5]) @ Q.T


def forced_oscillator(m=0.5, c=0.3, k=8.0, F0=1.2, w=3.0, q0=0.2, v0=-0.5):
    """m q'' + c q' + k q = F0 cos(w t): rhs, jac and exact solution."""

    def f(t, x):
        return np.array([x[1], (F0 * math.cos(w * t) - c * x[1] - k * x[0]) / m])

    def jac(t, x):
        return np.array([[0.0, 1.0], [-k / m, -c / m]])

    # particular solution qp = a cos wt + b sin wt
    M = np.array([[k - m * w * w, c * w], [-c * w, k - m * w * w]])
    a, b = np.linalg.solve(M, [F0, 0.0])
    wn = math.sqrt(k / m)
    zeta = c / (2 * math.sqrt(k * m))
    wd = wn * math.sqrt(1 - zeta * zeta)
    sig = zeta * wn
    # homogeneous part e^{-sig t}(C1 cos wd t + C2 sin wd t)
    C1 = q0 - a
    C2 = (v0 - b * w + sig * C1) / wd

    def exact(t):
        t = np.asarray(t, dtype=float)
        e = np.exp(-sig * t)
        q = e * (C1 * np.cos(wd * t) + C2 * np.sin(wd * t)) + a * np.cos(w * t) + b * np.sin(w * t)
        v = (
            e * (-sig * (C1 * np.cos(wd * t) + C2 * np.sin(wd * t)))
            + e * (wd * (-C1 * np.sin(wd * t) + C2 * np.cos(wd * t)))
            - a * w * np.sin(w * t)
            + b * w * np.cos(w * t)
        )
        return np.stack([q, v], axis=-1)

    return f, jac, exact, np.array([q0, v0])


def pendulum(t, x):
    return np.array([x[1], -9.81 * math.sin(x[0]) - 0.1 * x[1]])


ADAPTIVE = [RK45, Radau5]


def rel_err(x, ref):
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


# ---------------------------------------------------------------- RK4


def test_rk4_fourth_order_on_linear_ode():
    x0 = np.array([1.0, 0.0])
    T = 2.0
    exact = expm(A_OSC * T) @ x0
    errs = []
    for dt in (0.1, 0.05, 0.025):
        sol = RK4(dt).integrate(lin(A_OSC), (0.0, T), x0)
        assert sol.success
        assert sol.t[-1] == T and sol.n_steps == round(T / dt)
        assert sol.x.shape == (sol.n_steps + 1, 2)
        errs.append(np.max(np.abs(sol.x[-1] - exact)))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    for r in ratios:
        assert 14.0 < r < 18.0, ratios


def test_rk4_grid_and_short_last_step():
    sol = RK4(0.3).integrate(lin(A_OSC), (0.0, 1.0), [1.0, 0.0])
    np.testing.assert_allclose(sol.t, [0.0, 0.3, 0.6, 0.9, 1.0])
    assert sol.n_f_evals == 4 * 4  # FSAL-like reuse of the slope: 4 per step


# ---------------------------------------------------------------- accuracy


@pytest.mark.parametrize("cls", ADAPTIVE)
@pytest.mark.parametrize("rtol", [1e-4, 1e-7])
def test_adaptive_meets_tolerance_riccati(cls, rtol):
    # x' = -x^2, x(0) = 1  ->  x = 1 / (1 + t)
    sol = cls(rtol=rtol, atol=rtol * 1e-3).integrate(lambda t, x: -x * x, (0.0, 10.0), [1.0])
    assert sol.success, sol.message
    exact = 1.0 / (1.0 + sol.t)
    err = np.max(np.abs(sol.x[:, 0] - exact) / exact)
    assert err < rtol, err
    assert sol.t[0] == 0.0 and sol.t[-1] == 10.0
    assert np.all(np.diff(sol.t) > 0)


@pytest.mark.parametrize("cls", ADAPTIVE)
def test_adaptive_meets_tolerance_pendulum(cls):
    x0 = np.array([2.5, 0.0])  # large-amplitude, nonlinear, ~5 periods
    t_eval = np.linspace(0.0, 10.0, 41)
    ref = solve_ivp(pendulum, (0, 10), x0, t_eval=t_eval, rtol=1e-12, atol=1e-12, method="DOP853")
    for rtol in (1e-5, 1e-8):
        sol = cls(rtol=rtol, atol=rtol).integrate(pendulum, (0.0, 10.0), x0, t_eval=t_eval)
        assert sol.success, sol.message
        np.testing.assert_array_equal(sol.t, t_eval)
        err = rel_err(sol.x, ref.y.T)
        # the tolerance bounds the local error per step; the global (phase)
        # error of this oscillator accumulates over the periods: RK45 ends at
        # about 20 rtol (as does scipy's RK45), Radau5 (conservative 3rd-order
        # error estimate for an order-5 method) well below rtol
        assert err < (40 * rtol if cls is RK45 else rtol), err
        if cls is RK45:
            other = solve_ivp(pendulum, (0, 10), x0, t_eval=t_eval, rtol=rtol, atol=rtol)
            assert err < 2 * rel_err(other.y.T, ref.y.T)


@pytest.mark.parametrize("use_jac", [True, False])
def test_all_integrators_on_forced_damped_oscillator(use_jac):
    f, jac, exact, x0 = forced_oscillator()
    t_eval = np.linspace(0.0, 8.0, 81)
    ref = exact(t_eval)
    cases = [
        (RK4(1e-3), 1e-9),
        (RK45(rtol=1e-7, atol=1e-10), 1e-6),
        (Stiff(rtol=1e-7, atol=1e-10), 1e-6),
    ]
    for integ, tol in cases:
        sol = integ.integrate(f, (0.0, 8.0), x0, t_eval=t_eval, jac=jac if use_jac else None)
        assert sol.success, sol.message
        assert rel_err(sol.x, ref) < tol, (integ, rel_err(sol.x, ref))


# ---------------------------------------------------------------- stiffness


def test_stiff_solver_on_stiff_linear_system():
    A = stiff_matrix()
    x0 = np.array([1.0, 2.0])
    T = 1.0
    exact = expm(A * T) @ x0
    stiff = Stiff(rtol=1e-6, atol=1e-9).integrate(lin(A), (0.0, T), x0, jac=lambda t, x: A)
    fd = Stiff(rtol=1e-6, atol=1e-9).integrate(lin(A), (0.0, T), x0)  # FD Jacobian
    rk = RK45(rtol=1e-6, atol=1e-9).integrate(lin(A), (0.0, T), x0)
    for sol in (stiff, fd, rk):
        assert sol.success, sol.message
    assert stiff.n_jac_evals >= 1 and fd.n_jac_evals >= 1
    assert stiff.n_steps < 150
    assert rk.n_steps > 20 * stiff.n_steps  # RK45 is stability limited: h <~ 3.3e-5
    for sol in (stiff, fd):
        assert rel_err(sol.x[-1], exact) < 1e-5
    # all outputs (also the fast transient) are accurate
    ref = np.array([expm(A * t) @ x0 for t in stiff.t])
    assert np.max(np.abs(stiff.x - ref)) < 1e-5 * np.max(np.abs(x0))


def test_stiff_solver_is_l_stable():
    # huge h * lambda: the fast component must be damped, not amplified
    lam = -1e9
    sol = Stiff(rtol=1e-3, atol=1e-6, h0=0.1).integrate(
        lambda t, x: lam * (x - np.cos(t)), (0.0, 5.0), [3.0], jac=lambda t, x: np.array([[lam]])
    )
    assert sol.success
    assert abs(sol.x[-1, 0] - math.cos(5.0)) < 1e-6
    assert sol.n_steps < 60


def chain(n_mass=4, m=0.02):
    """Chain of masses, alternating soft / stiff+heavily-damped links (eig down to ~-8e4)."""
    k = np.where(np.arange(n_mass) % 2 == 0, 40.0, 4e3)
    c = np.where(np.arange(n_mass) % 2 == 0, 0.02, 800.0)
    Kl = np.zeros((n_mass, n_mass))
    Cl = np.zeros((n_mass, n_mass))
    for i in range(n_mass):
        for L, w in ((Kl, k[i]), (Cl, c[i])):
            L[i, i] += w
            if i:
                L[i - 1, i - 1] += w
                L[i - 1, i] -= w
                L[i, i - 1] -= w
    N = n_mass
    A = np.block([[np.zeros((N, N)), np.eye(N)], [-Kl / m, -Cl / m]])
    bvec = np.zeros(2 * N)
    bvec[-1] = 1.0 / m

    def f(t, x):
        return A @ x + bvec * (0.3 * math.sin(2 * math.pi * 1.5 * t))

    return f, A


def test_stiff_mechanical_chain_vs_reference():
    f, A = chain()
    assert np.linalg.eigvals(A).real.min() < -7e4
    x0 = np.zeros(A.shape[0])
    t_eval = np.linspace(0, 1.0, 11)
    ref = solve_ivp(f, (0, 1.0), x0, method="Radau", rtol=1e-11, atol=1e-14, jac=A, t_eval=t_eval)
    for jac in (lambda t, x: A, None):
        sol = Stiff(rtol=1e-6, atol=1e-10).integrate(f, (0, 1.0), x0, t_eval=t_eval, jac=jac)
        assert sol.success, sol.message
        assert rel_err(sol.x, ref.y.T) < 1e-5
        assert sol.n_steps < 1000


# ---------------------------------------------------------------- t_eval


@pytest.mark.parametrize(
    "integ", [RK4(0.01), RK45(rtol=1e-9, atol=1e-12), Radau5(rtol=1e-9, atol=1e-12)]
)
def test_t_eval_dense_output(integ):
    x0 = np.array([1.0, 0.0])
    t_eval = np.concatenate([[0.0], np.sort(np.random.default_rng(1).uniform(0, 3, 50)), [3.0]])
    sol = integ.integrate(lin(A_OSC), (0.0, 3.0), x0, t_eval=t_eval)
    assert sol.success
    np.testing.assert_array_equal(sol.t, t_eval)
    assert sol.x.shape == (t_eval.size, 2)
    ref = np.array([expm(A_OSC * t) @ x0 for t in t_eval])
    assert np.max(np.abs(sol.x - ref)) < 1e-7
    np.testing.assert_array_equal(sol.x[0], x0)


def test_t_eval_does_not_change_the_steps():
    x0 = np.array([1.0, 0.0])
    for integ in (RK4(0.01), RK45(), Radau5()):
        a = integ.integrate(lin(A_OSC), (0.0, 3.0), x0)
        b = integ.integrate(lin(A_OSC), (0.0, 3.0), x0, t_eval=[0.5, 1.2345, 3.0])
        assert a.n_steps == b.n_steps
        np.testing.assert_allclose(b.x[-1], a.x[-1], rtol=0, atol=1e-14)


def test_t_eval_edge_cases():
    x0 = [1.0, 0.0]
    for integ in (RK4(0.1), RK45(), Radau5()):
        empty = integ.integrate(lin(A_OSC), (0.0, 1.0), x0, t_eval=[])
        assert empty.success and empty.t.shape == (0,) and empty.x.shape == (0, 2)
        dup = integ.integrate(lin(A_OSC), (0.0, 1.0), x0, t_eval=[0.0, 0.5, 0.5, 1.0])
        np.testing.assert_array_equal(dup.x[1], dup.x[2])
        with pytest.raises(InputError, match="sorted"):
            integ.integrate(lin(A_OSC), (0.0, 1.0), x0, t_eval=[0.5, 0.2])
        with pytest.raises(InputError, match="inside t_span"):
            integ.integrate(lin(A_OSC), (0.0, 1.0), x0, t_eval=[0.5, 1.5])


# ---------------------------------------------------------------- failures


def f_nan(t, x):
    out = np.array([1.0, -x[1], 0.0])
    if t > 0.5:
        out[1] = np.nan
    return out


@pytest.mark.parametrize("integ", [RK4(0.01), RK45(), Radau5()])
def test_nan_detection(integ):
    sol = integ.integrate(f_nan, (0.0, 2.0), [0.0, 1.0, 0.0])
    assert not sol.success
    assert "non-finite" in sol.message
    assert "[1]" in sol.message  # names the component
    assert "t=0.5" in sol.message  # and the time
    assert np.isfinite(sol.x).all()
    assert sol.t[-1] <= 0.5 + 1e-9


@pytest.mark.parametrize("integ", [RK4(0.01), RK45(), Radau5()])
def test_blow_up_reports_failure(integ):
    with np.errstate(over="ignore", invalid="ignore"):
        sol = integ.integrate(lambda t, x: x * x, (0.0, 2.0), [1.0])  # x = 1/(1-t)
    assert not sol.success
    assert np.isfinite(sol.x).all()
    assert 0.9 < sol.t[-1] < 1.1


@pytest.mark.parametrize("integ", [RK4(0.01), RK45(), Radau5()])
def test_nonfinite_initial_derivative(integ):
    def f(t, x):
        return np.array([x[1], np.inf])

    sol = integ.integrate(f, (0.0, 1.0), [1.0, 1.0])
    assert not sol.success
    assert "t=0" in sol.message and "dx/dt[1]=inf" in sol.message
    assert sol.t.tolist() == [0.0] and sol.x.shape == (1, 2)


def test_max_steps():
    sol = RK45(max_steps=10).integrate(lin(stiff_matrix()), (0.0, 1.0), [1.0, 1.0])
    assert not sol.success and "max_steps" in sol.message


def test_input_validation():
    f = lin(A_OSC)
    with pytest.raises(InputError, match="tf > t0"):
        RK45().integrate(f, (1.0, 0.0), [1.0, 0.0])
    with pytest.raises(InputError, match="1-D"):
        RK45().integrate(f, (0.0, 1.0), [[1.0, 0.0]])
    with pytest.raises(InputError, match="not finite"):
        RK45().integrate(f, (0.0, 1.0), [np.nan, 0.0])
    with pytest.raises(InputError, match="returned 3 values"):
        RK45().integrate(lambda t, x: np.zeros(3), (0.0, 1.0), [1.0, 0.0])
    with pytest.raises(InputError, match="jac"):
        Radau5().integrate(f, (0.0, 1.0), [1.0, 0.0], jac=lambda t, x: np.eye(3))
    with pytest.raises(InputError):
        RK45(atol=0.0)
    with pytest.raises(InputError):
        RK4(dt=-1.0)
    with pytest.raises(InputError, match="shape"):
        RK45(atol=[1e-6, 1e-6, 1e-6]).integrate(f, (0.0, 1.0), [1.0, 0.0])


def test_list_returning_rhs_and_per_component_atol():
    def f(t, x):
        return [x[1], -4.0 * x[0] - 0.4 * x[1]]

    x0 = np.array([1.0, 0.0])
    exact = expm(A_OSC * 2.0) @ x0
    for integ in (RK4(0.01), RK45(atol=[1e-10, 1e-9]), Radau5(atol=[1e-10, 1e-9])):
        sol = integ.integrate(f, (0.0, 2.0), x0)
        assert sol.success
        assert np.max(np.abs(sol.x[-1] - exact)) < 1e-5


# ---------------------------------------------------------------- progress


@pytest.mark.parametrize("integ", [RK4(1e-4), RK45(rtol=1e-10), Radau5(rtol=1e-10)])
def test_progress_is_throttled_and_monotone(integ):
    calls = []
    sol = integ.integrate(lin(A_OSC), (0.0, 3.0), [1.0, 0.0], progress=calls.append)
    assert sol.success
    assert 2 <= len(calls) <= 102
    assert calls[0] == 0.0 and calls[-1] == 1.0
    assert all(0.0 <= c <= 1.0 for c in calls)
    assert all(b >= a for a, b in zip(calls, calls[1:], strict=False))


# ---------------------------------------------------------------- registry


def test_get_integrator_and_markers():
    assert RECOMMENDED == "stiff"
    stiff = get_integrator(RECOMMENDED, rtol=1e-4)
    assert isinstance(stiff, Radau5) and isinstance(stiff, Integrator)
    assert isinstance(stiff, Adaptive) and isinstance(stiff, Implicit)
    assert isinstance(stiff, UsesJacobian)
    assert Stiff is Radau5
    assert isinstance(get_integrator("radau5"), Radau5)
    rk45 = get_integrator("RK45", atol=1e-8)
    assert isinstance(rk45, RK45) and isinstance(rk45, Adaptive)
    assert not isinstance(rk45, Implicit) and not isinstance(rk45, UsesJacobian)
    rk4 = get_integrator("rk4", dt=1e-3)
    assert isinstance(rk4, RK4) and not isinstance(rk4, Adaptive)
    for name in ("rk45", "rk4", "stiff", "radau5"):
        assert name in INTEGRATORS


def test_get_integrator_errors():
    with pytest.raises(InputError) as exc:
        get_integrator("euler")
    for name in ("rk45", "rk4", "stiff", "radau5"):
        assert repr(name) in str(exc.value)
    with pytest.raises(TypeError, match="dt"):
        get_integrator("rk4")  # dt is required
    with pytest.raises(TypeError):
        get_integrator("rk45", dt=0.1)


def test_solution_fields():
    sol = RK45().integrate(lin(A_OSC), (0.0, 1.0), [1.0, 0.0])
    assert isinstance(sol, Solution)
    assert sol.method == "rk45" and sol.success and sol.message
    assert sol.n_f_evals == 6 * (sol.n_steps + sol.n_rejected) + 2  # + f(t0) + initial step
    assert sol.n_jac_evals == 0
    assert "rk45" in repr(sol)
