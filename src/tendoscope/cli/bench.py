"""``tendoscope bench``: the human-readable report of :mod:`tendoscope.studies.bench`."""

from __future__ import annotations

import math
import sys
import time

from tendoscope.studies.bench import _e, run_benchmarks

# ----------------------------------------------------------------------- report


def _ok(value, limit, le=False) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    return "OK" if (value <= limit if le else value < limit) else "MISSED"


def _f(v, fmt="{:.1f}") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def format_report(r: dict) -> str:
    """The human-readable table of :func:`run_benchmarks`'s result, targets beside."""
    T = r["targets"]
    mc = r["machine"]
    L = []
    load = mc.get("load_average")
    L.append(f"tendoscope bench{' --quick' if r['quick'] else ''}: {mc['cpu_count']} CPUs "
             f"({mc.get('cpu_model') or '?'}), load average at start "
             f"{_f(load[0], '{:.2f}') if load else '?'}, python {mc['python']}, numpy {mc['numpy']}, "
             f"scipy {mc['scipy']}, numba {mc['numba']}")
    L.append(f"  BLAS {mc.get('blas')}, OpenBLAS core {mc.get('openblas_core', '?')}, "
             f"threads {mc.get('openblas_threads', '?')}; OPENBLAS_CORETYPE "
             f"{'= ' + mc['openblas_coretype'] if mc['openblas_coretype_set'] else 'not set'}")
    L.append("  times in us per call; repeated, robust statistic (see tendoscope.cli.bench); "
             "t_r = wall time / simulated time")
    L.append("")
    me = r["model_eval_method"]
    L.append(f"Model evaluation, gravity on (min over {me['blocks']} blocks of the median of "
             f"{me['calls_per_block']} calls)   target: evaluate < {T['model_eval_us']:g} us up to 10 DoF")
    L.append(f"  {'DoF':>3}  {'basis':<16} {'evaluate 3t':>11} {'fwd dyn 3t':>11} "
             f"{'evaluate 1t':>11} {'fwd dyn 1t':>11}  target")
    for k, spec in r["model_bases"].items():
        e3, f3 = r["model_eval_us"][k], r["forward_dynamics_us"][k]
        e1, f1 = r["model_eval_us_1tendon"][k], r["forward_dynamics_us_1tendon"][k]
        L.append(f"  {k:>3}  {spec:<16} {e3:11.1f} {f3:11.1f} {e1:11.1f} {f1:11.1f}  "
                 f"{_ok(max(e3, e1), T['model_eval_us'])}")
    L.append("")
    jit = r["jit"]
    a = jit["as_is"]
    n_load, n_comp = a.get("kernels_loaded", 0), a.get("kernels_compiled", 0)
    warm = "warm" if r["jit_cache_warm"] else ("cold" if not n_load else "partly warm")
    L.append("JIT (fresh process: import, build 10-DoF 3-tendon model, evaluate once)")
    L.append(f"  first call with the cache as it is: {_f(r['jit_first_call_s'], '{:.2f}')} s "
             f"(cache {warm}: {n_load} kernels loaded, "
             f"{n_comp} compiled; import {_f(a.get('import_s'), '{:.2f}')} s)"
             + (f"  [{a['error']}]" if a.get("error") else ""))
    L.append(f"  again in a new process: {_f(jit['second_process'].get('first_call_s'), '{:.2f}')} s")
    if jit["cold"] is not None:
        c = jit["cold"]
        L.append(f"  cold (empty temporary cache): {_f(r['jit_compile_s'], '{:.2f}')} s "
                 f"({c.get('kernels_compiled', '?')} kernels compiled)"
                 + (f"  [{c['error']}]" if c.get("error") else ""))
    else:
        L.append("  cold compile: skipped (--quick)")
    L.append("")
    s = r["sim10"]
    ref = s["reference"]
    L.append(f"Simulation, 10 DoF one tendon ({s['basis']}), {s['duration_s']:g} s of the paper's "
             f"sine, from rest at equilibrium")
    L.append(f"  tip error vs stiff rtol={_e(ref['options']['rtol'])} (wall {ref['wall_s']:.1f} s, "
             f"{ref['steps']} steps); target t_r < {T['sim10_t_r']:g} at "
             f"{T['sim10_tip_error_m']:g} m (soromox ~{T['soromox_sim10_t_r']:g})")
    L.append(f"  {'integrator':<17} {'t_r':>9} {'steps':>8} {'f evals':>9} {'tip err [m]':>12}  target")
    for label, v in s["runs"].items():
        tgt = ""
        if v["max_tip_error_m"] is not None and math.isfinite(v["max_tip_error_m"]):
            good = v["t_r"] < T["sim10_t_r"] and v["max_tip_error_m"] <= T["sim10_tip_error_m"]
            tgt = "OK" if good else ("MISSED" if label == s["recommended"] else "")
        if not v["success"]:
            tgt = "FAILED"
        L.append(f"  {label:<17} {v['t_r']:9.4f} {v['steps']:8d} {v['f_evals']:9d} "
                 f"{_f(v['max_tip_error_m'], '{:12.2e}'):>12}  {tgt}"
                 + ("  <- sim10_t_r" if label == s["recommended"] else ""))
    if r["quick"]:
        L.append("  rk45 / rk4: skipped (--quick)")
    lam = s["stiffest_eigenvalue_1_per_s"]
    L.append(f"  stiffest eigenvalue at equilibrium: {lam['T=0N']:.3g} 1/s at 0 N, "
             f"{lam['T=7N']:.3g} 1/s at 7 N -> rk4 stable for dt <= {s['rk4_stable_dt_s']:.3g} s")
    L.append("")
    L.append("SDRE observer update, 100 Hz data from the same model (median over updates "
             "of the min over repeats; t_r from their sum)")
    L.append(f"  {'case':<14} {'basis':<16} {'update [us]':>11} {'t_r':>8}  target")
    for name, v in r["observer"].items():
        us = v["update_us"]
        if v["ndof"] == 7:
            tgt = f"< {T['observer_update_us_7dof']:g} us  {_ok(us, T['observer_update_us_7dof'])}"
        elif v["ndof"] == 4:
            tgt = f"< {T['observer_update_us_4dof']:g} us  {_ok(us, T['observer_update_us_4dof'])}"
        else:
            tgt = ""
        L.append(f"  {name:<14} {v['basis']:<16} {us:11.1f} {v['t_r']:8.4f}  {tgt}")
    fr = r.get("friction_step_us")
    if fr:
        L.append(f"  friction states ({fr['states']}, hysteretic disks, {fr['basis']}): "
                 f"{fr['advance_us']:.1f} us per update (compiled step), {fr['reference_us']:.1f} us "
                 "(NumPy reference)")
    L.append("")
    eu = r.get("estimator_update_us")
    if eu:
        L.append("estimator update with the tip-load state, 3tendon-7dof (median of per-update minima)")
        for name, us in eu.items():
            key = f"estimator_update_us_{name}"
            tgt = f"< {T[key]:g} us  {_ok(us, T[key])}" if key in T else ""
            L.append(f"  {name:<6} {us:11.1f} us  {tgt}")
        L.append("")
    if r.get("estimator_comparison"):
        from tendoscope.studies.estimators import markdown_table

        L.append("estimator comparison (docs/estimators.md)")
        L.extend("  " + line for line in markdown_table(r["estimator_comparison"]).splitlines())
        L.append("")
    if r["table2_t_r"] is None:
        L.append("table2: skipped (--quick)")
    else:
        L.append(f"table2 (observer alone, batch at 100 Hz)   target t_r <= {T['table2_t_r']:g}")
        L.append(f"  {'DoF':>3}  {'basis':<12} {'t_r':>8} {'paper':>6}  target")
        for row in r["table2_t_r"]:
            L.append(f"  {row['ndof']:>3}  {row['basis']:<12} {row['t_r']:8.4f} "
                     f"{_f(row['paper_t_r'], '{:6.2f}')}  {_ok(row['t_r'], T['table2_t_r'], le=True)}")
    L.append("")
    L.append("Riccati (filter ARE at consecutive 100 Hz samples; us per solve)")
    L.append(f"  {'case':<13} {'state':>5} {'out':>3} {'scipy':>8} {'cold':>8} {'warm':>8} "
             f"{'diff cold':>9} {'diff warm':>9} {'NK its':>6}")
    for key, v in r["riccati_us"].items():
        L.append(f"  {key:<13} {v['state']:>5} {v['outputs']:>3} {v['scipy_us']:8.1f} "
                 f"{v['cold_us']:8.1f} {v['warm_us']:8.1f} {v['max_rel_diff_cold']:9.1e} "
                 f"{v['max_rel_diff_warm']:9.1e} {v['warm_newton_iterations_mean']:6.2f}"
                 + ("" if v["all_ok"] else "  (some solves not ok)"))
    L.append("")
    end = mc.get("load_average_end")
    L.append(f"total {r['total_s']:.1f} s" + (f"; load average at end {end[0]:.2f}" if end else ""))
    return "\n".join(L)


# ----------------------------------------------------------------------- CLI

_DESC = """\
Performance figures: model evaluation time per DoF (1-10, one and three tendons), the
numba first-call/compile time of a fresh process, the real-time ratio and accuracy of the
integrators on the 10-DoF model, the SDRE observer update time, the table2 real-time
ratios and the Riccati solve times, with the targets beside them. Progress lines go to
stderr. The full run takes a few minutes (a tight-tolerance reference simulation);
--quick (< 30 s) shortens the simulations and skips the explicit integrators, the cold
compile and table2. Times are medians/minima over repeats; the machine may be shared,
so compare runs on an idle machine. See tendoscope.studies.bench for the exact definitions.
"""


def register(subparsers):
    p = subparsers.add_parser("bench", help="performance benchmarks (model, simulation, observer)",
                              description=_DESC)
    p.add_argument("--json", action="store_true", help="print one JSON object (times in us unless "
                   "a key ends in _s)")
    p.add_argument("--quick", action="store_true", help="a short run (< 30 s)")
    return p


def run(args) -> int:
    from tendoscope.cli.common import print_json

    t0 = time.perf_counter()

    def log(msg):
        print(f"bench [{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    r = run_benchmarks(quick=args.quick, log=log, bars=True)
    if args.json:
        print_json(r)
    else:
        print(format_report(r))
    return 0
