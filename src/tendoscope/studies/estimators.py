"""SDRE, EKF and UKF, each with and without unknown-load estimation, on the same data
(issue 10; the table of docs/estimators.md, ``tendoscope bench``).

Scenarios (:func:`scenarios`):

- ``load-step``: :mod:`tendoscope.studies.loads` (13-DoF plant, unknown 0.156 N tip force
  on over 2-5 s; 7-DoF estimators);
- ``fig3``: the paper's fig. 3 case 1 (:func:`tendoscope.studies.paper.fig3`: 7 DoF, circle
  input, 0.1 N tip disturbance over 2-2.25 s unknown to the estimators, initial estimate
  bent far from the truth);
- ``fig2a``: the paper's fig. 2a, one tendon, the ``ky=1,ex=0`` (3-DoF) case;
- ``example``: the shipped 35 s prototype recording with the identified robot
  (:func:`tendoscope.experiment.evaluation.estimate_recording`; ``--quick`` skips it).

Every estimator starts from the scenario's initial estimate with its defaults (SDRE: the
paper's weights; filters: :mod:`tendoscope.estimation.filtering`). Figures per run: mean and
RMS tip error [m] over the whole run, convergence time of the tip error (the rules of
:func:`tendoscope.experiment.evaluation.convergence_time`), mean load error [N] (Euclidean,
after 1 s of settling in each phase, where the truth is known) and the mean wall time per
update [us].
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from tendoscope.estimation.registry import BUILTIN
from tendoscope.estimation.setup import ObserverSettings, build_observer

ESTIMATORS = BUILTIN
"""The estimators compared (names of :mod:`tendoscope.estimation.registry`)."""


def _case(name, t, y_a, u_a, tip, model, x0=None, force=None, settled=None):
    return {"name": name, "t": t, "y_a": y_a, "u_a": u_a, "tip": tip, "model": model, "x0": x0,
            "force": force, "settled": settled}


SHORT_DURATIONS_S = {"load-step": 2.5, "fig3": 2.3, "fig2a (3 DoF)": 0.5, "example": 3.0}
"""[s] run lengths of the short comparison (``compare(durations=SHORT_DURATIONS_S)``, the
test of every case, ``tests/test_bench.py``): each just long enough to hold its event -- the
load step switches on at 2 s, the fig. 3 disturbance acts over 2-2.25 s, fig. 2a's first
half period of the sine; the example's first 3 s hold its first pull (the full runs: 8, 5,
4 and 35 s). Most of the time goes into simulating the three scenarios' plants."""


def scenarios(quick: bool = False, durations: dict | None = None) -> list[dict]:
    """The comparison's data (module docstring) as dicts of arrays; ``durations`` [s] per
    scenario name shortens runs (default: the full ones)."""
    from tendoscope.studies import paper
    from tendoscope.studies.loads import (
        LOAD_STEP_DURATION,
        load_step_run,
        observer_model,
        settled_mask,
    )

    d = durations or {}
    out = []
    r = load_step_run(duration=d.get("load-step", LOAD_STEP_DURATION))
    out.append(_case("load-step", r.t, r.y_a, r.u_a, r.tip, observer_model(), force=r.force,
                     settled=settled_mask(r.t)))
    c = paper.fig3(duration=d.get("fig3", 5.0))[0]
    n = c.plant_model.n
    y = np.array([c.plant_model.tendons(q)[1] for q in c.x_true[:, :n]])
    w = paper.Waveform("circle", 3, paper.AMPLITUDE_N, paper.OMEGA)
    u = np.array([w(t) for t in c.t])
    F = np.zeros((len(c.t), 3))
    t0, t1 = c.disturbance
    F[(c.t >= t0) & (c.t < t1)] = paper.FIG3_DISTURBANCE
    out.append(_case("fig3", c.t, y, u, c.tip_true, c.observer_model, x0=c.x_est[0], force=F))
    c = [k for k in paper.fig2a(duration=d.get("fig2a (3 DoF)", 4.0)) if k.name == "ky=1,ex=0"][0]
    n = c.plant_model.n
    y = np.array([c.plant_model.tendons(q)[1] for q in c.x_true[:, :n]])
    w = paper.Waveform("sine", 1, paper.AMPLITUDE_N, paper.OMEGA)
    out.append(_case("fig2a (3 DoF)", c.t, y, np.array([w(t) for t in c.t]), c.tip_true, c.observer_model))
    return out


def run_case(case: dict, estimator: str, load: bool) -> dict:
    """One estimator over one scenario: the figures of the module docstring."""
    from tendoscope.experiment.evaluation import convergence_time

    m = case["model"]
    settings = ObserverSettings(estimator=estimator, x0="straight" if case["x0"] is None else case["x0"],
                                load_points=(m.L,) if load else None)
    est = build_observer(m.robot, settings, model=m).estimator
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        run = est.run(case["t"], case["y_a"], case["u_a"])
    e = np.linalg.norm(run.tip() - case["tip"], axis=1)
    tc, _ = convergence_time(case["t"], e, t0=float(case["t"][0]))
    row = {"scenario": case["name"], "estimator": estimator, "load": load, "ndof": m.n,
           "mean_tip_error_m": float(np.mean(e)), "rms_tip_error_m": float(np.sqrt(np.mean(e**2))),
           "convergence_time_s": tc, "update_us": 1e6 * run.wall_time / len(case["t"]),
           "statuses": sorted(set(run.status.tolist())), "mean_load_error_N": None, "load_status": run.load_status}
    if load and case["force"] is not None:
        mask = case["settled"] if case["settled"] is not None else case["t"] >= case["t"][0] + 1.0
        row["mean_load_error_N"] = float(np.mean(np.linalg.norm(run.load[mask, :3] - case["force"][mask], axis=1)))
    return row


def run_example(estimator: str, load: bool, duration: float | None = None) -> dict:
    """The shipped example recording through :func:`estimate_recording` (identified robot);
    ``duration`` [s]: only its first samples."""
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.setups import resolve_robot
    from tendoscope.setups.prototype import OBSERVER_BASIS

    robot = resolve_robot(example_path("identified"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = load_recording(example_path("recording"), robot.n_tendons, robot_length=robot.rod.L)
        if duration is not None:
            rec = _head(rec, duration)
        settings = ObserverSettings(estimator=estimator, basis=OBSERVER_BASIS,
                                    load_points=(robot.rod.L,) if load else None)
        rep = estimate_recording(rec, robot, settings)
        m = rep.model
    s = rep.summary()
    return {"scenario": "example", "estimator": estimator, "load": load, "ndof": m.n,
            "mean_tip_error_m": s["mean_tip_error_m"], "rms_tip_error_m": s["rms_tip_error_m"],
            "convergence_time_s": s["convergence_time_s"], "update_us": 1e6 * rep.wall_time / rep.samples,
            "statuses": sorted(s["status_counts"]), "mean_load_error_N": None, "load_status": rep.load_status}


def _head(rec, duration: float):
    """The first ``duration`` seconds of a recording (actuator samples and motion capture)."""
    import dataclasses

    t_end = rec.t[0] + duration
    k, m = rec.t <= t_end, rec.mocap_t <= t_end
    out = dataclasses.replace(rec, t=rec.t[k], y_a=rec.y_a[k], u_a=rec.u_a[k], mocap_t=rec.mocap_t[m],
                              tip=rec.tip[m], markers=rec.markers[m],
                              fext=None if rec.fext is None else rec.fext[m],
                              base_wrench=None if rec.base_wrench is None else rec.base_wrench[m],
                              lines=None if rec.lines is None else rec.lines[k],
                              sensors={c: v[k] for c, v in (rec.sensors or {}).items()})
    return out


def compare(quick: bool = False, log=None, durations: dict | None = None) -> list[dict]:
    """Every estimator with and without load estimation on every scenario (``durations``:
    see :func:`scenarios`; ``"example"`` shortens the example too)."""
    rows = []
    t0 = time.perf_counter()
    for case in scenarios(quick, durations):
        for name in ESTIMATORS:
            for load in (False, True):
                rows.append(run_case(case, name, load))
                if log:
                    log(f"  {case['name']:14s} {name} load={load}: {time.perf_counter() - t0:.1f} s")
    if not quick:
        for name in ESTIMATORS:
            for load in (False, True):
                rows.append(run_example(name, load, (durations or {}).get("example")))
    return rows


def markdown_table(rows: list[dict]) -> str:
    """The comparison as a markdown table (mm, N, s, us)."""
    def f(v, scale=1.0, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v * scale)

    out = ["| scenario | estimator | load state | mean tip error [mm] | RMS tip error [mm] | "
           "convergence [s] | mean load error [N] | update [us] |",
           "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        out.append(f"| {r['scenario']} | {r['estimator']} | {'yes' if r['load'] else 'no'} | "
                   f"{f(r['mean_tip_error_m'], 1e3)} | {f(r['rms_tip_error_m'], 1e3)} | "
                   f"{f(r['convergence_time_s'])} | {f(r['mean_load_error_N'], 1.0, '{:.4f}')} | "
                   f"{f(r['update_us'], 1.0, '{:.0f}')} |")
    return "\n".join(out)


def update_times(model, sim, repeats: int = 3, skip: int = 10) -> dict:
    """``{sdre, ekf, ukf}``: median over the updates (after ``skip``) of the per-update
    minimum over ``repeats`` [us], each estimating the tip load too, on the recording
    ``sim`` (t, y_a, u_a) of ``model``."""
    out = {}
    K = len(sim.t)
    for name in ESTIMATORS:
        times = np.empty((repeats, K))
        for r in range(repeats):
            est = build_observer(model.robot, ObserverSettings(estimator=name, load_points=(model.L,)),
                                 model=model).estimator
            est.warmup()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                for k in range(K):
                    t0 = time.perf_counter()
                    est.update(sim.t[k], sim.y_a[k], sim.u_a[k])
                    times[r, k] = time.perf_counter() - t0
        out[name] = float(np.median(times.min(axis=0)[skip:]) * 1e6)
    return out
