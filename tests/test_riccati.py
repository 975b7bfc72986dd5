"""Tests of tendoscope.estimation.riccati against scipy.linalg.solve_continuous_are.

Filter ARE: 0 = F P + P F^T - P C^T R^-1 C P + Q with F = A + alpha I; scipy solves the
dual control ARE, so the reference is solve_continuous_are(a=F.T, b=C.T, q=Q, r=R).
"""

import numpy as np
import pytest
import scipy.linalg

from tendoscope.errors import InputError
from tendoscope.estimation.pbh import pbh_test
from tendoscope.estimation.riccati import (
    RiccatiResult,
    RiccatiSolver,
    solve_filter_are,
)

RTOL = 1e-8


def ref_P(A, C, Q, R, alpha):
    n = A.shape[0]
    return scipy.linalg.solve_continuous_are((A + alpha * np.eye(n)).T, C.T, Q, R)


def rel(P, Pref):
    return np.linalg.norm(P - Pref) / np.linalg.norm(Pref)


def random_problem(rng, n, m, alpha, n_unstable):
    """A + alpha I with exactly n_unstable eigenvalues in Re > 0 (generically detectable)."""
    M = rng.standard_normal((n, n)) / np.sqrt(n)
    re = np.sort(np.linalg.eigvals(M).real)[::-1]
    k = min(n_unstable, n - 1)
    A = M - (0.5 * (re[k - 1] + re[k]) + alpha) * np.eye(n)
    C = rng.standard_normal((m, n))
    B = rng.standard_normal((n, n)) / np.sqrt(n)
    Q = 0.1 * B @ B.T + 0.05 * np.eye(n)
    D = rng.standard_normal((m, m))
    R = 0.01 * (D @ D.T + m * np.eye(m))
    return A, C, Q, R


def check_solution(res, A, C, Q, R, alpha, rtol=RTOL):
    assert isinstance(res, RiccatiResult)
    assert res.ok, res.message
    assert res.status == "ok"
    P = res.P
    assert P.shape == A.shape and np.all(np.isfinite(P))
    assert np.array_equal(P, P.T)
    assert rel(P, ref_P(A, C, Q, R, alpha)) < rtol
    # independent check of the stabilising property: eig(A - L C) left of -alpha
    L = P @ C.T @ np.linalg.inv(R)
    assert np.max(np.linalg.eigvals(A - L @ C).real) < -alpha
    assert 0.0 <= res.residual < 1e-10


# 24 cases, n = 2..20, m = 1..4, 1..3 unstable modes, alpha 0 or > 0
CASES = [
    (n, m, alpha, k)
    for (n, m, alpha, k) in zip(
        [2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 2, 6, 10, 14, 20],
        [1, 2, 1, 3, 2, 4, 1, 2, 3, 4, 1, 2, 3, 4, 1, 2, 3, 4, 2, 2, 1, 1, 4, 1],
        [
            0.0,
            0.5,
            0.2,
            0.0,
            1.0,
            0.3,
            0.0,
            0.5,
            0.1,
            0.0,
            0.2,
            0.7,
            0.0,
            0.4,
            0.0,
            0.3,
            0.1,
            0.0,
            0.5,
            2.0,
            0.0,
            0.3,
            0.0,
            0.2,
        ],
        [1, 1, 2, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 1, 2, 3, 2, 1],
        strict=True,
    )
]


@pytest.mark.parametrize("n,m,alpha,k", CASES)
def test_agrees_with_scipy_cold_and_warm(n, m, alpha, k):
    rng = np.random.default_rng(1000 * n + 10 * m + k)
    A, C, Q, R = random_problem(rng, n, m, alpha, k)

    cold = solve_filter_are(A, C, Q, R, alpha)
    check_solution(cold, A, C, Q, R, alpha)
    assert cold.method in ("hamiltonian", "scipy")

    # warm start: the solution for a perturbed A (1% relative)
    E = rng.standard_normal((n, n))
    A_pert = A + 1e-2 * np.linalg.norm(A) * E / np.linalg.norm(E)
    P0 = ref_P(A_pert, C, Q, R, alpha)
    warm = solve_filter_are(A, C, Q, R, alpha, P0=P0)
    check_solution(warm, A, C, Q, R, alpha)
    if np.max(np.linalg.eigvals(A + alpha * np.eye(n) - P0 @ C.T @ np.linalg.solve(R, C)).real) < 0:
        # warm start stabilising -> Newton-Kleinman must have been used
        assert warm.method == "newton-kleinman"
        assert 1 <= warm.iterations <= 8


@pytest.mark.parametrize("extrapolate", [False, True])
def test_solver_along_slowly_varying_trajectory(extrapolate):
    rng = np.random.default_rng(7)
    n, m, alpha = 12, 3, 0.3
    A0, C, Q, R = random_problem(rng, n, m, alpha, 2)
    A1 = rng.standard_normal((n, n)) / np.sqrt(n)
    A2 = rng.standard_normal((n, n)) / np.sqrt(n)
    solver = RiccatiSolver(n, m, Q, R, alpha, extrapolate=extrapolate)
    methods, its = [], []
    for t in np.linspace(0.0, 1.0, 60):  # 60 samples: A(t) changes ~1e-2 per step
        A = A0 + 0.3 * np.sin(2 * t) * A1 + 0.2 * t * t * A2
        res = solver.solve(A, C)
        check_solution(res, A, C, Q, R, alpha)
        np.testing.assert_array_equal(solver.P, res.P)
        methods.append(res.method)
        its.append(res.iterations)
    assert methods[0] == "hamiltonian"
    assert all(mt == "newton-kleinman" for mt in methods[1:])
    assert max(its[1:]) <= 3
    if extrapolate:  # the predictor saves Newton steps on a smooth trajectory
        assert np.mean(its[2:]) <= 2.0


def undetectable_problem(rng, alpha, hidden):
    """Block diagonal A = diag(A1, hidden); C sees only the first block."""
    n1 = 4
    A1, C1, Q1, R = random_problem(rng, n1, 2, alpha, 1)
    h = np.atleast_2d(hidden)
    n2 = h.shape[0]
    A = scipy.linalg.block_diag(A1, h)
    C = np.hstack([C1, np.zeros((2, n2))])
    B = rng.standard_normal((n1 + n2, n1 + n2))
    Q = 0.1 * B @ B.T + 0.1 * np.eye(n1 + n2)
    return A, C, Q, R


@pytest.mark.parametrize(
    "alpha,hidden",
    [
        (0.0, [[0.5]]),  # unstable hidden mode
        (0.0, [[0.0]]),  # hidden integrator: Hamiltonian eigenvalue on the imaginary axis
        (0.0, [[0.0, 2.0], [-2.0, 0.0]]),  # hidden undamped oscillator
        (0.5, [[-0.2]]),  # stable hidden mode made unstable by the alpha shift
    ],
)
def test_undetectable_reports_not_detectable(alpha, hidden):
    rng = np.random.default_rng(3)
    A, C, Q, R = undetectable_problem(rng, alpha, hidden)
    n = A.shape[0]
    pbh = pbh_test(A, C, alpha)
    assert not pbh.detectable and pbh.margin_unstable < 1e-9
    for P0 in (None, np.eye(n)):
        res = solve_filter_are(A, C, Q, R, alpha, P0=P0)
        assert not res.ok
        assert res.status == "not_detectable", res.message
        assert res.message
        assert np.all(np.isfinite(res.P)) and np.isfinite(res.residual)
        expect = np.zeros((n, n)) if P0 is None else P0
        np.testing.assert_array_equal(res.P, expect)
    # the stateful solver: first call fails, warm start stays unset
    solver = RiccatiSolver(n, 2, Q, R, alpha)
    res = solver.solve(A, C)
    assert res.status == "not_detectable" and solver.P is None


def test_hidden_stable_mode_is_fine_without_shift():
    # same construction as above with a stable hidden mode and alpha = 0: detectable
    rng = np.random.default_rng(3)
    A, C, Q, R = undetectable_problem(rng, 0.0, [[-0.2]])
    assert pbh_test(A, C, 0.0).detectable
    check_solution(solve_filter_are(A, C, Q, R, 0.0), A, C, Q, R, 0.0)


def test_pbh_detectability_matches_observability_of_unstable_part():
    rng = np.random.default_rng(11)
    A, C, Q, R = random_problem(rng, 6, 1, 0.0, 2)
    pbh = pbh_test(A, C)
    assert pbh.detectable and pbh.observable and pbh.margin_unstable > 1e-6
    # independent: rank of the observability matrix (observable => detectable)
    O = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(6)])
    assert np.linalg.matrix_rank(O) == 6
    # a fully stable A is detectable with any C, even C = 0
    pbh0 = pbh_test(-np.eye(3), np.zeros((1, 3)))
    assert pbh0.detectable and not pbh0.observable and pbh0.margin_unstable == np.inf


@pytest.mark.parametrize("kind", ["zeros", "negative", "anti_stabilising", "tiny"])
def test_non_stabilising_warm_start_falls_back(kind):
    rng = np.random.default_rng(21)
    n, m, alpha = 8, 2, 0.2
    A, C, Q, R = random_problem(rng, n, m, alpha, 3)
    F = A + alpha * np.eye(n)
    Pref = ref_P(A, C, Q, R, alpha)
    if kind == "zeros":
        P0 = np.zeros((n, n))
    elif kind == "negative":
        P0 = -Pref
    elif kind == "tiny":
        P0 = 1e-8 * np.eye(n)
    else:
        # anti-stabilising solution of the same ARE (stabilising one of the -F problem)
        P0 = -scipy.linalg.solve_continuous_are(-F.T, C.T, Q, R)
    G = C.T @ np.linalg.solve(R, C)
    assert np.max(np.linalg.eigvals(F - P0 @ G).real) > 0  # really not stabilising
    res = solve_filter_are(A, C, Q, R, alpha, P0=P0)
    check_solution(res, A, C, Q, R, alpha)
    assert res.method == "hamiltonian"
    assert "not stabilising" in res.message

    solver = RiccatiSolver(n, m, Q, R, alpha)
    solver.reset(P0)
    check_solution(solver.solve(A, C), A, C, Q, R, alpha)


def test_newton_not_converged_falls_back():
    rng = np.random.default_rng(5)
    n, m, alpha = 10, 2, 0.0
    A, C, Q, R = random_problem(rng, n, m, alpha, 2)
    # stabilising but far warm start: 10 x the solution; allow only one Newton step
    P0 = 10.0 * ref_P(A, C, Q, R, alpha)
    res = solve_filter_are(A, C, Q, R, alpha, P0=P0, max_newton=1)
    check_solution(res, A, C, Q, R, alpha)
    assert res.method == "hamiltonian"
    assert "Newton-Kleinman failed" in res.message


def test_warm_start_equal_to_solution_needs_no_iteration():
    rng = np.random.default_rng(9)
    A, C, Q, R = random_problem(rng, 5, 1, 0.1, 1)
    P = solve_filter_are(A, C, Q, R, 0.1).P
    res = solve_filter_are(A, C, Q, R, 0.1, P0=P)
    check_solution(res, A, C, Q, R, 0.1)
    assert res.method == "newton-kleinman" and res.iterations == 0


def test_invalid_input_is_reported():
    rng = np.random.default_rng(2)
    A, C, Q, R = random_problem(rng, 4, 2, 0.0, 1)
    bad = [
        dict(R=-R),  # not positive definite
        dict(Q=Q + np.triu(np.ones((4, 4)), 1)),  # not symmetric
        dict(A=np.full((4, 4), np.nan)),
        dict(C=np.ones((2, 3))),
        dict(alpha=-1.0),
    ]
    for kw in bad:
        args = dict(A=A, C=C, Q=Q, R=R, alpha=0.0) | kw
        res = solve_filter_are(args["A"], args["C"], args["Q"], args["R"], args["alpha"])
        assert not res.ok and res.status == "invalid_input" and res.message
        assert np.all(np.isfinite(res.P))
    with pytest.raises(InputError):
        RiccatiSolver(4, 2, Q, -R, 0.0)


def test_non_finite_warm_start_is_ignored():
    rng = np.random.default_rng(4)
    A, C, Q, R = random_problem(rng, 6, 2, 0.0, 1)
    res = solve_filter_are(A, C, Q, R, 0.0, P0=np.full((6, 6), np.nan))
    check_solution(res, A, C, Q, R, 0.0)
    assert res.method == "hamiltonian" and "ignored" in res.message


@pytest.mark.parametrize("s,rtol", [(1e4, RTOL), (1e6, 1e-6)])
def test_small_R_large_Q_ill_conditioned(s, rtol):
    # very accurate sensors: P is huge in weakly observed directions
    rng = np.random.default_rng(0)
    A, C, Q, R = random_problem(rng, 10, 2, 0.1, 2)
    Qs, Rs = s * Q, R / s
    res = solve_filter_are(A, C, Qs, Rs, 0.1)
    assert res.ok, res.message
    assert rel(res.P, ref_P(A, C, Qs, Rs, 0.1)) < rtol
    # warm start from the solution of a slightly different problem
    warm = solve_filter_are(A * 1.001, C, Qs, Rs, 0.1, P0=res.P)
    assert warm.ok and warm.method == "newton-kleinman", warm.message
    assert rel(warm.P, ref_P(A * 1.001, C, Qs, Rs, 0.1)) < rtol


@pytest.mark.parametrize("n", [4, 10])
def test_semidefinite_Q(n):
    rng = np.random.default_rng(n)
    A, C, _, R = random_problem(rng, n, 2, 0.0, 2)
    b = rng.standard_normal((n, 1))
    Q = b @ b.T  # rank one
    Pref = ref_P(A, C, Q, R, 0.0)
    res = solve_filter_are(A, C, Q, R, 0.0)
    assert res.ok, res.message
    assert rel(res.P, Pref) < RTOL
    E = rng.standard_normal((n, n))
    warm = solve_filter_are(A + 1e-3 * E, C, Q, R, 0.0, P0=res.P)
    assert warm.ok, warm.message
    assert rel(warm.P, ref_P(A + 1e-3 * E, C, Q, R, 0.0)) < RTOL


@pytest.mark.parametrize("n", [3, 6, 12, 20])
def test_lyapunov_kernels_against_scipy(n):
    # the compiled Lyapunov solvers used inside Newton-Kleinman
    from tendoscope.estimation import riccati as ric

    rng = np.random.default_rng(40 + n)
    M = rng.standard_normal((n, n))
    ev = np.sort(np.linalg.eigvals(M).real)
    B = rng.standard_normal((n, n))
    W = B @ B.T + np.eye(n)
    A = np.ascontiguousarray(M - (ev[-1] + 0.5) * np.eye(n))  # Hurwitz
    Xref = scipy.linalg.solve_continuous_lyapunov(A, -W)
    solvers = [ric._lyap_sign] if n > 12 else [ric._lyap_sign, ric._lyap_kron]
    for f in solvers:
        X, code = f(A, W, 100) if f is ric._lyap_sign else f(A, W)
        assert code == 0 and rel(X, Xref) < 1e-10
    # exactly one unstable (real) eigenvalue: reported as not Hurwitz
    V = rng.standard_normal((n, n))
    lam = np.concatenate([[0.5], -np.linspace(1.0, 3.0, n - 1)])
    A1 = np.ascontiguousarray(V @ np.diag(lam) @ np.linalg.inv(V))
    for f in solvers:
        _, code = f(A1, W, 100) if f is ric._lyap_sign else f(A1, W)
        assert code == 1


def test_scipy_solution_accepted_up_to_accept_tol(monkeypatch):
    """Issue 19: when Newton-Kleinman and the direct solve both miss ``tol`` (ill-conditioned
    load-augmented SDRE problems, residual floors 1e-10 to 1e-9), scipy's verified stabilising
    solution is accepted up to ACCEPT_TOL instead of falling back to a stale gain; above it
    the solve still fails. The residual is set independently, by perturbing the exact P."""
    from tendoscope.estimation import riccati
    from tendoscope.estimation._riccati_kernels import _NOT_CONVERGED

    rng = np.random.default_rng(11)
    n, m, alpha = 6, 2, 0.5
    A, C, Q, R = random_problem(rng, n, m, alpha, 1)
    P = ref_P(A, C, Q, R, alpha)
    E = rng.standard_normal((n, n))
    E = (E + E.T) / np.linalg.norm(E + E.T) * np.linalg.norm(P)
    monkeypatch.setattr(riccati, "_run_cold", lambda *a: (None, _NOT_CONVERGED, 0, np.inf))
    for eps, ok in ((3e-10, True), (1e-6, False)):
        monkeypatch.setattr(riccati.scipy.linalg, "solve_continuous_are", lambda *a, e=eps: P + e * E)
        res = solve_filter_are(A, C, Q, R, alpha, tol=1e-12)
        assert res.ok is ok, res.message
        if ok:
            assert 1e-12 < res.residual <= riccati.ACCEPT_TOL and "accepted below ACCEPT_TOL" in res.message
            assert np.linalg.eigvals(A + alpha * np.eye(n) - res.P @ C.T @ np.linalg.solve(R, C)).real.max() < 0
        else:
            assert res.status == "not_converged"
