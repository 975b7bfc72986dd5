"""Command-line commands of the experiment pipeline: ``estimate``, ``identify``, ``example``.

- ``tendoscope estimate RUN [--robot NAME|FILE] [--basis SPEC] [--out FILE] [--plot FILE]
  [--json] [--Q ..] [--R ..] [--alpha ..] ...``: run the SDRE observer over a recording
  (``RUN`` a recording .csv, or ``example`` for the shipped one) and compare it with the
  recording's motion-capture ground truth. Without ``--robot``, ``example`` is estimated
  with the robot identified from the shipped identification data
  (``data/prototype-identified.toml``), any other recording with the ``prototype`` preset.
- ``tendoscope identify [RUN] [--weights FILE] [--tensions FILE] [--free FILE] ...``:
  identify E, rho (tip weights), mu (tensions) and eta (free response); ``RUN = example``
  uses the shipped identification files.
- ``tendoscope example generate OUT_DIR [--seed N] [--duration S]``: regenerate the
  synthetic example data set; ``tendoscope example list``: where the shipped files are.

Wiring: :func:`register` adds all three subcommands to an ``argparse`` subparsers object
and sets ``args.func`` (``args.func(args) -> int``). For ``tendoscope.cli``'s
``COMMANDS`` list, :data:`COMMANDS` holds ``(name, register_fn, run_fn)`` triples
(``register_fn(subparsers) -> parser``). numpy and the library are imported inside the
handlers, so ``tendoscope --help`` stays fast. Bad input raises
:class:`~tendoscope.errors.InputError`, which the ``tendoscope`` entry point prints as one
line with exit code 2. Output paths (``--out``, ``--plot``) are checked before the long
run (their directory must exist; none is created), and the results are printed before
the files are written.
"""

from __future__ import annotations

import argparse
import os

from tendoscope.cli.common import (
    EXAMPLE,
    EXPERIMENT_UNITS,
    add_force_argument,
    add_observer_arguments,
    add_progress_arguments,
    basis_from_text,
    estimate_robot_source,
    progress_bar,
)
from tendoscope.errors import InputError

__all__ = ["EXAMPLE", "COMMANDS", "register"]


# --------------------------------------------------------------------------- estimate

_EST_DESC = """\
Run the SDRE observer (paper eqs. 16-18; or --estimator ekf|ukf, Kalman filters with
physical noises) over a recording at its own sample rate, using only the actuator readings
(tendon length change y, actuator force u), optionally also estimating an unknown point
force (--load; ground truth Fext_x/y/z [N] in the recording gives mean_load_error_N after
convergence; see docs/estimators.md); where the recording has
motion-capture ground truth, compare the estimated tip with it: mean / RMS / max tip error,
convergence time (first time from which the tip error stays below max(2 x its median over
the second half, 1 mm) for a full 0.5 s; 'not converged' / null unless that median is below
0.3 x the largest error of the first 0.2 s), marker errors, and the real-time ratio
(observer wall time / recording duration). RUN is a recording .csv (format:
tendoscope.experiment.recording) or 'example' for the shipped 35 s prototype recording, estimated by
default with the robot identified from the shipped identification data
(`tendoscope identify example`, stored as data/prototype-identified.toml), as the real
prototype would be.
"""


def register_estimate(subparsers) -> argparse.ArgumentParser:
    from tendoscope.setups.observers import DEFAULT_OBSERVER_BASIS_MULTI, DEFAULT_OBSERVER_BASIS_ONE

    p = subparsers.add_parser("estimate", help="estimate shape and velocity from a recording",
                              description=_EST_DESC, epilog=EXPERIMENT_UNITS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", help="recording .csv file (or .mcap / .h5 in tendoscope's layout, "
                   "see `tendoscope convert`), or 'example'")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="robot preset or .toml file (default: for RUN 'example' the identified "
                        "robot shipped with it, data/prototype-identified.toml; otherwise the "
                        "prototype preset; '--robot prototype' gives the true example parameters)")
    add_observer_arguments(p, basis_help=(
        f"observer strain basis or fitted basis file (default: {DEFAULT_OBSERVER_BASIS_ONE} for one tendon, "
        f"{DEFAULT_OBSERVER_BASIS_MULTI} for more, chosen in docs/bases.md; the paper's experiment used "
        "ky=1,ex=0)"))
    p.add_argument("--max-gap", default="0.1", metavar="S",
                   help="a longer time between actuator samples restarts the observer from its "
                        "estimate, with a warning, as `tendoscope live` (default 0.1 s)")
    p.add_argument("--out", metavar="FILE", help="write per-sample estimates (CSV) to FILE")
    p.add_argument("--plot", metavar="FILE",
                   help="write a PNG: actuator readings, tip x/z vs measured, tip error, shapes "
                        "(loads the whole recording and keeps every estimate in memory, about "
                        "8 (2n + 4) bytes per sample; without --plot a recording .csv is read "
                        "block by block and memory barely grows with the run: 8 bytes per sample "
                        "and 16 per ground-truth sample)")
    add_force_argument(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (samples, skipped_samples, mean_tip_error_m, "
                        "rms_tip_error_m, max_tip_error_m, convergence_time_s, real_time_ratio, "
                        "estimator, load_labels, load_status, final_load, mean_load_error_N, ...)")
    add_progress_arguments(p)
    return p


def run_estimate(args) -> int:
    from tendoscope.cli.common import check_outputs
    from tendoscope.experiment.synthetic import example_path

    robot_src, note = estimate_robot_source(args)
    path = example_path("recording") if args.run == EXAMPLE else args.run
    # before the long run, not after it; never over an input file
    check_outputs(args, ("out", "plot"), {"RUN": path, "robot": robot_src})
    from tendoscope.cli.common import parse_floats
    from tendoscope.cli.signals import stop_on_signals  # the one deferral of signals (live's too)

    (max_gap,) = parse_floats("max_gap", args.max_gap, n=1, unit="s")
    if not max_gap > 0:
        raise InputError("max_gap", max_gap, "a time > 0 [s]")
    restore, stop = stop_on_signals()   # Ctrl-C / SIGTERM: never inside compiled code
    try:
        return _run_estimate(args, path, robot_src, note, max_gap, stop)
    finally:
        restore()


def _run_estimate(args, path, robot_src, note, max_gap, stop) -> int:
    import warnings

    from tendoscope.cli.common import observer_gravity, observer_settings, progress_bar
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.setups import resolve_robot

    def checkpoint():   # between steps: honour a deferred stop
        if stop.requested:
            raise KeyboardInterrupt

    stop.waiting = True   # reading files (no compiled code): a signal stops at once
    robot = resolve_robot(robot_src)
    settings = observer_settings(args, robot)
    bag = os.path.splitext(path)[1].lower() in (".mcap", ".h5", ".hdf5")
    if not args.plot and not bag and tuple(settings.sensors) == ("tendons",):
        return _run_estimate_streamed(args, path, robot, robot_src, note, settings, max_gap, stop)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)  # reported in the output instead
        if bag:
            from tendoscope.experiment.bags import read_any  # tendoscope's own layout

            rec = read_any(path, n_tendons=robot.n_tendons, robot_length=robot.rod.L)
        else:
            rec = load_recording(path, robot.n_tendons, robot_length=robot.rod.L)
    stop.waiting = False   # from here on compiled code runs: signals are deferred
    checkpoint()
    gravity = observer_gravity(args, rec.gravity)
    bar = progress_bar(args, f"estimate {os.path.basename(path)}")
    try:
        # per-sample estimates streamed to a spool beside --out, never all in memory (the
        # plot needs them: kept only with --plot)
        report = estimate_recording(rec, robot, settings, gravity=gravity, progress=bar, max_gap=max_gap,
                                    should_stop=lambda: stop.requested, keep=bool(args.plot),
                                    spool=bool(args.out),
                                    spool_dir=os.path.dirname(os.path.abspath(args.out)) if args.out else None)
    finally:
        if bar:
            bar.close()
    checkpoint()
    return _estimate_outputs(args, report, robot_src, note, checkpoint)


def _run_estimate_streamed(args, path, robot, robot_src, note, settings, max_gap, stop) -> int:
    """``estimate`` without --plot on a recording CSV: read block by block, nothing per
    sample kept (tendoscope.experiment.streamed.estimate_file)."""
    from tendoscope.cli.common import observer_gravity
    from tendoscope.experiment.streamed import estimate_file

    def checkpoint():
        if stop.requested:
            raise KeyboardInterrupt

    grav = observer_gravity(args, None)   # --gravity, else (None) the recording's '# gravity:'
    stop.waiting = False   # estimate_file sets it while it reads, clears it while compiled code runs
    bar = progress_bar(args, f"estimate {os.path.basename(path)}")
    try:
        report = estimate_file(path, robot, settings, gravity=grav, progress=bar, max_gap=max_gap,
                               should_stop=lambda: stop.requested, spool=bool(args.out),
                               spool_dir=os.path.dirname(os.path.abspath(args.out)) if args.out else None,
                               recording_options={"robot_length": robot.rod.L}, waiting=stop)
    finally:
        if bar:
            bar.close()
    checkpoint()
    return _estimate_outputs(args, report, robot_src, note, checkpoint)


def _estimate_outputs(args, report, robot_src, note, checkpoint) -> int:
    """Print the results, then write the files (a failed write does not lose them)."""
    from tendoscope.cli.common import print_json
    from tendoscope.experiment.evaluation import format_report, write_estimates

    if args.json:
        s = report.summary()
        s["robot_file"] = robot_src if os.path.isfile(robot_src) else None
        s["out"] = args.out
        s["plot"] = args.plot
        print_json(s)
    else:
        if note:
            print(note)
        print(format_report(report))
    if args.out:
        checkpoint()
        write_estimates(args.out, report)
        if not args.json:
            print(f"estimates written to {args.out}")
    if args.plot:
        from tendoscope.plots.experiment import plot_report

        checkpoint()
        plot_report(report, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    return _estimate_exit(report)


def _estimate_exit(report) -> int:
    """0, or :data:`~tendoscope.cli.common.EXIT_NONFINITE` with a message when the
    observer diverged (non-finite propagation) at any sample."""
    from tendoscope.cli.common import nonfinite_exit

    if not report.bad_samples:
        return 0
    name = report.summary()["estimator"]
    first = next((m for _, m in report.messages if "diverged" in m), None)
    why = f": {first}" if first else ""
    return nonfinite_exit("estimate", f"{name} diverged at {report.bad_samples} of {report.samples} samples "
                          f"(first at t = {report.first_bad_t:.6g} s){why}")


# --------------------------------------------------------------------------- identify

_ID_DESC = """\
Identify the model parameters from simple experiments (paper Section V.B), with
scipy.optimize.least_squares on marker positions: (a) E and rho from static tests with
weights hung at the tip (--weights), (b) the disk friction mu from static tests at several
tensions (--tensions; uses the E, rho of (a)), (c) the damping eta from the free response
after a tip load is released (--free; simulated with the model); or, on its own, (d) the
hysteretic friction (mu, pre-sliding length), tendon compliance and load-cell gain and offset
from one slow loading-unloading sweep with holds (--sweep REC, an ordinary recording with
markers and/or tip; tendoscope.experiment.identify_sweep). Reports the fitted values
with 1-sigma uncertainties (cov = s^2 (J^T J)^-1) and the residuals. File formats:
tendoscope.experiment.identify. RUN = 'example' uses the shipped example files (and shows the true
values they were generated with).

--crl DIR identifies the CRL tendon-driven continuum robot from its dataset folder instead
(tendoscope.experiment.crl_identify; docs/real-robot.md): EI and the capstan mu from the
static holds, the disk masses and the damping from the tip releases (ACQUISITION_*), and the
tendon compliance from the processed dynamic runs under DIR (<date>/<run>/processed; takes a
few minutes; --no-compliance skips it). --out writes the robot file with its provenance.
"""


def register_identify(subparsers) -> argparse.ArgumentParser:
    from tendoscope.experiment.identify_sweep import SWEEP_BASIS
    from tendoscope.setups.prototype import IDENTIFY_BASIS, IDENTIFY_DYNAMIC_BASIS

    p = subparsers.add_parser("identify", help="identify E, rho, mu, eta from static and free-response tests, "
                              "or friction, tendon compliance and load cell from a sweep (--sweep)",
                              description=_ID_DESC, epilog=EXPERIMENT_UNITS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", nargs="?", help="'example' for the shipped data (optional)")
    p.add_argument("--weights", metavar="FILE", help="static tip-weight tests (.csv) -> E, rho")
    p.add_argument("--tensions", metavar="FILE", help="static tension tests (.csv) -> mu")
    p.add_argument("--free", metavar="FILE", help="free response (.csv) -> eta")
    p.add_argument("--sweep", metavar="REC", help="recording of a slow loading-unloading sweep with holds "
                   "-> mu, pre-sliding, tendon compliance, load-cell gain and offset "
                   "(tendoscope.experiment.identify_sweep; not with --weights/--tensions/--free)")
    p.add_argument("--fit", metavar="NAMES",
                   help="with --sweep: what to fit, from mu,presliding,compliance,load_gain,load_offset,E "
                        "(default: all but E)")
    p.add_argument("--gravity", metavar="GX,GY,GZ",
                   help="with --sweep: gravity [m/s^2] in the base frame (default: the recording's "
                        "'# gravity:', else 0,0,-9.81)")
    p.add_argument("--robot", default="prototype", metavar="NAME|FILE",
                   help="robot geometry (preset or .toml; default: prototype)")
    p.add_argument("--basis", default=None, metavar="SPEC",
                   help=f"model basis of the static fits (default: {IDENTIFY_BASIS}; with --sweep "
                        f"{SWEEP_BASIS} for disk-guided tendons)")
    p.add_argument("--dynamic-basis", default=IDENTIFY_DYNAMIC_BASIS, metavar="SPEC",
                   help=f"model basis of the free-response fit (default: {IDENTIFY_DYNAMIC_BASIS})")
    p.add_argument("--initial", metavar="K=V,...",
                   help="starting values, e.g. E=1e6,rho=1000,mu=0.05,eta=1000 (these are the defaults)")
    p.add_argument("--out", metavar="FILE", help="write the fitted robot as a .toml robot file")
    p.add_argument("--crl", metavar="DIR", help="identify the CRL robot from its dataset folder (see above)")
    p.add_argument("--no-compliance", action="store_true",
                   help="--crl: skip the tendon-compliance fit on the dynamic runs")
    p.add_argument("--tension-delay", default=None, metavar="S|auto",
                   help="--crl: delay [s] (|S| <= 0.9) of the dynamic runs' tensions in the compliance fit, "
                        "as convert crl --tension-delay (default 0: the recorded stamps, the shipped "
                        "crl-tdcr; auto: each run's estimated lead)")
    add_force_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object with every fit")
    add_progress_arguments(p)
    return p


def run_identify_crl(args) -> int:
    """``tendoscope identify --crl DIR``: a thin layer over :mod:`tendoscope.experiment.crl_identify`."""
    import dataclasses

    from tendoscope.cli.common import check_outputs, parse_delay, print_json
    from tendoscope.experiment.crl_identify import identify_crl, robot_text
    from tendoscope.fileio import atomic_write_text

    check_outputs(args, ("out",), {"crl": args.crl})
    if not os.path.isdir(args.crl):
        raise InputError("crl", args.crl, "a CRL dataset folder (with ACQUISITION_* and dated run folders)")
    for k in ("weights", "tensions", "free", "run", "sweep", "fit", "gravity"):
        if getattr(args, k, None) is not None:
            raise InputError(k, getattr(args, k), "nothing with --crl (it reads its own files)")
    td = 0.0
    if args.tension_delay is not None:
        if args.no_compliance:
            raise InputError("tension-delay", args.tension_delay, "nothing with --no-compliance (it delays "
                             "the compliance fit's tensions)")
        td = parse_delay("tension-delay", args.tension_delay)
    bar = progress_bar(args, "identify crl")
    try:
        ident = identify_crl(args.crl, compliance=not args.no_compliance, progress=bar, tension_delay=td)
    finally:
        if bar:
            bar.close()
    if args.json:
        d = {f.name: getattr(ident, f.name) for f in dataclasses.fields(ident) if f.name not in ("robot", "compliance")}
        c = ident.compliance
        d["compliance_m_N"] = None if c is None else {"c": c.c, "sd": c.sd, "rms_m": c.rms, "samples": c.samples,
                                                      "shape_rms_m": c.shape_rms, "mocap_lead_s": c.leads,
                                                      "tension_delay_s": c.tension_delays,
                                                      "per_run_tendon": {f"{r}:{k}": v for (r, k), v in c.per.items()}}
        d["E_Pa"] = ident.E
        d["out"] = args.out
        print_json(d)
    else:
        print("\n".join(ident.lines()))
    if args.out:
        atomic_write_text(args.out, robot_text(ident))
        if not args.json:
            print(f"robot written to {args.out}")
    return 0


def _parse_initial(text):
    from tendoscope.errors import check_finite
    from tendoscope.experiment.identify import INITIAL_GUESS, PARAMETER_UNITS

    out = {}
    if not text:
        return out
    for item in text.split(","):
        k, sep, v = item.partition("=")
        k = k.strip()
        if not sep or k not in INITIAL_GUESS:
            raise InputError("initial", item, "K=V with K one of " + ", ".join(INITIAL_GUESS))
        out[k] = check_finite(f"initial.{k}", v.strip(), positive=True, unit=PARAMETER_UNITS[k])
    return out


def run_identify(args) -> int:
    import json

    if getattr(args, "crl", None):
        return run_identify_crl(args)
    for k in ("tension_delay", "no_compliance"):
        if getattr(args, k, None):
            raise InputError(k.replace("_", "-"), getattr(args, k), "nothing without --crl (a CRL option)")

    from tendoscope.cli.common import check_outputs, print_json
    from tendoscope.experiment.identify import identify, load_identification
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import save_robot
    from tendoscope.setups import resolve_robot

    if args.sweep is not None:
        return run_identify_sweep(args)
    for k in ("fit", "gravity"):
        if getattr(args, k) is not None:
            raise InputError(k, getattr(args, k), "--" + k + " only with --sweep")
    # before the fits, not after them; never over an input file
    check_outputs(args, ("out",), {"robot": args.robot, "weights": args.weights,
                                   "tensions": args.tensions, "free": args.free})
    robot = resolve_robot(args.robot)
    from tendoscope.setups.prototype import IDENTIFY_BASIS

    basis = basis_from_text("basis", IDENTIFY_BASIS if args.basis is None else args.basis)
    dynamic_basis = basis_from_text("dynamic-basis", args.dynamic_basis)
    from tendoscope.simulation.basis_fit import PodSpec

    for name, b in (("basis", basis), ("dynamic-basis", dynamic_basis)):
        if isinstance(b, PodSpec):   # its modes would follow the material being fitted
            raise InputError(name, b.spec, "a basis spec or basis file (not a run-time 'pod:' basis)")
    initial = _parse_initial(args.initial)
    files = {"weights": args.weights, "tensions": args.tensions, "free": args.free}
    truth = None
    if args.run is not None:
        if args.run != EXAMPLE:
            raise InputError("RUN", args.run, "'example' (or give --weights/--tensions/--free files)")
        for k in files:
            files[k] = files[k] or example_path(k)
        with open(example_path("truth"), encoding="utf-8") as fh:
            truth = json.load(fh)["true_parameters"]
    if not any(files.values()):
        raise InputError("identify", "no data", "--weights, --tensions and/or --free files, or 'example'")
    w, t, f = load_identification(robot, files["weights"], files["tensions"], files["free"])
    bar = progress_bar(args, "identify")
    try:
        rep = identify(robot, w, t, f, basis=basis, dynamic_basis=dynamic_basis,
                       initial=initial, progress=bar)
    finally:
        if bar:
            bar.close()
    # the results first, then the robot file (a failed write does not lose them)
    if args.json:
        d = rep.as_dict()
        d["files"] = files
        d["true_parameters"] = truth
        d["out"] = args.out
        print_json(d)
    else:
        names = {"E": "E_Pa", "rho": "rho_kg_m3", "eta": "eta_Pa_s", "mu": "mu"}
        for fit in rep.fits():
            print(fit.describe())
            if truth is not None:
                parts = []
                for nme, v in zip(fit.names, fit.values, strict=True):
                    tv = truth[names[nme]]
                    tv = tv[0] if isinstance(tv, list) else tv
                    parts.append(f"{nme}: true {tv:.4g}, error {100 * (v - tv) / tv:+.2f} %")
                print("    " + "; ".join(parts))
        print(f"total {rep.wall_time:.2f} s")
    if args.out:
        save_robot(rep.robot, args.out)
        if not args.json:
            print(f"fitted robot written to {args.out}")
    return 0


def run_identify_sweep(args) -> int:
    """``tendoscope identify --sweep REC``: the fit of :mod:`tendoscope.experiment.identify_sweep`."""
    import warnings

    from tendoscope.cli.common import check_outputs, observer_gravity, print_json
    from tendoscope.experiment.identify_sweep import PARAMETERS, identify_sweep
    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.model.robotfile import save_robot
    from tendoscope.setups import resolve_robot

    for k in ("run", "weights", "tensions", "free"):
        if getattr(args, k) is not None:
            raise InputError(k, getattr(args, k), "no other identification data with --sweep (one fit at a time)")
    check_outputs(args, ("out",), {"robot": args.robot, "sweep": args.sweep})
    robot = resolve_robot(args.robot)
    basis = None if args.basis is None else basis_from_text("basis", args.basis)
    from tendoscope.simulation.basis_fit import PodSpec

    if isinstance(basis, PodSpec):   # its modes would follow the parameters being fitted
        raise InputError("basis", basis.spec, "a basis spec or basis file (not a run-time 'pod:' basis)")
    fit = None if args.fit is None else tuple(x.strip() for x in args.fit.split(","))
    initial = {}
    for item in (args.initial.split(",") if args.initial else []):
        k, sep, v = item.partition("=")
        from tendoscope.parsing import parse_float

        try:
            initial[k.strip()] = parse_float(v.strip()) if sep else None
        except ValueError:
            initial[k.strip()] = None
        if not sep or k.strip() not in PARAMETERS or initial[k.strip()] is None:
            raise InputError("initial", item, "K=V with K one of " + ", ".join(PARAMETERS))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        # a tendon cannot shorten by more than the robot's length (the unit check's limit)
        rec = load_recording(args.sweep, robot.n_tendons, robot_length=robot.rod.L,
                             max_length_change=robot.rod.L)
    gravity = observer_gravity(args, rec.gravity)
    kw = {} if fit is None else {"fit": fit}
    rep = identify_sweep(robot, rec, basis=basis, gravity=gravity, initial=initial, **kw)
    import math

    if not all(math.isfinite(float(v)) for v in rep.values):   # exit 3, nothing written
        from tendoscope.cli.common import nonfinite_exit

        return nonfinite_exit("identify --sweep: fitted values",
                              "the sweep may not excite the fitted parameters (try fewer with --fit)")
    if args.json:
        d = rep.as_dict()
        d["sweep"] = args.sweep
        d["out"] = args.out
        print_json(d)
    else:
        print(rep.describe())
    if args.out:
        save_robot(rep.robot, args.out)
        if not args.json:
            print(f"calibrated robot written to {args.out}")
    return 0


# --------------------------------------------------------------------------- example

_EX_DESC = """\
The synthetic prototype example (tendoscope.experiment.synthetic): 'generate OUT_DIR' simulates a
35 s random-pull recording (0-7 N) with an independent plant (--plant elastica, the default: a
PyElastica discrete Cosserat rod, tendoscope.plant, needs tendoscope[plant]; or --plant gvs:
tendoscope's own 9-DoF model, basis ky=5,ex=2, pulls 0.2-2.5 N) and realistic sensors (4096-count encoder on a 6 mm pulley, 0.01 N load-cell noise, 90 Hz motion capture
with 0.3 mm noise; markers at L/2, 3L/4, L), plus matching identification data and the
robot identified from it (prototype-identified.toml, as `tendoscope identify example`;
`tendoscope estimate example` uses it). Seeded and deterministic; takes about 10 minutes
with the elastica plant (about a minute with gvs).
OUT_DIR is created if missing. 'list' prints the shipped files.
"""


def register_example(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("example", help="the shipped synthetic prototype example",
                              description=_EX_DESC, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="example_command", metavar="ACTION", required=True)
    g = sub.add_parser("generate", help="regenerate the example data set into OUT_DIR",
                       description=_EX_DESC, formatter_class=argparse.RawDescriptionHelpFormatter)
    g.add_argument("out_dir", metavar="OUT_DIR")
    g.add_argument("--seed", default="0", metavar="N", help="random seed (default 0)")
    g.add_argument("--duration", default="35", metavar="S", help="recording length [s] (default 35)")
    add_force_argument(g)
    g.add_argument("--plant", default="elastica", choices=("elastica", "gvs"),
                   help="plant that generates the data (default elastica: the independent "
                        "PyElastica rod; gvs: tendoscope's own model)")
    add_progress_arguments(g)
    sub.add_parser("list", help="print the shipped example files")
    return p


def run_example(args) -> int:
    from tendoscope.cli.common import parse_floats, parse_int

    if args.example_command == "list":
        from tendoscope.experiment.synthetic import EXAMPLE_FILES, data_path

        for role, name in EXAMPLE_FILES.items():
            print(f"{role:9s} {data_path(name)}")
        return 0
    from tendoscope.experiment.synthetic import generate_example

    seed = parse_int("seed", args.seed, minimum=0)
    (duration,) = parse_floats("duration", args.duration, n=1, unit="s")
    if duration <= 0:
        raise InputError("duration", duration, "a recording length > 0 [s]")
    if args.plant == "elastica":
        from tendoscope.plant.recordings import example_plant

        plant = example_plant()
    else:
        from tendoscope.experiment.synthetic import gvs_example_plant

        plant = gvs_example_plant()
    bar = progress_bar(args, "generate")
    try:
        paths = generate_example(args.out_dir, seed=seed, duration=duration, progress=bar, plant=plant)
    finally:
        if bar:
            bar.close()
    for role, p in paths.items():
        print(f"{role:9s} {p}")
    return 0


# --------------------------------------------------------------------------- wiring

COMMANDS = [
    ("estimate", register_estimate, run_estimate),
    ("identify", register_identify, run_identify),
    ("example", register_example, run_example),
]
"""``(name, register(subparsers) -> parser, run(args) -> int)`` for ``tendoscope.cli``."""


def register(subparsers) -> None:
    """Add ``estimate``, ``identify`` and ``example`` to ``subparsers``; each parser gets
    ``func`` (``args.func(args) -> int``)."""
    for _, reg, run in COMMANDS:
        p = reg(subparsers)
        p.set_defaults(func=run)
