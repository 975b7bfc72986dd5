"""CLI commands ``simulate``, ``observability`` and ``reproduce`` (thin layer)."""

from __future__ import annotations

import argparse
import sys

from tendoscope.cli.common import (
    FRAMES_HELP,
    PROG,
    add_force_argument,
    add_model_arguments,
    check_outputs,
    model_from_args,
    nonfinite_exit,
    parse_floats,
    print_json,
)
from tendoscope.errors import InputError

_SIM_DESC = """\
Forward-dynamics simulation of the GVS model from its static equilibrium at zero tension
(at rest), under a named tendon input waveform. Prints the tip at the end (and, with
--json, the sampled trajectory); --plot writes a PNG of tip, tensions, tendon length
changes and shape snapshots. Robots whose tendons have friction = "hysteretic" are simulated
with their disks' friction states (fixed-step RK4 at --dt or the stable step, whichever is
smaller; --integrator does not apply); --json then gives friction_states too.

input waveforms (--input KIND[:key=value,...]), tensions T >= 0 in N, u_a = -T:
  sine      T = amp (1 - cos(omega t)) / 2 on one tendon (the paper's pulling-only sine)
  circle    three tendons phased 120 deg apart (tip draws a circle; needs 3 tendons)
  constant  T = amp;  step: T = amp for t >= t_on;  random: smooth random pulling
  zero      no tension
  keys: amp [N] (default 7), omega [rad/s] (default 5), tendon (1-based), t_on [s], seed,
  bandwidth [Hz]
"""


def register_simulate(sub):
    p = sub.add_parser("simulate", help="simulate the dynamics under a tendon input",
                       description=_SIM_DESC, epilog=FRAMES_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_model_arguments(p)
    p.add_argument("--duration", required=True, metavar="S", help="simulated time [s]")
    p.add_argument("--input", default="sine", metavar="SPEC",
                   help="tendon input waveform (default 'sine': 7 N, 5 rad/s on tendon 1)")
    p.add_argument("--integrator", default="stiff", choices=["stiff", "rk45", "rk4"],
                   help="time integrator (default stiff: implicit, recommended)")
    p.add_argument("--rtol", default="1e-6", help="relative tolerance (adaptive integrators)")
    p.add_argument("--atol", default="1e-9", help="absolute tolerance (adaptive integrators)")
    p.add_argument("--dt", default="2e-5", help="step [s] of the fixed-step rk4 integrator")
    p.add_argument("--dt-out", default="0.01", metavar="S", help="output interval [s] (default 0.01)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure")
    add_force_argument(p)
    p.add_argument("--progress", action="store_true", help="show a progress bar even if stderr is not a terminal")
    return p


def run_simulate(args) -> int:
    import numpy as np

    from tendoscope.progress import ProgressBar
    from tendoscope.simulation.inputs import parse_input
    from tendoscope.simulation.integrators import get_integrator
    from tendoscope.simulation.simulate import simulate
    from tendoscope.simulation.statics import solve_statics

    (duration,) = parse_floats("duration", args.duration, n=1, unit="s")
    (dt_out,) = parse_floats("dt_out", args.dt_out, n=1, unit="s")
    if duration <= 0:
        raise InputError("duration", duration, "a simulated time > 0 [s]")
    if not 0 < dt_out <= duration:
        raise InputError("dt_out", dt_out, f"an output interval in (0, {duration}] s")
    check_outputs(args, ("plot",))
    opts = {}
    if args.integrator == "rk4":
        (opts["dt"],) = parse_floats("dt", args.dt, n=1, unit="s")
        if opts["dt"] > duration:
            raise InputError("dt", opts["dt"], f"a step in (0, {duration}] s")
    else:
        (opts["rtol"],) = parse_floats("rtol", args.rtol, n=1)
        (opts["atol"],) = parse_floats("atol", args.atol, n=1)
    integrator = get_integrator(args.integrator, **opts)  # validates the options (InputError)
    model = model_from_args(args)
    wave = parse_input(args.input, model.n_a)
    q0 = solve_statics(model, np.zeros(model.n_a), raise_on_fail=True).q
    from tendoscope.model.friction import FrictionStates

    if FrictionStates(model).n:   # hysteretic tendons: the friction states are simulated too
        from tendoscope.simulation.friction_dynamics import simulate_hysteretic

        sim = simulate_hysteretic(model, duration, wave, x0=np.r_[q0, 0 * q0], dt=opts.get("dt"), dt_out=dt_out)
    else:
        bar = ProgressBar("simulate", force=args.progress)
        try:
            sim = simulate(model, duration, wave, x0=np.r_[q0, 0 * q0], integrator=integrator,
                           dt_out=dt_out, progress=bar)
        finally:
            bar.close()
    if args.plot:
        from tendoscope.plots.figures import plot_simulation

        plot_simulation(sim, model, args.plot)
    out = {"robot": model.robot.name, "basis": model.basis.spec, "ndof": model.n,
           "input": args.input, "integrator": sim.method, "success": sim.success,
           "message": sim.message, "steps": sim.n_steps, "f_evals": sim.n_f_evals,
           "wall_time_s": sim.wall_time, "real_time_ratio": sim.real_time_ratio,
           "final_tip_position": sim.tip[-1]}
    if sim.friction_states is not None:
        out["final_friction_states"] = sim.friction_states[-1]
    if args.json:
        out.update({"t": sim.t, "tip_position": sim.tip, "q": sim.q,
                    "tension": -sim.u_a, "tendon_length_change": sim.y_a})
        if sim.friction_states is not None:
            out["friction_states"] = sim.friction_states
        print_json(out)
    else:
        print(f"robot {model.robot.name}, basis {model.basis.spec} ({model.n} DoF), input {args.input}")
        print(f"integrator {sim.method}: {sim.n_steps} steps, {sim.n_f_evals} model evaluations, "
              f"{sim.wall_time:.2f} s wall for {duration:g} s simulated (real-time ratio {sim.real_time_ratio:.3f})")
        x, y, z = 1e3 * sim.tip[-1]
        print(f"tip at t = {sim.t[-1]:g} s: x = {x:.2f} mm, y = {y:.2f} mm, z = {z:.2f} mm")
        if args.plot:
            print(f"figure written to {args.plot}")
    if not (np.all(np.isfinite(sim.q)) and np.all(np.isfinite(sim.tip))):
        return nonfinite_exit("simulate", "the integration blew up (a stiff model: use --integrator stiff)")
    if not sim.success:
        print(f"{PROG}: error: simulate: {sim.message}", file=sys.stderr)
        return 2
    return 0


_OBS_DESC = """\
Observability of the SDRE observer's state-dependent pair (C(x), A(x) + alpha I) (paper
eq. 21, PBH test), at the static equilibria reached by pulling each tendon from 0 up to
--max-tension (and at the rest state). Reports the rank (of 2n), a dimensionless margin
(smallest PBH singular value after balancing; ~1e-16 means numerically unobservable),
and detectability (what the Riccati equation needs). Exit code 0 if detectable at every
state, 1 otherwise.
"""


def register_observability(sub):
    p = sub.add_parser("observability", help="is the state observable from the tendons?",
                       description=_OBS_DESC, epilog=FRAMES_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_model_arguments(p)
    p.add_argument("--alpha", default="1.0", help="observer decay shift alpha [1/s] (paper: 1)")
    p.add_argument("--max-tension", default="7.0", metavar="T", help="largest tension [N] (default 7)")
    p.add_argument("--levels", default="4", help="tension levels per tendon (default 4)")
    p.add_argument("--load", metavar="tip|X=ARC",
                   help="also test an unknown point force [N, spatial frame] at the tip or at arc length "
                        "X [m] as part of the state (random walk): which of its components the tendons "
                        "see (static load-to-tendon map Ba^T K^-1 Bw, tendoscope.estimation.load) and "
                        "whether the augmented pair with the observable ones is detectable")
    p.add_argument("--sensors", default="tendons", metavar="LIST",
                   help="readings, comma-separated: tendons (default), base-wrench, imu (docs/fusion.md); "
                        "with more than one, a table of the modes and static shape coordinates each "
                        "sensor alone and all together make observable")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _sensor_parts(model, names):
    """``(stack or None, {label: measurement})`` for ``observability --sensors``."""
    from tendoscope.estimation.sensors import parse_sensors, sensor_measurement

    names = parse_sensors(names)
    meas = sensor_measurement(model, names)
    parts = {}
    if len(names) > 1 or names != ("tendons",):
        for s in names:
            parts[s] = model.system.measurement if s == "tendons" else sensor_measurement(model, [s])
        if len(names) > 1:
            parts["+".join(names)] = meas
    return meas, parts


def run_observability(args) -> int:
    import numpy as np

    from tendoscope.cli.common import parse_int
    from tendoscope.estimation.observability import observability_at
    from tendoscope.estimation.riccati import solve_filter_are
    from tendoscope.estimation.sdc import sdc_form
    from tendoscope.simulation.statics import solve_statics

    (alpha,) = parse_floats("alpha", args.alpha, n=1, unit="1/s")
    (tmax,) = parse_floats("max_tension", args.max_tension, n=1, unit="N")
    if tmax < 0:
        raise InputError("max_tension", tmax, "a tension >= 0 [N]")
    levels = parse_int("levels", args.levels, minimum=1)
    model = model_from_args(args)
    n = model.n
    load_X = None
    if args.load is not None:
        from tendoscope.estimation.load import parse_load_spec

        load_X = parse_load_spec(args.load, model.L)
    states = [("rest (zero tension)", np.zeros(model.n_a))]
    for k in range(model.n_a):
        for T in np.linspace(tmax / levels, tmax, levels):
            u = np.zeros(model.n_a)
            u[k] = -T
            states.append((f"T{k + 1} = {T:.3g} N", u))
    rows = []
    meas, parts = _sensor_parts(model, getattr(args, "sensors", "tendons"))
    for label, u in states:
        res = solve_statics(model, u)
        x = np.r_[res.q, np.zeros(n)]
        r = observability_at(model, x, alpha, measurement=meas)
        if meas is None:
            s = sdc_form(model, x, u)
            Rw = 0.1 * np.eye(model.n_a)
        else:
            from tendoscope.estimation.sdre import default_R

            s = model.system_with(meas).sdc(x, u)
            Rw = np.diag(default_R(meas))
        ric = solve_filter_are(s.A, s.C, 10 * np.eye(2 * n), Rw, alpha)
        row = {"state": label, "statics_converged": res.converged, **r.as_dict(), "riccati": ric.status}
        if parts:
            from tendoscope.estimation.observability import sensor_observability

            row["sensors"] = sensor_observability(model, x, parts, alpha)
        if load_X is not None:
            row["load"] = _load_row(model, x, u, load_X, alpha)
        rows.append(row)
    ok = all(r["detectable"] for r in rows)
    summary = {"robot": model.robot.name, "basis": model.basis.spec, "ndof": n,
               "n_tendons": model.n_a, "alpha": alpha, "observable_everywhere": all(r["observable"] for r in rows),
               "detectable_everywhere": ok, "min_margin": min(r["margin"] for r in rows), "states": rows}
    if load_X is not None:
        labels = rows[0]["load"]["labels"]
        summary["load_point_m"] = load_X
        summary["load_observable_everywhere"] = {lab: all(r["load"]["observable"][j] for r in rows)
                                                 for j, lab in enumerate(labels)}
        summary["load_observable_somewhere"] = {lab: any(r["load"]["observable"][j] for r in rows)
                                                for j, lab in enumerate(labels)}
    if args.json:
        print_json(summary)
    else:
        print(f"robot {model.robot.name}, basis {model.basis.spec}: state size 2n = {2 * n}, "
              f"{model.n_a if meas is None else meas.ny} output(s), alpha = {alpha:g} 1/s")
        print(f"{'state':24s} {'rank':>7s} {'margin':>10s}  observable detectable riccati")
        for r in rows:
            print(f"{r['state']:24s} {r['rank']:>3d}/{2 * n:<3d} {r['margin']:10.2e}  {str(r['observable']):10s} {str(r['detectable']):10s} {r['riccati']}")
        if parts:
            print(f"per sensor: modes seen (of {2 * n}) / static shape coordinates fixed (of {n})")
            print(f"{'state':24s} " + " ".join(f"{k:>24s}" for k in parts))
            for r in rows:
                print(f"{r['state']:24s} " + " ".join(
                    f"{str(v['modes_seen']) + ' / ' + str(v['static_rank']):>24s}" for v in r["sensors"].values()))
        bad = [r for r in rows if not r["observable"]]
        if bad:
            lam = bad[0]["unobservable_eigenvalues"][0]
            print(f"not observable at {len(bad)} state(s), e.g. {bad[0]['state']}: mode lambda = {lam[0]:.3g}{lam[1]:+.3g}j of A + alpha I is invisible to the tendons")
        if load_X is not None:
            print(f"unknown force at X = {load_X:g} m (spatial components; 'unobservable' ones are held at zero by the estimators):")
            for r in rows:
                ld = r["load"]
                seen = [lab.split("@")[0] for lab, o in zip(ld["labels"], ld["observable"], strict=True) if o]
                print(f"  {r['state']:22s} observable: {', '.join(seen) or 'none':10s} rank {ld['rank']}  "
                      f"augmented pair detectable: {ld['augmented_detectable']}")
        print("verdict: " + ("detectable everywhere tested (the SDRE observer has a stabilising gain)" if ok else "NOT detectable somewhere: the Riccati equation has no stabilising solution there"))
    return 0 if ok else 1


def _load_row(model, x, u, X, alpha):
    """Load observability at state ``x`` under ``u`` for the ``observability --load`` table."""
    import numpy as np

    from tendoscope.estimation.load import LoadAugmentation, load_observability
    from tendoscope.estimation.pbh import pbh_test

    d = load_observability(model, x, points=[X])
    keep = [lab for lab, o in zip(d["labels"], d["observable"], strict=True) if o]
    det = None
    if keep:
        aug = LoadAugmentation(model, [X], components=keep)
        s = aug.sdc(np.r_[x, np.zeros(aug.n_w)], u)
        det = pbh_test(s.A, s.C, alpha).detectable
    d["augmented_detectable"] = det
    return d


_REP_DESC = """\
Reproduce the paper's simulation studies (Section IV): fig2a (one tendon, same model,
1-4 DoF), table2 (one tendon, 10-DoF plant, 1-4 DoF observers, timing), fig3 (three
tendons, 7 DoF, circle input, gravity / gravity + point force, tip disturbance). The
choices the paper leaves open are documented in tendoscope.studies.paper. Time and t_r count
the observer alone (whole run in one batch at 100 Hz / simulated duration).
"""


def register_reproduce(sub):
    p = sub.add_parser("reproduce", help="reproduce the paper's simulation studies",
                       description=_REP_DESC, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", choices=["fig2a", "table2", "fig3"])
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="write the figure")
    add_force_argument(p)
    p.add_argument("--progress", action="store_true", help="progress bar even if stderr is not a terminal")
    return p


def run_reproduce(args) -> int:
    from tendoscope.progress import ProgressBar
    from tendoscope.studies import paper as scenarios

    check_outputs(args, ("plot",))
    fn, summarize = scenarios.SCENARIOS[args.study]
    bar = ProgressBar(args.study, force=args.progress)
    try:
        cases = fn(progress=bar)
    finally:
        bar.close()
    summary = summarize(cases)
    if args.plot:
        from tendoscope.plots import figures as plots

        if args.study == "fig3":
            plots.plot_fig3(cases, args.plot)
        else:
            title = {"fig2a": "Fig. 2a: one tendon, same model", "table2": "Fig. 2b: 10-DoF plant, 1-4 DoF observers"}[args.study]
            plots.plot_tip_errors(cases, args.plot, title)
    if args.json:
        print_json(summary)
        return 0
    if args.study == "table2":
        print(f"{'basis':12s} {'ndof':>4s} {'time [s]':>9s} {'t_r':>8s} {'mean tip err [cm]':>18s}   paper: time, t_r, err")
        for row, p in zip(summary, scenarios.PAPER_TABLE2, strict=True):
            print(f"{row['basis']:12s} {row['ndof']:4d} {row['time_s']:9.3f} {row['t_r']:8.4f} {row['mean_tip_error_cm']:18.2f}   {p[1]:.2f} s, {p[2]:.2f}, {p[3]:.2f} cm")
    elif args.study == "fig2a":
        for row in summary:
            errs = ", ".join(f"{v:.3g}" for v in row["tip_error_cm_at"])
            print(f"{row['basis']:12s} {row['ndof']} DoF: tip error at t = 0..4 s [cm]: {errs}; converged (< 1 mm) within {row['converged_within_s']} s; t_r {row['t_r']:.4f}")
    else:
        for row in summary:
            print(f"{row['case']}: converged within {row['converged_within_s']} s, mean tip error after convergence {row['mean_tip_error_cm_after_convergence']:.3f} cm, max during disturbance {row['max_tip_error_cm_during_disturbance'] or float('nan'):.2f} cm, t_r {row['t_r']:.4f}")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0
