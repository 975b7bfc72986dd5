"""Performance benchmarks behind ``tendoscope bench [--json] [--quick]``
(the report and the command are in :mod:`tendoscope.cli.bench`).

Library functions return plain dicts (JSON-ready through :func:`tendoscope.cli.print_json`);
nothing here prints except the optional ``log`` callback
(progress lines, the CLI sends them to stderr). All times are in microseconds unless a key
ends in ``_s``; ``t_r`` is the real-time ratio ``wall time / simulated time`` (smaller is
faster, < 1 is faster than real time).

Figures (JSON keys)
-------------------
``model_eval_us`` / ``model_eval_us_1tendon``
    ``GVSModel.evaluate(q, qdot)`` (the full model: M, the Coriolis matrix C, K, D, Ba, y_a,
    gravity) per DoF count ``"1".."10"`` for ``paper-3tendon`` / ``paper-1tendon`` with
    gravity ``(0, 0, -9.81)``, at a fixed random non-zero state (seed 0: angular modes
    ``q ~ 0.3 N(0,1)`` rad, ``qdot ~ N(0,1)`` rad/s; strain modes ``q ~ 1e-3 N(0,1)``,
    ``qdot ~ 1e-2 N(0,1)`` 1/s). ``forward_dynamics_us`` / ``forward_dynamics_us_1tendon``:
    ``forward_dynamics(q, qdot, u_a)`` at the same states with ``T = 3.5 N`` on every tendon.
    The bases (:data:`MODEL_BASES`), bending ``ky``/``kz`` and elongation ``ex``:

    ====  ==================  ====  ==================
    DoF   basis               DoF   basis
    ====  ==================  ====  ==================
    1     ``ky=0``            6     ``ky=2,kz=1,ex=0``
    2     ``ky=1``            7     ``ky=2,kz=2,ex=0``
    3     ``ky=1,ex=0``       8     ``ky=3,kz=2,ex=0``
    4     ``ky=2,ex=0``       9     ``ky=3,kz=3,ex=0``
    5     ``ky=1,kz=1,ex=0``  10    ``ky=4,ex=4``
    ====  ==================  ====  ==================

``jit_first_call_s``, ``jit_cache``, ``jit_compile_s``
    A fresh ``python -c`` subprocess that imports tendoscope, builds the 10-DoF
    three-tendon model and calls ``evaluate`` once; the time from before the imports to
    after that call. ``jit_first_call_s`` uses the numba on-disk cache as it is (it may
    fill it, it never deletes it); ``jit_cache`` says whether it was warm (numba's
    ``NUMBA_DEBUG_CACHE`` report: kernels loaded vs compiled). ``jit_compile_s``: the same
    subprocess with an empty temporary ``NUMBA_CACHE_DIR`` (the user's cache is not touched),
    i.e. import plus the numba compile of the kernels that call needs; ``None`` in ``--quick``.
``sim10_t_r``, ``sim10``
    ``simulate`` of the 10-DoF one-tendon model ``ky=4,ex=4`` (gravity) for 4 s (0.5 s with
    ``--quick``) under the paper's input ``Waveform("sine", 1, 7.0, 5.0)`` from the static
    equilibrium at zero tension, output every 0.01 s. ``sim10_t_r``: the recommended ``stiff``
    integrator at ``rtol=1e-4, atol=1e-7``. ``sim10["runs"]``: ``stiff`` at rtol 1e-3/1e-4/1e-5
    (``atol = 1e-3 rtol``), ``rk45`` at rtol 1e-4, atol 1e-7 and ``rk4`` at ``dt = 2e-5`` s
    (the two explicit ones are skipped with ``--quick``): ``t_r`` (integration wall time as
    ``SimulationResult.wall_time``, minimum over repeats), steps, f-evaluations and the max
    tip-position error [m] over the output times against a reference ``stiff`` run at
    ``rtol=1e-10, atol=1e-12`` (the longest part of the full run).
``observer_update_us``
    ``SDREObserver.update`` per case (:data:`OBSERVER_CASES`; paper weights, initial estimate
    straight at rest) fed with tendon data ``y_a, u_a`` simulated from the same model at
    100 Hz (stiff, rtol 1e-7, atol 1e-9, from the static equilibrium; 4 s, 2 s with
    ``--quick``; input: the paper sine on one tendon, the ``circle`` input on three). Median
    over the updates after the first 10 of the per-update minimum over repeats.
    ``observer[case]["t_r"]``: the sum of those per-update minima (all updates) over the
    recording's duration.
``table2_t_r``
    ``scenarios.table2()`` (observer alone, batch at 100 Hz, 1-4 DoF, plant 10 DoF, from
    the straight initial estimate): ``{ndof, basis, t_r, paper_t_r, repeats}``, ``t_r`` the
    minimum over 3 runs; ``None`` with ``--quick``. Its ``t_r`` counts every update of the
    run (the first ones, with cold Riccati solves and large corrections, included), so it
    can exceed ``observer_update_us * 100 Hz``.
``sim10["stiffest_eigenvalue_1_per_s"]``
    The most negative real part of the linearised dynamics at the equilibria under 0 N and
    7 N, and ``rk4_stable_dt_s = 2.785 / |lambda(7 N)|``, RK4's stability limit there.
``riccati_us``
    The observer's filter ARE (``Q = 10 I``, ``R = 0.1 I``, ``alpha = 1``) with the SDC
    matrices ``A(x), C(x)`` at consecutive 100 Hz samples of the true trajectory of the
    cases ``1tendon-4dof`` (state 8, 1 output) and ``3tendon-7dof`` (state 14, 3 outputs):
    ``scipy.linalg.solve_continuous_are``, ``solve_filter_are`` (cold), ``RiccatiSolver.solve``
    (warm, along the samples), and the max relative Frobenius difference to scipy.
``estimator_update_us``
    ``{sdre, ekf, ukf}``: one update of each estimator (:mod:`tendoscope.studies.estimators`)
    on the ``3tendon-7dof`` observer recording with the tip-load state (the observable force
    components), median over the updates after the first 10 of the per-update minimum over
    repeats. ``estimator_comparison`` (not with ``--quick``): every estimator with and
    without load estimation on the load-step run, fig. 3, fig. 2a and the shipped example
    (:func:`tendoscope.studies.estimators.compare`).
``friction_step_us``
    The per-update step of an observer's hysteretic friction states
    (:meth:`~tendoscope.estimation.tendon_effects.FrictionTracking.advance`, measured
    driver: one kinematics pass and the compiled Dahl step) on the prototype with hysteretic
    friction (9 states, basis ``ky=3,ex=1``), ``advance_us``, against the NumPy step it
    replaced, ``reference_us`` (``advance_reference``), both as model evaluation (block
    median, min over blocks; the two interleaved block by block).
``machine``
    CPU count, load average, python/numpy/scipy/numba versions, BLAS, OpenBLAS core and
    threads, whether ``OPENBLAS_CORETYPE`` is set.

Timing method
-------------
The machine may be shared: every per-call figure is taken over several repeats and the
robust statistic is reported. Model evaluation: after warm-up, ``repeats`` blocks of
``calls`` timed calls at one state; the block median, minimum over blocks. Observer and
Riccati (a sequence of different calls): each call timed in every repeat; the median over
calls of the per-call minimum over repeats. Simulations: minimum wall time over repeats
(one run for the explicit integrators and the reference). Python-call overhead is included.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable

from tendoscope.studies.machine import bench_jit, machine_info  # noqa: F401  (re-exported)

MODEL_BASES: dict[int, str] = {
    1: "ky=0", 2: "ky=1", 3: "ky=1,ex=0", 4: "ky=2,ex=0", 5: "ky=1,kz=1,ex=0",
    6: "ky=2,kz=1,ex=0", 7: "ky=2,kz=2,ex=0", 8: "ky=3,kz=2,ex=0", 9: "ky=3,kz=3,ex=0",
    10: "ky=4,ex=4",
}
"""Strain basis used for each DoF count in ``model_eval_us`` and friends."""

OBSERVER_CASES: dict[str, tuple[str, str]] = {
    "1tendon-1dof": ("paper-1tendon", "ky=0"),
    "1tendon-2dof": ("paper-1tendon", "ky=1"),
    "1tendon-3dof": ("paper-1tendon", "ky=1,ex=0"),
    "1tendon-4dof": ("paper-1tendon", "ky=2,ex=0"),
    "3tendon-7dof": ("paper-3tendon", "ky=2,kz=2,ex=0"),
}
"""``observer_update_us`` cases: name -> (robot preset, basis)."""

RICCATI_CASES = {"1tendon-4dof": "4dof", "3tendon-7dof": "7dof-3tendon"}
"""``riccati_us`` keys: observer case -> key."""

GRAVITY = (0.0, 0.0, -9.81)
SIM10_BASIS = "ky=4,ex=4"
SIM10_RTOL, SIM10_ATOL = 1e-4, 1e-7
SIM10_REFERENCE = {"rtol": 1e-10, "atol": 1e-12}
SIM10_DURATION_S, SIM10_QUICK_DURATION_S = 4.0, 0.5
SAMPLE_RATE_HZ = 100.0
OBSERVER_SKIP = 10

TARGETS = {
    "model_eval_us": 50.0,             # per full evaluation, up to 10 DoF
    "sim10_t_r": 1.0,                  # at 1e-4 m tip accuracy
    "sim10_tip_error_m": 1e-4,
    "soromox_sim10_t_r": 24.0,         # reference figure of another implementation
    "observer_update_us_7dof": 500.0,  # 3tendon-7dof
    "observer_update_us_4dof": 100.0,  # = table2 t_r <= 0.01 at 100 Hz
    "table2_t_r": 0.01,
    "estimator_update_us_ekf": 500.0,  # issue 10: 3tendon-7dof plus the tip-load state
    "estimator_update_us_ukf": 1000.0,
    "load_error_fraction": 0.2,        # after 1 s of settling
}
"""The targets the human report compares with (from the issues)."""

Log = Callable[[str], None] | None


def _say(log: Log, msg: str) -> None:
    if log is not None:
        log(msg)


# ----------------------------------------------------------------------- helpers


def _block_time(fn, calls: int, repeats: int, warmup: int = 20) -> tuple[float, float]:
    """``(min, median)`` over ``repeats`` blocks of the block median [us] of ``fn()``."""
    import numpy as np

    for _ in range(warmup):
        fn()
    meds = []
    ts = np.empty(calls)
    pc = time.perf_counter
    for _ in range(repeats):
        for i in range(calls):
            t0 = pc()
            fn()
            ts[i] = pc() - t0
        meds.append(float(np.median(ts)))
    return 1e6 * min(meds), 1e6 * float(np.median(meds))


def _sequence_time(times) -> tuple[float, float]:
    """``times`` (repeats, calls) [s] -> ``(median over calls of the per-call min over
    repeats, median of all)`` [us]."""
    import numpy as np

    a = np.asarray(times, dtype=float)
    return 1e6 * float(np.median(a.min(axis=0))), 1e6 * float(np.median(a))


def _e(x: float) -> str:
    """``1e-4`` -> ``"1e-4"`` (short exponent form for labels)."""
    m, _, e = f"{x:.0e}".partition("e")
    return f"{m}e{int(e)}"


def _state(model, seed: int = 0):
    """A fixed random non-zero state: angular modes ~0.3 rad, strain modes ~1e-3."""
    import numpy as np

    rng = np.random.default_rng(seed)
    ang = np.array([u == "rad" for u in model.basis.units()])
    q = np.where(ang, 0.3, 1e-3) * rng.standard_normal(model.n)
    qd = np.where(ang, 1.0, 1e-2) * rng.standard_normal(model.n)
    return q, qd


def _model(robot: str, basis: str):
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups import preset
    from tendoscope.setups.paper import PAPER_LAW

    return GVSModel(preset(robot).with_law(PAPER_LAW), basis, Loads(gravity=GRAVITY))


def _equilibrium_x0(model):
    import numpy as np

    from tendoscope.simulation.statics import solve_statics

    q0 = solve_statics(model, np.zeros(model.n_a), raise_on_fail=True).q
    return np.concatenate([q0, np.zeros(model.n)])


def _stiffest_eigenvalue(model, tension: float) -> float:
    """Most negative real part [1/s] of the linearised dynamics at the static equilibrium
    under ``tension`` [N] on every tendon, at rest."""
    import numpy as np

    from tendoscope.simulation.simulate import dynamics_function
    from tendoscope.simulation.statics import solve_statics

    ua = np.full(model.n_a, -float(tension))
    q = solve_statics(model, ua, raise_on_fail=True).q
    _, jac = dynamics_function(model, ua)
    return float(np.linalg.eigvals(jac(0.0, np.concatenate([q, np.zeros(model.n)]))).real.min())


RK4_STABILITY = 2.785
"""RK4's real-axis stability limit ``dt |lambda| <= 2.785``."""


def _paper_input(model):
    from tendoscope.simulation.inputs import Waveform

    kind = "sine" if model.n_a == 1 else "circle"
    return Waveform(kind, model.n_a, 7.0, 5.0)


# ----------------------------------------------------------------------- model evaluation


def bench_model_eval(robot: str, calls: int = 300, repeats: int = 5) -> dict:
    """``{"evaluate": {dof: us}, "forward_dynamics": {dof: us}, "detail": {...}}`` for
    ``robot`` over :data:`MODEL_BASES`."""
    import numpy as np

    ev, fd, detail = {}, {}, {}
    for ndof, spec in MODEL_BASES.items():
        m = _model(robot, spec)
        if m.n != ndof:
            raise AssertionError(f"basis {spec} has {m.n} DoF, expected {ndof}")
        q, qd = _state(m)
        u = np.full(m.n_a, -3.5)
        e_min, e_med = _block_time(lambda m=m, q=q, qd=qd: m.evaluate(q, qd), calls, repeats)
        f_min, f_med = _block_time(lambda m=m, q=q, qd=qd, u=u: m.forward_dynamics(q, qd, u),
                                   calls, repeats)
        ev[str(ndof)] = e_min
        fd[str(ndof)] = f_min
        detail[str(ndof)] = {"basis": spec, "nodes": m.N, "evaluate_median_of_blocks_us": e_med,
                             "forward_dynamics_median_of_blocks_us": f_med}
    return {"evaluate": ev, "forward_dynamics": fd, "detail": detail,
            "calls": calls, "repeats": repeats}


# ----------------------------------------------------------------------- simulation


def bench_sim10(quick: bool = False, repeats: int = 3, log: Log = None, bars: bool = False) -> dict:
    """Real-time ratio and accuracy of the integrators on the 10-DoF one-tendon model."""
    import numpy as np

    from tendoscope.progress import ProgressBar
    from tendoscope.simulation.simulate import simulate

    duration = SIM10_QUICK_DURATION_S if quick else SIM10_DURATION_S
    m = _model("paper-1tendon", SIM10_BASIS)
    w = _paper_input(m)
    x0 = _equilibrium_x0(m)
    configs = [(f"stiff rtol={_e(r)}", "stiff", {"rtol": r, "atol": 1e-3 * r}, repeats)
               for r in (1e-3, 1e-4, 1e-5)]
    if not quick:
        configs += [("rk45 rtol=1e-4", "rk45", {"rtol": 1e-4, "atol": 1e-7}, 1),
                    ("rk4 dt=2e-5", "rk4", {"dt": 2e-5}, 1)]

    def sim(integ, opts, label=None):
        bar = ProgressBar(f"bench {label}", enabled=bars) if label else None
        s = simulate(m, duration, w, x0=x0, integrator=integ, dt_out=0.01, progress=bar, **opts)
        if bar:
            bar.close()
        return s

    _say(log, f"sim10: reference run (stiff rtol={_e(SIM10_REFERENCE['rtol'])}, "
              f"{duration:g} s simulated; {'~5 s' if quick else '~1-2 min'})")
    ref = sim("stiff", SIM10_REFERENCE, "reference")
    runs = {}
    for label, integ, opts, rep in configs:
        _say(log, f"sim10: {label}" + (" (~0.5 min)" if integ != "stiff" else ""))
        best = None
        for _ in range(rep):
            s = sim(integ, opts, label if integ != "stiff" else None)
            if best is None or s.wall_time < best.wall_time:
                best = s
        ok = best.success and best.tip.shape == ref.tip.shape
        err = float(np.max(np.linalg.norm(best.tip - ref.tip, axis=1))) if ok else math.nan
        runs[label] = {"integrator": integ, "options": opts, "t_r": best.real_time_ratio,
                       "wall_s": best.wall_time, "steps": best.n_steps, "f_evals": best.n_f_evals,
                       "max_tip_error_m": err, "success": best.success, "repeats": rep}
    key = f"stiff rtol={_e(SIM10_RTOL)}"
    lam0, lam7 = _stiffest_eigenvalue(m, 0.0), _stiffest_eigenvalue(m, 7.0)
    return {
        "t_r": runs[key]["t_r"], "recommended": key,
        "basis": SIM10_BASIS, "ndof": m.n, "duration_s": duration,
        "input": "sine 7 N, 5 rad/s, tendon 1", "x0": "static equilibrium at zero tension",
        "reference": {"integrator": "stiff", "options": SIM10_REFERENCE, "wall_s": ref.wall_time,
                      "steps": ref.n_steps, "f_evals": ref.n_f_evals, "success": ref.success},
        "runs": runs,
        "stiffest_eigenvalue_1_per_s": {"T=0N": lam0, "T=7N": lam7},
        "rk4_stable_dt_s": RK4_STABILITY / abs(lam7),
    }


# ----------------------------------------------------------------------- observer


def _observer_data(robot: str, basis: str, duration: float):
    """The model and a 100 Hz simulated recording of it (true states, y_a, u_a)."""
    from tendoscope.simulation.simulate import simulate

    m = _model(robot, basis)
    sim = simulate(m, duration, _paper_input(m), x0=_equilibrium_x0(m), dt_out=1.0 / SAMPLE_RATE_HZ,
                   rtol=1e-7, atol=1e-9)
    if not sim.success:
        raise RuntimeError(f"{robot} {basis}: simulation failed: {sim.message}")
    return m, sim


def bench_observer(data: dict, repeats: int = 3) -> dict:
    """``{case: {...}}`` SDRE update times over the recordings ``data[case] = (model, sim)``."""
    import numpy as np

    from tendoscope.estimation.setup import ObserverSettings, build_observer

    out = {}
    sdre = ObserverSettings(estimator="sdre")
    for name, (m, sim) in data.items():
        K = len(sim.t)
        times = np.empty((repeats, K))
        statuses = set()
        for r in range(repeats):
            obs = build_observer(m.robot, sdre, model=m).estimator
            for k in range(K):
                t0 = time.perf_counter()
                e = obs.update(sim.t[k], sim.y_a[k], sim.u_a[k])
                times[r, k] = time.perf_counter() - t0
                statuses.add(e.status)
        med, raw = _sequence_time(times[:, OBSERVER_SKIP:])
        t_r = float(times.min(axis=0).sum()) / float(sim.t[-1] - sim.t[0])
        tip_err = float(np.linalg.norm(m.tip(obs.x[:m.n])[0] - sim.tip[-1]))
        out[name] = {"robot": m.robot.name, "basis": m.basis.spec, "ndof": m.n, "update_us": med,
                     "update_median_all_us": raw, "t_r": t_r, "updates": K - OBSERVER_SKIP, "repeats": repeats,
                     "statuses": sorted(statuses), "final_tip_error_m": tip_err,
                     "input": _paper_input(m).kind}
    return out


def bench_table2(repeats: int = 3) -> list[dict]:
    """``scenarios.table2()``: observer-alone t_r at 100 Hz for 1-4 DoF (plant 10 DoF),
    minimum over ``repeats`` runs."""
    from tendoscope.studies.paper import PAPER_TABLE2, summarize_table2, table2

    paper = {row[0]: row[2] for row in PAPER_TABLE2}
    runs = [summarize_table2(table2()) for _ in range(repeats)]
    return [{"ndof": rows[0]["ndof"], "basis": rows[0]["basis"],
             "t_r": min(r["t_r"] for r in rows), "paper_t_r": paper.get(rows[0]["ndof"]),
             "repeats": repeats}
            for rows in zip(*runs, strict=True)]


# ----------------------------------------------------------------------- Riccati


def bench_riccati(m, sim, samples: int = 100, repeats: int = 3) -> dict:
    """scipy vs ``solve_filter_are`` (cold) vs ``RiccatiSolver.solve`` (warm) on the SDC
    matrices of ``m`` at ``samples`` consecutive 100 Hz samples of ``sim``."""
    import numpy as np
    import scipy.linalg

    from tendoscope.estimation.riccati import RiccatiSolver, solve_filter_are
    from tendoscope.estimation.sdc import sdc_form
    from tendoscope.setups.paper import PAPER_ALPHA, PAPER_Q, PAPER_R

    n2, na = 2 * m.n, m.n_a
    Q = PAPER_Q * np.eye(n2)
    R = PAPER_R * np.eye(na)
    a = PAPER_ALPHA
    idx = range(OBSERVER_SKIP, min(OBSERVER_SKIP + samples, len(sim.t)))
    mats = []
    for k in idx:
        s = sdc_form(m, np.concatenate([sim.q[k], sim.qdot[k]]), sim.u_a[k])
        mats.append((np.ascontiguousarray(s.A), np.ascontiguousarray(s.C)))
    eye = np.eye(n2)

    def scipy_P(A, C):
        return scipy.linalg.solve_continuous_are((A + a * eye).T, C.T, Q, R)

    refs = [scipy_P(A, C) for A, C in mats]
    solve_filter_are(*mats[0], Q, R, a)  # compile / load
    N = len(mats)
    t_sc = np.empty((repeats, N))
    t_cold = np.empty((repeats, N))
    t_warm = np.empty((repeats, N - 1))
    pc = time.perf_counter
    for r in range(repeats):
        for i, (A, C) in enumerate(mats):
            t0 = pc()
            scipy_P(A, C)
            t_sc[r, i] = pc() - t0
        cold = []
        for i, (A, C) in enumerate(mats):
            t0 = pc()
            cold.append(solve_filter_are(A, C, Q, R, a))
            t_cold[r, i] = pc() - t0
        solver = RiccatiSolver(n2, na, Q, R, a)
        solver.solve(*mats[0])
        warm = []
        for i, (A, C) in enumerate(mats[1:]):
            t0 = pc()
            warm.append(solver.solve(A, C))
            t_warm[r, i] = pc() - t0

    def rel(P, Pr):
        return float(np.linalg.norm(P - Pr) / np.linalg.norm(Pr))

    return {
        "state": n2, "outputs": na, "basis": m.basis.spec, "robot": m.robot.name, "samples": N,
        "repeats": repeats,
        "scipy_us": _sequence_time(t_sc)[0],
        "cold_us": _sequence_time(t_cold)[0],
        "warm_us": _sequence_time(t_warm)[0],
        "max_rel_diff_cold": max(rel(r.P, Pr) for r, Pr in zip(cold, refs, strict=True)),
        "max_rel_diff_warm": max(rel(r.P, Pr) for r, Pr in zip(warm, refs[1:], strict=True)),
        "all_ok": all(r.ok for r in cold + warm),
        "warm_newton_iterations_mean": float(np.mean([r.iterations for r in warm])),
    }


# ----------------------------------------------------------------------- all


def bench_friction_states(calls: int = 200, repeats: int = 5) -> dict:
    """``friction_step_us`` (module docstring): compiled against reference step [us]."""
    import numpy as np

    from tendoscope.estimation.tendon_effects import FrictionTracking
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot

    rob = prototype_robot(friction="hysteretic", presliding=PROTOTYPE_PRESLIDING)
    m = GVSModel(rob, "ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    tr = FrictionTracking(m, m.system.measurement, "measured")
    q, _ = _state(m)
    ys = [m.tendons(q)[1] + a for a in (1e-4, -1e-4)]   # alternating sliding: both branches
    k = [0]

    def step(fn):
        k[0] ^= 1
        fn(q, ys[k[0]])

    out = {"states": tr.states.n, "basis": "ky=3,ex=1", "driver": tr.driver,
           "advance_us": np.inf, "reference_us": np.inf}
    for _ in range(repeats):
        for key, fn in (("advance_us", tr.advance), ("reference_us", tr.advance_reference)):
            out[key] = min(out[key], _block_time(lambda fn=fn: step(fn), calls, 1)[0])
    return out


def run_benchmarks(quick: bool = False, log: Log = None, bars: bool = False) -> dict:
    """All figures as one dict (see the module docstring for the keys)."""
    t_start = time.perf_counter()
    out: dict = {"quick": quick, "machine": machine_info(), "targets": dict(TARGETS),
                 "model_bases": {str(k): v for k, v in MODEL_BASES.items()}}

    # first: the fresh-process JIT figure sees the cache as it is (and warms it if cold)
    _say(log, "jit: fresh-process first call" + ("" if quick else " (+ cold compile, ~15-30 s)"))
    jit = bench_jit(cold=not quick)
    out["jit_first_call_s"] = jit["first_call_s"]
    out["jit_cache_warm"] = jit["cache_warm"]
    out["jit_compile_s"] = jit["compile_s"]
    out["jit"] = jit

    _say(log, "model evaluation (3 tendons, 1 tendon; 1-10 DoF)")
    calls, reps = (150, 3) if quick else (300, 5)
    for robot, suffix in (("paper-3tendon", ""), ("paper-1tendon", "_1tendon")):
        r = bench_model_eval(robot, calls, reps)
        out["model_eval_us" + suffix] = r["evaluate"]
        out["forward_dynamics_us" + suffix] = r["forward_dynamics"]
        out["model_eval_detail" + suffix] = r["detail"]
    out["model_eval_method"] = {"calls_per_block": calls, "blocks": reps,
                                "statistic": "min over blocks of the block median"}

    _say(log, "observer: simulating the 100 Hz recordings")
    duration = 2.0 if quick else 4.0
    data = {name: _observer_data(robot, spec, duration) for name, (robot, spec) in OBSERVER_CASES.items()}
    _say(log, "observer: SDRE updates")
    obs = bench_observer(data, repeats=2 if quick else 3)
    out["observer_update_us"] = {k: v["update_us"] for k, v in obs.items()}
    out["observer"] = obs
    _say(log, "observer: friction-state step (hysteretic disks)")
    out["friction_step_us"] = bench_friction_states(*((100, 3) if quick else (200, 5)))

    from tendoscope.studies.estimators import compare, update_times

    _say(log, "estimators: SDRE / EKF / UKF updates with the tip-load state")
    out["estimator_update_us"] = update_times(*data["3tendon-7dof"], repeats=2 if quick else 3)
    if not quick:
        _say(log, "estimators: comparison on the load-step run, fig3, fig2a, example (~2 min)")
        out["estimator_comparison"] = compare(log=log)

    _say(log, "riccati: scipy vs cold vs warm")
    out["riccati_us"] = {key: bench_riccati(*data[case], samples=40 if quick else 100,
                                            repeats=2 if quick else 3)
                         for case, key in RICCATI_CASES.items()}

    out["sim10"] = bench_sim10(quick, repeats=2 if quick else 3, log=log, bars=bars)
    out["sim10_t_r"] = out["sim10"]["t_r"]

    if quick:
        out["table2_t_r"] = None
    else:
        _say(log, "table2: plant simulation and 4 observers, 3 times (~10-20 s)")
        out["table2_t_r"] = bench_table2()
    try:
        out["machine"]["load_average_end"] = list(os.getloadavg())
    except OSError:
        pass
    out["total_s"] = time.perf_counter() - t_start
    return out
