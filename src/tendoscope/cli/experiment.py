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

from tendoscope.cli.common import add_force_argument
from tendoscope.errors import InputError

EXAMPLE = "example"

_UNITS = """\
units and frames:
  SI units: m, N, s. Base clamped at the origin, rest axis +x; positions in the base frame.
  Actuator forces u = -T (negative = pulling); tendon length change y [m], negative when
  reeled in. Tip errors are Euclidean distances [m] (shown in mm).
  Prototype set-up: gravity (0, 0, -9.81) m/s^2 (rod horizontal, tendon 1 on top at +z).
"""


# --------------------------------------------------------------------------- progress


def _progress(args, label):
    """The shared :class:`~tendoscope.progress.ProgressBar` (stderr; drawn when stderr is a
    terminal, or always with ``--progress``; never with ``--no-progress``)."""
    from tendoscope.progress import ProgressBar

    want = getattr(args, "progress", None)
    bar = ProgressBar(label, enabled=want is not False, force=bool(want))
    return bar if bar.enabled else None


def _add_progress(p):
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="show a progress bar on stderr (default: only when stderr is a terminal)")
    g.add_argument("--no-progress", dest="progress", action="store_false",
                   help="never show a progress bar")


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
    from tendoscope.setups.bases import DEFAULT_OBSERVER_BASIS_MULTI, DEFAULT_OBSERVER_BASIS_ONE

    p = subparsers.add_parser("estimate", help="estimate shape and velocity from a recording",
                              description=_EST_DESC, epilog=_UNITS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", help="recording .csv file (or .mcap / .h5 in tendoscope's layout, "
                   "see `tendoscope convert`), or 'example'")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="robot preset or .toml file (default: for RUN 'example' the identified "
                        "robot shipped with it, data/prototype-identified.toml; otherwise the "
                        "prototype preset; '--robot prototype' gives the true example parameters)")
    p.add_argument("--basis", default=None, metavar="SPEC|FILE",
                   help=f"observer strain basis or fitted basis file (default: {DEFAULT_OBSERVER_BASIS_ONE} "
                        f"for one tendon, {DEFAULT_OBSERVER_BASIS_MULTI} for more, chosen in docs/bases.md; "
                        "the paper's experiment used ky=1,ex=0)")
    p.add_argument("--gravity", metavar="GX,GY,GZ",
                   help="gravity [m/s^2], base frame (default: the recording's '# gravity:' "
                        "comment, else 0,0,-9.81)")
    p.add_argument("--n-gauss", metavar="N", help="Gauss points of the observer model")
    add_observer_arguments(p)
    p.add_argument("--out", metavar="FILE", help="write per-sample estimates (CSV) to FILE")
    p.add_argument("--plot", metavar="FILE",
                   help="write a PNG: actuator readings, tip x/z vs measured, tip error, shapes")
    add_force_argument(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (samples, skipped_samples, mean_tip_error_m, "
                        "rms_tip_error_m, max_tip_error_m, convergence_time_s, real_time_ratio, "
                        "estimator, load_labels, load_status, final_load, mean_load_error_N, ...)")
    _add_progress(p)
    return p


def add_observer_arguments(p) -> None:
    """The estimator options shared by ``estimate``, ``live`` and ``view`` (see
    :func:`observer_options`)."""
    p.add_argument("--estimator", default="sdre", metavar="NAME",
                   help="estimator of tendoscope.estimation.registry: sdre (default, the paper's SDRE "
                        "observer), ekf or ukf (extended / unscented Kalman filter with physical noises, "
                        "see docs/estimators.md)")
    p.add_argument("--load", metavar="tip|X=ARC",
                   help="also estimate an unknown point force [N, spatial frame] at the tip or at arc "
                        "length X [m]; components that the tendons cannot see are held at zero "
                        "(status 'unobservable'); output columns load_x, load_y, load_z")
    p.add_argument("--load-noise", metavar="N",
                   help="random-walk intensity of the load [N/sqrt(s)] (default: 10 for sdre, whose "
                        "weights are not covariances; 0.1 for ekf/ukf)")
    p.add_argument("--Q", default=None, metavar="Q",
                   help="sdre state weight: a scalar (Q I) or a comma-separated diagonal of 2n values "
                        "(default 10, the paper's)")
    p.add_argument("--R", default=None, metavar="R",
                   help="sdre output weight: scalar or diagonal of n_tendons values (default 0.1)")
    p.add_argument("--alpha", default=None, metavar="A", help="sdre decay-rate shift [1/s] (default 1)")
    p.add_argument("--substeps", default=None, metavar="N",
                   help="sdre frozen-coefficient parts per sample interval (default 1)")
    p.add_argument("--measurement-noise", metavar="M",
                   help="ekf/ukf: standard deviation of each tendon length reading [m], scalar or one "
                        "per tendon (default 3e-4: sensor plus model error)")
    p.add_argument("--process-noise", metavar="S",
                   help="ekf/ukf: process-noise intensities of [q, qdot(, load)] [unit/sqrt(s)], a "
                        "scalar or one per state (default 1e-3 on q, 3 on qdot (0.3 with --load))")
    p.add_argument("--sensors", default="tendons", metavar="LIST",
                   help="readings the observer fuses, comma-separated: tendons (default), base-wrench "
                        "(a base force/torque sensor, columns Fb_x..Mb_z; offset estimated from the "
                        "first 20 samples at rest), imu (a tip IMU, columns imu_gx..imu_wz); see "
                        "docs/fusion.md")
    p.add_argument("--x0", default="straight", choices=("straight", "statics"),
                   help="initial estimate: straight at rest (default, as the paper) or the model's "
                        "equilibrium under the first force sample")


def observer_options(args, robot_length: float) -> dict:
    """The keyword arguments of :func:`tendoscope.experiment.evaluation.make_observer` from
    :func:`add_observer_arguments`' options; ``robot_length`` [m] resolves ``--load``. The
    SDRE's weights with ``--estimator ekf|ukf``, or the filters' noises with another
    estimator, are errors (not silently ignored)."""
    from tendoscope.cli.common import parse_floats, parse_int
    from tendoscope.estimation.registry import FILTERS
    from tendoscope.limits import MAX_SUBSTEPS

    sdre_only = {"Q": args.Q, "R": args.R, "alpha": args.alpha, "substeps": args.substeps}
    filter_only = {"measurement-noise": args.measurement_noise, "process-noise": args.process_noise}
    for k, v in (sdre_only if args.estimator in FILTERS else filter_only).items():
        if v is not None:
            raise InputError(k, v, f"no --{k} with --estimator {args.estimator} (see --help)")

    def given(v, default):
        return default if v is None else v

    (alpha,) = parse_floats("alpha", given(args.alpha, "1"), n=1, unit="1/s", nonneg=True)
    fopts = {}
    if args.measurement_noise is not None:
        fopts["measurement_noise"] = _weights("measurement-noise", args.measurement_noise, "m")
    if args.process_noise is not None:
        fopts["process_noise"] = _weights("process-noise", args.process_noise)
    load_points = load_noise = None
    if args.load is not None:
        from tendoscope.estimation.load import parse_load_spec

        load_points = [parse_load_spec(args.load, robot_length)]
    if args.load_noise is not None:
        if args.load is None:
            raise InputError("load-noise", args.load_noise, "--load-noise only with --load")
        (load_noise,) = parse_floats("load-noise", args.load_noise, n=1, unit="N/sqrt(s)")
        if not load_noise > 0:
            raise InputError("load-noise", load_noise, "a random-walk intensity > 0 [N/sqrt(s)]")
    return {"Q": _weights("Q", given(args.Q, "10")), "R": _weights("R", given(args.R, "0.1"), "m"),
            "alpha": alpha, "x0": args.x0,
            "substeps": parse_int("substeps", given(args.substeps, "1"), 1, MAX_SUBSTEPS),
            "estimator": args.estimator, "load_points": load_points, "load_noise": load_noise,
            "filter_options": fopts, **_sensor_option(args)}


def _sensor_option(args) -> dict:
    """``{"sensors": names}`` for anything beyond the tendon readings (so the tendons-only
    observer's options, and its JSON record, stay as before)."""
    from tendoscope.estimation.sensors import is_tendons_only, parse_sensors

    names = parse_sensors(getattr(args, "sensors", None) or "tendons")
    return {} if is_tendons_only(names) else {"sensors": names}


def estimation_model(args, robot, basis, recorded_gravity=None):
    """The observer's model: ``--gravity``, else the recording's ``# gravity:``, else the
    prototype set-up's gravity; ``--n-gauss``."""
    from tendoscope.cli.common import parse_floats, parse_int
    from tendoscope.limits import MAX_N_GAUSS
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups.prototype import PROTOTYPE_GRAVITY

    if args.gravity is not None:
        g = tuple(parse_floats("gravity", args.gravity, n=3, unit="m/s^2"))
    else:
        g = recorded_gravity or PROTOTYPE_GRAVITY
    n_gauss = None if args.n_gauss is None else parse_int("n_gauss", args.n_gauss, 1, MAX_N_GAUSS)
    from tendoscope.simulation.basis_fit import resolve_basis

    return GVSModel(robot, resolve_basis(basis, robot, g), Loads(gravity=g), n_gauss=n_gauss)


def _weights(field, text, unit=""):
    from tendoscope.cli.common import parse_floats

    vals = parse_floats(field, text, unit=unit)
    if any(v <= 0 for v in vals):
        raise InputError(field, text, "weights > 0")
    return vals[0] if len(vals) == 1 else vals


def _basis(field, text):
    """A strain basis spec; errors name ``field`` (the option)."""
    from tendoscope.cli.common import basis_from_text

    return basis_from_text(field, text)


def _estimate_robot(args):
    """``(robot source, note)``: the ``--robot`` given, else the identified example robot for
    ``example`` and the prototype preset otherwise."""
    from tendoscope.experiment.synthetic import example_path

    if args.robot is not None:
        return args.robot, None
    if args.run == EXAMPLE:
        p = example_path("identified")
        return p, (f"robot: identified from the shipped identification data ({p}; "
                   "--robot prototype for the true parameters)")
    return "prototype", None


def run_estimate(args) -> int:
    import warnings

    from tendoscope.cli.common import check_outputs, print_json
    from tendoscope.experiment.evaluation import estimate_recording, format_report, write_estimates
    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import resolve_robot

    robot_src, note = _estimate_robot(args)
    path = example_path("recording") if args.run == EXAMPLE else args.run
    # before the long run, not after it; never over an input file
    check_outputs(args, ("out", "plot"), {"RUN": path, "robot": robot_src})
    robot = resolve_robot(robot_src)
    if args.basis is None:
        from tendoscope.setups.bases import default_observer_basis

        args.basis = default_observer_basis(robot)
    basis = _basis("basis", args.basis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)  # reported in the output instead
        if os.path.splitext(path)[1].lower() in (".mcap", ".h5", ".hdf5"):
            from tendoscope.experiment.bags import read_any  # tendoscope's own layout

            rec = read_any(path, n_tendons=robot.n_tendons, robot_length=robot.rod.L)
        else:
            rec = load_recording(path, robot.n_tendons, robot_length=robot.rod.L)
    model = estimation_model(args, robot, basis, rec.gravity)
    opts = observer_options(args, model.L)
    bar = _progress(args, f"estimate {os.path.basename(path)}")
    try:
        report = estimate_recording(rec, model, progress=bar, **opts)
    finally:
        if bar:
            bar.close()
    # the results first, then the files (a failed write does not lose them)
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
        write_estimates(args.out, report)
        if not args.json:
            print(f"estimates written to {args.out}")
    if args.plot:
        from tendoscope.plots.experiment import plot_report

        plot_report(report, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    return _estimate_exit(report)


def _estimate_exit(report) -> int:
    """0, or :data:`~tendoscope.cli.common.EXIT_NONFINITE` with a message when the
    observer diverged (non-finite propagation) at any sample."""
    import numpy as np

    from tendoscope.cli.common import nonfinite_exit
    from tendoscope.estimation.base import STATUS_DIVERGED

    bad = (report.status == STATUS_DIVERGED) | ~np.all(np.isfinite(report.tip), axis=1)
    if not np.any(bad):
        return 0
    k = int(np.argmax(bad))
    name = report.options.get("estimator", "sdre")
    first = next((m for _, m in report.messages if "diverged" in m), None)
    why = f": {first}" if first else ""
    return nonfinite_exit("estimate", f"{name} diverged at {int(bad.sum())} of {len(bad)} samples "
                          f"(first at t = {report.t[k]:.6g} s){why}")


# --------------------------------------------------------------------------- identify

_ID_DESC = """\
Identify the model parameters from simple experiments (paper Section V.B), with
scipy.optimize.least_squares on marker positions: (a) E and rho from static tests with
weights hung at the tip (--weights), (b) the disk friction mu from static tests at several
tensions (--tensions; uses the E, rho of (a)), (c) the damping eta from the free response
after a tip load is released (--free; simulated with the model). Reports the fitted values
with 1-sigma uncertainties (cov = s^2 (J^T J)^-1) and the residuals. File formats:
tendoscope.experiment.identify. RUN = 'example' uses the shipped example files (and shows the true
values they were generated with).
"""


def register_identify(subparsers) -> argparse.ArgumentParser:
    from tendoscope.setups.prototype import IDENTIFY_BASIS, IDENTIFY_DYNAMIC_BASIS

    p = subparsers.add_parser("identify", help="identify E, rho, mu, eta from static and free-response tests",
                              description=_ID_DESC, epilog=_UNITS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", nargs="?", help="'example' for the shipped data (optional)")
    p.add_argument("--weights", metavar="FILE", help="static tip-weight tests (.csv) -> E, rho")
    p.add_argument("--tensions", metavar="FILE", help="static tension tests (.csv) -> mu")
    p.add_argument("--free", metavar="FILE", help="free response (.csv) -> eta")
    p.add_argument("--robot", default="prototype", metavar="NAME|FILE",
                   help="robot geometry (preset or .toml; default: prototype)")
    p.add_argument("--basis", default=IDENTIFY_BASIS, metavar="SPEC",
                   help=f"model basis of the static fits (default: {IDENTIFY_BASIS})")
    p.add_argument("--dynamic-basis", default=IDENTIFY_DYNAMIC_BASIS, metavar="SPEC",
                   help=f"model basis of the free-response fit (default: {IDENTIFY_DYNAMIC_BASIS})")
    p.add_argument("--initial", metavar="K=V,...",
                   help="starting values, e.g. E=1e6,rho=1000,mu=0.05,eta=1000 (these are the defaults)")
    p.add_argument("--out", metavar="FILE", help="write the fitted robot as a .toml robot file")
    add_force_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object with every fit")
    _add_progress(p)
    return p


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

    from tendoscope.cli.common import check_outputs, print_json
    from tendoscope.experiment.identify import identify, load_identification
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import resolve_robot, save_robot

    # before the fits, not after them; never over an input file
    check_outputs(args, ("out",), {"robot": args.robot, "weights": args.weights,
                                   "tensions": args.tensions, "free": args.free})
    robot = resolve_robot(args.robot)
    basis = _basis("basis", args.basis)
    dynamic_basis = _basis("dynamic-basis", args.dynamic_basis)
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
    bar = _progress(args, "identify")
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
    _add_progress(g)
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
    bar = _progress(args, "generate")
    try:
        paths = generate_example(args.out_dir, seed=seed, duration=duration, progress=bar,
                                 plant=args.plant)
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
