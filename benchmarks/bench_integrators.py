"""Benchmark of tendoscope.simulation.integrators on a stiff mechanical test problem.

Problem: a chain of N masses (default 10, state size 2N = 20) fixed at the
base, with alternating links: soft springs with cubic hardening and light
damping (bending-like modes of 1.4..10 Hz) and stiff, heavily damped links
(elongation-like modes, eigenvalues down to -8e4 1/s).  A sinusoidal force
acts on the tip.  The reference is scipy's Radau at rtol=1e-11 with the exact
Jacobian.

Printed per run: accepted steps, rejected steps, f and Jacobian evaluations,
wall time (best of --repeat), real-time ratio (simulated / wall time) and
the error vs the reference at 201 output times (max |x - x_ref| / max |x_ref|).

    PYTHONPATH=src python benchmarks/bench_integrators.py [--masses 10]
        [--t-final 2] [--extra-f-us 0] [--no-scipy] [--no-explicit]

--extra-f-us adds a busy wait to every f call to emulate a costlier model
(the numpy model here costs ~7 us per call on a laptop-class CPU).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

try:
    import tendoscope.simulation.integrators as ti
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    import tendoscope.simulation.integrators as ti

from scipy.integrate import solve_ivp


def make_chain(n_mass=10, m=0.02, extra_f_us=0.0):
    """Return (f, jac, x0, lambda_min) of the chain model."""
    N = n_mass
    soft = np.arange(N) % 2 == 0
    k = np.where(soft, 40.0, 4e3)  # N/m
    c = np.where(soft, 0.02, 800.0)  # N s/m
    k3 = np.where(soft, 4e4, 0.0)  # N/m^3 (hardening)
    inv_m = 1.0 / m

    def laplacian(w):
        L = np.zeros((N, N))
        for i in range(N):
            L[i, i] += w[i]
            if i:
                L[i - 1, i - 1] += w[i]
                L[i - 1, i] -= w[i]
                L[i, i - 1] -= w[i]
        return L

    C_lap = laplacian(c)
    spin = extra_f_us * 1e-6

    def f(t, x):
        q = x[:N]
        v = x[N:]
        d = np.empty(N)
        d[0] = q[0]
        d[1:] = q[1:] - q[:-1]
        dv = np.empty(N)
        dv[0] = v[0]
        dv[1:] = v[1:] - v[:-1]
        s = k * d + k3 * d * d * d + c * dv  # link tensions
        force = -s
        force[:-1] += s[1:]
        force[-1] += 0.3 * math.sin(2 * math.pi * 1.5 * t)
        out = np.empty(2 * N)
        out[:N] = v
        out[N:] = force * inv_m
        if spin:
            t_end = time.perf_counter() + spin
            while time.perf_counter() < t_end:
                pass
        return out

    def jac(t, x):
        q = x[:N]
        d = np.empty(N)
        d[0] = q[0]
        d[1:] = q[1:] - q[:-1]
        J = np.zeros((2 * N, 2 * N))
        J[:N, N:] = np.eye(N)
        J[N:, :N] = -laplacian(k + 3 * k3 * d * d) * inv_m
        J[N:, N:] = -C_lap * inv_m
        return J

    x0 = np.zeros(2 * N)
    lam_min = float(np.linalg.eigvals(jac(0.0, x0)).real.min())
    return f, jac, x0, lam_min


def timed(fn, repeat):
    best = math.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--masses", type=int, default=10)
    ap.add_argument("--t-final", type=float, default=2.0)
    ap.add_argument("--extra-f-us", type=float, default=0.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-scipy", action="store_true", help="skip scipy solve_ivp runs")
    ap.add_argument("--no-explicit", action="store_true", help="skip RK45 / RK4 (slow here)")
    args = ap.parse_args(argv)

    f, jac, x0, lam_min = make_chain(args.masses, extra_f_us=args.extra_f_us)
    T = args.t_final
    t_eval = np.linspace(0.0, T, 201)
    n = x0.size

    t0 = time.perf_counter()
    f(0.1, x0 + 0.01)
    n_f = 2000
    for _ in range(n_f):
        f(0.1, x0 + 0.01)
    f_us = (time.perf_counter() - t0) / n_f * 1e6
    print(
        f"chain of {args.masses} masses: n={n}, lambda_min={lam_min:.3g} 1/s, "
        f"t_final={T} s, f costs {f_us:.1f} us"
    )
    ref = solve_ivp(f, (0, T), x0, method="Radau", rtol=1e-11, atol=1e-13, jac=jac, t_eval=t_eval)
    x_ref = ref.y.T
    scale = np.max(np.abs(x_ref))

    def err_of(x):
        return float(np.max(np.abs(x - x_ref)) / scale)

    rows = []

    def run_ours(label, integ, use_jac):
        sol, wall = timed(
            lambda: integ.integrate(f, (0, T), x0, t_eval=t_eval, jac=jac if use_jac else None),
            args.repeat,
        )
        rows.append(
            (
                label,
                sol.n_steps,
                sol.n_rejected,
                sol.n_f_evals,
                sol.n_jac_evals,
                wall,
                err_of(sol.x) if sol.success else math.nan,
                "" if sol.success else sol.message,
            )
        )

    def run_scipy(label, method, rtol, atol, use_jac):
        opts = {"jac": jac} if use_jac else {}
        r, wall = timed(
            lambda: solve_ivp(
                f, (0, T), x0, method=method, rtol=rtol, atol=atol, t_eval=t_eval, **opts
            ),
            args.repeat,
        )
        # solve_ivp reports no step counts when t_eval is given: show the number
        # of LU factorisations instead.  Its nfev excludes the evaluations made
        # for finite-difference Jacobians (ours includes them).
        rows.append(
            (
                label,
                f"nlu={r.nlu}",
                "",
                r.nfev,
                r.njev,
                wall,
                err_of(r.y.T) if r.success else math.nan,
                "" if r.success else r.message,
            )
        )

    for rtol in (1e-3, 1e-4, 1e-6):
        atol = rtol * 1e-3
        for use_jac in (True, False):
            tag = "jac" if use_jac else "fd "
            run_ours(f"stiff/radau5 {tag} rtol={rtol:g}", ti.Stiff(rtol=rtol, atol=atol), use_jac)
            if not args.no_scipy:
                run_scipy(f"scipy Radau  {tag} rtol={rtol:g}", "Radau", rtol, atol, use_jac)
                run_scipy(f"scipy BDF    {tag} rtol={rtol:g}", "BDF", rtol, atol, use_jac)
    if not args.no_explicit:
        for rtol in (1e-3, 1e-6):
            run_ours(f"rk45         rtol={rtol:g}", ti.RK45(rtol=rtol, atol=rtol * 1e-3), False)
        dt_stab = 2.78 / abs(lam_min)  # RK4 real-axis stability limit
        dt = 0.9 * dt_stab
        run_ours(f"rk4          dt={dt:.3g}", ti.RK4(dt), False)
        if not args.no_scipy:
            run_scipy("scipy RK45   rtol=1e-3", "RK45", 1e-3, 1e-6, False)

    hdr = f"{'integrator':32s} {'steps':>9s} {'rej':>5s} {'f evals':>8s} {'jac':>5s} {'wall ms':>9s} {'x real-time':>11s} {'error':>9s}"
    print(hdr)
    print("-" * len(hdr))
    for label, steps, rej, nfev, njev, wall, err, msg in rows:
        print(
            f"{label:32s} {steps!s:>9s} {rej!s:>5s} {nfev:8d} {njev:5d} {wall * 1e3:9.1f} "
            f"{T / wall:11.1f} {err:9.2e} {msg}"
        )


if __name__ == "__main__":
    main()
