"""Benchmark of the filter-ARE solver (tendoscope.estimation.riccati) against scipy.

Filter ARE  0 = F P + P F^T - P C^T R^-1 C P + Q,  F = A + alpha I.
For each (n, m) it times, in microseconds per call:
  * scipy.linalg.solve_continuous_are(a=F.T, b=C.T, q=Q, r=R)
  * solve_filter_are(A, C, Q, R, alpha)            -- cold (Hamiltonian sign + polish)
  * RiccatiSolver.solve(A_k, C)                     -- warm Newton-Kleinman along a random
    walk A_{k+1} = A_k + 1e-3 ||A_k||_F E_k / ||E_k||_F (E_k Gaussian)
and reports the max relative Frobenius difference to scipy for cold and warm, and the
mean number of Newton iterations of the warm solves.  A second table runs RiccatiSolver
along a smooth trajectory A(t) with and without ``extrapolate=True``.  ``--lyap`` also
times the two compiled Lyapunov solvers (Kronecker/LU and sign iteration).

Timing: every call is timed individually, each sequence is repeated ``--repeats`` times,
the per-call minimum over repeats is taken and the median over calls is reported (robust
against other load on the machine).  Python-call overhead is included.  BLAS is pinned
to one thread (small matrices; a live observer runs on one core) unless
OPENBLAS_NUM_THREADS / OMP_NUM_THREADS / MKL_NUM_THREADS are already set.

Run:  python benchmarks/bench_riccati.py [--lyap] [--steps 200] [--traj-steps 500]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

from tendoscope.estimation import riccati as ric  # noqa: E402

ALPHA = 0.2


def make_problem(rng, n, m, n_unstable=2):
    """Random detectable problem: A + alpha I has ``n_unstable`` eigenvalues in Re > 0."""
    M = rng.standard_normal((n, n)) / np.sqrt(n)
    re = np.sort(np.linalg.eigvals(M).real)[::-1]
    k = min(n_unstable, n - 1)
    shift = 0.5 * (re[k - 1] + re[k])
    A = M - (shift + ALPHA) * np.eye(n)
    C = rng.standard_normal((m, n))
    B = rng.standard_normal((n, n)) / np.sqrt(n)
    Q = 0.1 * B @ B.T + 0.1 * np.eye(n)
    R = 0.01 * np.eye(m)
    return A, C, Q, R


def scipy_P(A, C, Q, R):
    n = A.shape[0]
    return scipy.linalg.solve_continuous_are((A + ALPHA * np.eye(n)).T, C.T, Q, R)


def timed_sequence(make_fn, args_list, repeats):
    """Median over calls of the per-call minimum over repeats (us); also the last outputs.

    ``make_fn()`` returns a fresh callable for each repeat (e.g. a new warmed-up solver).
    """
    times = np.empty((repeats, len(args_list)))
    out = None
    for r in range(repeats):
        fn = make_fn()
        out = []
        for i, a in enumerate(args_list):
            t0 = time.perf_counter()
            y = fn(*a)
            times[r, i] = time.perf_counter() - t0
            out.append(y)
    return float(np.median(times.min(axis=0))) * 1e6, out


def rel(P, Pref):
    return float(np.linalg.norm(P - Pref) / np.linalg.norm(Pref))


def random_walk(rng, A0, steps, step=1e-3):
    seq = [A0]
    for _ in range(steps - 1):
        E = rng.standard_normal(A0.shape)
        seq.append(seq[-1] + step * np.linalg.norm(seq[-1]) * E / np.linalg.norm(E))
    return seq


def bench_case(n, m, steps, repeats, seed):
    rng = np.random.default_rng(seed)
    A0, C, Q, R = make_problem(rng, n, m)
    seq = random_walk(rng, A0, steps)
    refs = [scipy_P(A, C, Q, R) for A in seq]
    ric.solve_filter_are(A0, C, Q, R, ALPHA)  # compile / warm up

    t_scipy, _ = timed_sequence(lambda: scipy_P, [(A, C, Q, R) for A in seq], repeats)
    t_cold, cold = timed_sequence(
        lambda: ric.solve_filter_are, [(A, C, Q, R, ALPHA) for A in seq], repeats
    )

    def fresh_solver():
        solver = ric.RiccatiSolver(n, m, Q, R, ALPHA)
        solver.solve(seq[0], C)  # first (cold) call, not timed
        return solver.solve

    t_warm, warm = timed_sequence(fresh_solver, [(A, C) for A in seq[1:]], repeats)
    err_cold = max(rel(r.P, Pr) for r, Pr in zip(cold, refs, strict=True))
    err_warm = max(rel(r.P, Pr) for r, Pr in zip(warm, refs[1:], strict=True))
    ok = all(r.ok for r in cold) and all(r.ok and r.method == "newton-kleinman" for r in warm)
    its = float(np.mean([r.iterations for r in warm]))
    return t_scipy, t_cold, t_warm, err_cold, err_warm, its, ok


def bench_trajectory(n, m, steps, repeats, seed):
    """Smooth A(t), t in [0, 0.5], finely sampled: plain vs extrapolated warm start."""
    rng = np.random.default_rng(seed)
    A0, C, Q, R = make_problem(rng, n, m)
    A1 = rng.standard_normal((n, n)) / np.sqrt(n)
    A2 = rng.standard_normal((n, n)) / np.sqrt(n)
    ts = np.linspace(0.0, 0.5, steps)
    seq = [A0 + 0.3 * np.sin(2 * t) * A1 + 0.2 * t * t * A2 for t in ts]
    out = []
    for extrapolate in (False, True):

        def fresh_solver(extrapolate=extrapolate):
            solver = ric.RiccatiSolver(n, m, Q, R, ALPHA, extrapolate=extrapolate)
            solver.solve(seq[0], C)
            return solver.solve

        t, res = timed_sequence(fresh_solver, [(A, C) for A in seq[1:]], repeats)
        assert all(r.ok for r in res)
        out += [t, float(np.mean([r.iterations for r in res]))]
    return out


def bench_lyap(repeats):
    print("\nLyapunov step  A X + X A^T + W = 0  (us per call, A Hurwitz, W > 0)")
    print(f"{'n':>3} {'kron/LU':>10} {'sign':>10} {'scipy':>10}")
    rng = np.random.default_rng(5)
    for n in (2, 4, 6, 7, 8, 10, 14, 20, 24):
        A = rng.standard_normal((n, n))
        A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(n)
        B = rng.standard_normal((n, n))
        W = B @ B.T + np.eye(n)
        k = 50 if n <= 14 else 10
        tk, _ = timed_sequence(lambda: ric._lyap_kron, [(A, W)] * k, repeats)
        ts, _ = timed_sequence(lambda: ric._lyap_sign, [(A, W, 100)] * k, repeats)
        tsc, _ = timed_sequence(
            lambda: scipy.linalg.solve_continuous_lyapunov, [(A, -W)] * k, repeats
        )
        print(f"{n:>3} {tk:>10.1f} {ts:>10.1f} {tsc:>10.1f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200, help="sequence length per case")
    ap.add_argument("--traj-steps", type=int, default=500, help="smooth trajectory length")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per sequence")
    ap.add_argument("--lyap", action="store_true", help="also time the Lyapunov kernels")
    args = ap.parse_args()
    print(
        f"filter ARE, alpha = {ALPHA}; us per call (median over calls of min over "
        f"{args.repeats} repeats); err = max ||P - P_scipy||_F / ||P_scipy||_F"
    )
    print(
        f"{'n':>3} {'m':>2} {'scipy':>9} {'cold':>9} {'warm NK':>9} "
        f"{'err cold':>9} {'err warm':>9} {'NK its':>6} {'all ok':>6}"
    )
    for n in (2, 4, 8, 14, 20):
        for m in (1, 3):
            ts, tc, tw, ec, ew, its, ok = bench_case(
                n, m, args.steps, args.repeats, seed=100 * n + m
            )
            print(
                f"{n:>3} {m:>2} {ts:>9.1f} {tc:>9.1f} {tw:>9.1f} "
                f"{ec:>9.1e} {ew:>9.1e} {its:>6.2f} {str(ok):>6}"
            )
    print(
        f"\nsmooth trajectory A(t), t in [0, 0.5], {args.traj_steps} samples, "
        "RiccatiSolver (us per call):"
    )
    print(f"{'n':>3} {'m':>2} {'plain':>9} {'NK its':>6} {'extrap.':>9} {'NK its':>6}")
    for n, m in ((4, 1), (8, 3), (14, 3), (20, 3)):
        tp, ip, te, ie = bench_trajectory(n, m, args.traj_steps, args.repeats, seed=n)
        print(f"{n:>3} {m:>2} {tp:>9.1f} {ip:>6.2f} {te:>9.1f} {ie:>6.2f}")
    if args.lyap:
        bench_lyap(args.repeats)


if __name__ == "__main__":
    main()
