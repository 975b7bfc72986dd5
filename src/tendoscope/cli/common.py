"""Shared pieces of the command line: the :class:`Command` record, the parser class, option
parsers (numbers, tensions, the model options, the observer options of ``estimate``,
``live`` and ``view``), the progress bar, the units epilog and JSON output. No physics
here; every cli module takes its shared helpers from here (none imports a private name of
another)."""

from __future__ import annotations

import argparse
import json
import math
import re
from collections.abc import Callable
from typing import NamedTuple

from tendoscope import limits
from tendoscope.errors import InputError, check_finite

PROG = "tendoscope"
SHAPE_STATIONS = 41
"""Number of centre-line stations (uniform in arc length, base to tip) in ``statics`` output."""

FRAMES_HELP = """\
units and frames:
  SI units: m, N, Pa, kg/m^3, s; tensions in N; gravity in m/s^2.
  The rod's base is clamped at the spatial origin; its rest axis is the spatial +x axis.
  X is the arc length of the undeformed centre line [m], 0 <= X <= L.
  Positions are in the spatial frame. Tendon holes (y, z) are in the local cross-section
  frame (x = rod tangent at rest); a radial tendon at angle a sits at r(X)[0, cos a, sin a]
  (paper-3tendon: tendon1 at 90 deg = +z, tendon2 at 210 deg, tendon3 at 330 deg).
  Actuator forces: u_a = -T, T >= 0 is the tendon tension (pulling).
  Generalised coordinates q: rad for bending/torsion modes (kappa L for constant
  curvature), dimensionless strain for elongation/shear modes.
  Tendon length change: deformed minus rest path length [m] (negative = reeled in).
  Values starting with '-' are fine: --gravity -9.81,0,0.
"""


class Command(NamedTuple):
    """One subcommand: ``register(subparsers) -> parser`` and ``run(args) -> exit code``."""

    name: str
    register: Callable[[argparse._SubParsersAction], argparse.ArgumentParser]
    run: Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """ArgumentParser that takes ``-9.81,0,0`` or ``-1e-3`` as a value, not an option."""

    def __init__(self, *a, **kw):
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*a, **kw)
        self._negative_number_matcher = re.compile(r"^-(\.?\d|inf|nan)[^\s]*$", re.IGNORECASE)

    def error(self, message: str):
        """A usage mistake: one line ``<prog>: error: ...`` on stderr, exit 2 (no usage dump)."""
        from tendoscope.limits import escape_control

        self.exit(2, f"{self.prog}: error: {escape_control(message)} (see '{self.prog} --help')\n")



# --------------------------------------------------------------------------- helpers


def parse_delay(field: str, text: str) -> float | str:
    """A stream delay [s] of ``convert crl`` / ``identify --crl`` (``--mocap-delay``,
    ``--tension-delay``): ``"auto"`` or a finite number of magnitude at most three times
    :data:`~tendoscope.setups.crl.CRL_MAX_LAG`, checked here so that a bad value fails before
    any file is read, naming the option."""
    from tendoscope.setups.crl import CRL_MAX_LAG

    if text.strip().lower() == "auto":
        return "auto"
    (v,) = parse_floats(field, text, n=1, unit="s")
    if abs(v) > 3 * CRL_MAX_LAG:
        raise InputError(field, v, f"'auto' or a delay of magnitude <= {3 * CRL_MAX_LAG:g} s")
    return v


def parse_floats(field: str, text: str, n: int | None = None, unit: str | tuple[str, ...] = "",
                 names: tuple[str, ...] | None = None, nonneg: bool = False) -> list[float]:
    """Comma-separated finite numbers (``>= 0`` with ``nonneg``); ``n`` fixes the count.

    Element ``i`` is named ``field[i]``, or ``field.names[i]`` if ``names`` is given, in
    errors; ``unit`` is one unit for all or one per element.
    """
    items = [s.strip() for s in str(text).split(",")]
    units = (unit,) * len(items) if isinstance(unit, str) else tuple(unit)
    if n is not None and len(items) != n:
        what = f" {','.join(names)}" if names else ""
        shown = unit if isinstance(unit, str) else ", ".join(unit)
        raise InputError(field, text, f"{n} comma-separated numbers{what}"
                         + (f" [{shown}]" if shown else ""))
    out = []
    for i, s in enumerate(items):
        f = f"{field}.{names[i]}" if names else f"{field}[{i}]"
        out.append(check_finite(f, s if s else "(empty)", nonneg=nonneg, unit=units[i]))
    return out


def check_output_path(field: str, path: str | None) -> None:
    """Raise :class:`InputError` unless ``path`` (if given) can be written as a file: a new
    path in an existing, writable directory or a regular file (a symlink's target; a
    read-only file only with ``--force``); never a directory, device or FIFO (see
    :mod:`tendoscope.fileio`). Call it before a long run, not after it."""
    if path is None:
        return
    from tendoscope.fileio import check_output_file

    check_output_file(path, field)


def check_outputs(args, fields: tuple[str, ...] = ("out", "plot"), inputs: dict | None = None) -> None:
    """:func:`check_output_path` for each output option of ``args`` named in ``fields``, and
    no two of them (or an output and an input file of ``inputs``, ``{field: path}``) the
    same file."""
    from tendoscope.fileio import check_distinct_outputs

    paths = {f: getattr(args, f, None) for f in fields}
    for f, p in paths.items():
        check_output_path(f, p)
    check_distinct_outputs(paths, inputs)


FORCE_HELP = "replace an existing read-only output file (default: refuse it)"


def add_force_argument(p: argparse.ArgumentParser) -> None:
    """``--force``: output files may replace read-only files (:func:`tendoscope.fileio.forcing`)."""
    p.add_argument("--force", action="store_true", help=FORCE_HELP)


def parse_int(field: str, text: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer option value (ASCII digits; ``minimum <= value <= maximum`` if given)."""
    from tendoscope.parsing import parse_int as strict_int

    try:
        v = strict_int(str(text))
    except ValueError:
        raise InputError(field, text, "an integer (ASCII digits)") from None
    if minimum is not None and v < minimum:
        raise InputError(field, v, f"an integer >= {minimum}")
    if maximum is not None and v > maximum:
        raise InputError(field, v, f"an integer <= {maximum} (tendoscope.limits)")
    return v


def tendon_label(robot, k: int) -> str:
    """The display name of tendon ``k`` (its name, or ``tendon[k]``)."""
    return robot.tendons[k].name or f"tendon[{k}]"


def parse_tensions(text: str | None, robot):
    """``--tension T1,T2,...`` [N] (T >= 0, one per tendon; ``None`` -> zeros) ->
    ``(T, u_a)`` as numpy arrays with ``u_a = -T``."""
    import numpy as np

    n = robot.n_tendons
    if text is None:
        T = np.zeros(n)
    else:
        if n == 0:
            raise InputError("tension", text, f"no tensions (robot {robot.name!r} has no tendons)")
        if len(str(text).split(",")) != n:
            labels = ", ".join(tendon_label(robot, k) for k in range(n))
            raise InputError("tension", text, f"{n} comma-separated tensions T >= 0 [N], one per "
                             f"tendon of {robot.name} ({labels})")
        T = np.array(parse_floats("tension", text, unit="N", nonneg=True))
        for k, v in enumerate(T):
            limits.check(f"tension[{k}]", v, "force")
    return T, -T


def add_model_arguments(p: argparse.ArgumentParser, loads: bool = True) -> None:
    """``--robot --basis [--gravity --point-force] --n-gauss`` (see :func:`model_from_args`)."""
    from tendoscope.setups import DATA_ROBOTS, PRESETS

    p.add_argument("--robot", required=True, metavar="NAME|FILE",
                   help="a preset (" + ", ".join(sorted(PRESETS)) + "), a shipped robot ("
                        + ", ".join(sorted(DATA_ROBOTS)) + ") or a robot .toml file")
    p.add_argument("--basis", required=True, metavar="SPEC",
                   help="strain basis, e.g. 'ky=2' or 'ky=4,ex=4': mode=degree for modes tx "
                        "(torsion), ky, kz (bending), ex (elongation), sy, sz (shear); "
                        "optional prefixes 'chebyshev:' or 'monomial:' (default Legendre), "
                        "'compliance:' (modes weighted by the section-compliance profile), "
                        "'sections=N:' or 'sections=disks:' (one polynomial per section), e.g. "
                        "'compliance:ky=1,ex=0'; or a basis .json file from 'tendoscope basis fit'; "
                        "or 'pod:dof=N[,T=TMAX]', N modes fitted at start-up to the robot's statics "
                        "over 0..TMAX N of tension (default 7), about 1 s")
    if loads:
        p.add_argument("--gravity", metavar="GX,GY,GZ",
                       help="gravity vector [m/s^2] in the spatial frame, e.g. 0,0,-9.81 "
                            "(default: no gravity)")
        p.add_argument("--point-force", action="append", default=[], metavar="X,FX,FY,FZ",
                       help="point force at arc length X [m], force [N] in the spatial frame; "
                            "repeatable")
    p.add_argument("--n-gauss", metavar="N",
                   help="Gauss points per basis section (default max(8, max degree + 6), doubled "
                        "for compliance bases)")


def loads_from_args(args):
    """A :class:`~tendoscope.model.gvs.Loads` from ``--gravity`` and ``--point-force``."""
    from tendoscope.model.gvs import Loads, PointLoad

    g = (0.0, 0.0, 0.0)
    if getattr(args, "gravity", None) is not None:
        g = tuple(parse_floats("gravity", args.gravity, n=3, unit="m/s^2"))
    points = []
    for j, text in enumerate(getattr(args, "point_force", None) or []):
        X, fx, fy, fz = parse_floats(f"point_force[{j}]", text, n=4, unit=("m", "N", "N", "N"),
                                     names=("X", "fx", "fy", "fz"))
        points.append(PointLoad(X, (fx, fy, fz), frame="spatial"))
    return Loads(gravity=g, points=tuple(points))


def basis_from_text(field: str, text: str):
    """The strain basis named by ``text`` (a spec, a fitted basis file, or a run-time POD spec
    ``pod:dof=N[,T=TMAX]``, returned unfitted as a
    :class:`~tendoscope.simulation.basis_fit.PodSpec`); errors name ``field`` (the option).
    (:func:`tendoscope.estimation.setup.parse_basis`.)"""
    from tendoscope.estimation.setup import parse_basis

    return parse_basis(text, field)


def model_from_args(args):
    """The :class:`~tendoscope.model.gvs.GVSModel` described by :func:`add_model_arguments`."""
    from tendoscope.model.gvs import GVSModel
    from tendoscope.setups import resolve_robot
    from tendoscope.simulation.basis_fit import resolve_basis

    robot = resolve_robot(args.robot)
    basis = basis_from_text("basis", args.basis)
    n_gauss = None if args.n_gauss is None else parse_int("n_gauss", args.n_gauss, 1, limits.MAX_N_GAUSS)
    loads = loads_from_args(args)
    return GVSModel(robot, resolve_basis(basis, robot, loads.gravity), loads=loads, n_gauss=n_gauss)


EXIT_NONFINITE = 3
"""Exit code when a computed result contains NaN or inf (never 0)."""


def nonfinite_exit(what: str, why: str) -> int:
    """Print the one-line error for a non-finite result ``what`` (``why``: the likely
    cause or what to try) and return :data:`EXIT_NONFINITE`."""
    import sys

    print(f"{PROG}: error: {what}: got a non-finite result (NaN or inf), expected finite numbers; {why}",
          file=sys.stderr)
    return EXIT_NONFINITE


def _jsonable(x):
    """Lists of floats with non-finite values as ``null`` (strict JSON)."""
    import numpy as np

    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


def print_json(obj) -> None:
    """Print ``obj`` as one strict-JSON object on stdout (NaN/inf -> null)."""
    print(json.dumps(_jsonable(obj), allow_nan=False))




# --------------------------------------------------------------------------- progress


def progress_bar(args, label):
    """The shared :class:`~tendoscope.progress.ProgressBar` (stderr; drawn when stderr is a
    terminal, or always with ``--progress``; never with ``--no-progress``), or ``None``."""
    from tendoscope.progress import ProgressBar

    want = getattr(args, "progress", None)
    bar = ProgressBar(label, enabled=want is not False, force=bool(want))
    return bar if bar.enabled else None


def add_progress_arguments(p) -> None:
    """``--progress`` / ``--no-progress`` (read by :func:`progress_bar`)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="show a progress bar on stderr (default: only when stderr is a terminal)")
    g.add_argument("--no-progress", dest="progress", action="store_false",
                   help="never show a progress bar")


# --------------------------------------------------------------------------- observers

EXAMPLE = "example"
"""The RUN name of the shipped example recording."""

EXPERIMENT_UNITS = """\
units and frames:
  SI units: m, N, s. Base clamped at the origin, rest axis +x; positions in the base frame.
  Actuator forces u = -T (negative = pulling); tendon length change y [m], negative when
  reeled in. Tip errors are Euclidean distances [m] (shown in mm).
  Prototype set-up: gravity (0, 0, -9.81) m/s^2 (rod horizontal, tendon 1 on top at +z).
"""
"""The units epilog of ``estimate``, ``identify``, ``live`` and ``view``."""


def estimate_robot_source(args):
    """``(robot source, note)``: ``--robot`` if given, else the identified example robot for
    RUN ``example`` and the prototype preset otherwise."""
    from tendoscope.experiment.synthetic import example_path

    if args.robot is not None:
        return args.robot, None
    if getattr(args, "run", None) == EXAMPLE:
        p = example_path("identified")
        return p, (f"robot: identified from the shipped identification data ({p}; "
                   "--robot prototype for the true parameters)")
    return "prototype", None


def add_observer_arguments(p, basis_help: str | None = None) -> None:
    """The observer options shared by ``estimate``, ``live`` and ``view``: ``--basis``,
    ``--gravity``, ``--n-gauss`` and the estimator's (see :func:`observer_settings`)."""
    from tendoscope.model.measurement import TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M
    from tendoscope.setups import observers as d

    p.add_argument("--basis", default=None, metavar="SPEC|FILE", help=basis_help or (
        f"observer strain basis or fitted basis file (default: {d.DEFAULT_OBSERVER_BASIS_ONE} for one "
        f"tendon, {d.DEFAULT_OBSERVER_BASIS_MULTI} for more, chosen in docs/bases.md)"))
    p.add_argument("--gravity", metavar="GX,GY,GZ",
                   help="gravity [m/s^2], base frame (default: the recording's or stream's '# gravity:' "
                        "comment, else {})".format(",".join(f"{g:g}" for g in d.DEFAULT_GRAVITY)))
    p.add_argument("--n-gauss", metavar="N", help="Gauss points of the observer model")
    p.add_argument("--estimator", default=d.DEFAULT_ESTIMATOR, metavar="NAME",
                   help=f"estimator of tendoscope.estimation.registry: sdre (default {d.DEFAULT_ESTIMATOR}, the "
                        "paper's SDRE observer), ekf or ukf (extended / unscented Kalman filter with physical "
                        "noises, see docs/estimators.md)")
    p.add_argument("--load", metavar="tip|X=ARC",
                   help="also estimate an unknown point force [N, spatial frame] at the tip or at arc "
                        "length X [m]; components that the tendons cannot see are held at zero "
                        "(status 'unobservable'); output columns load_x, load_y, load_z")
    p.add_argument("--load-noise", metavar="N",
                   help="random-walk intensity of the load [N/sqrt(s)] (default: 10 for sdre, whose "
                        "weights are not covariances; 0.1 for ekf/ukf; where the tendons do not "
                        "outnumber the estimated components, e.g. one tendon, 3 and 0.003: a prior "
                        "against reading the model's own error as load, docs/estimators.md)")
    p.add_argument("--offset-drift", metavar="N",
                   help="also estimate a drift of each load cell's offset, a random walk of this "
                        "intensity [N/sqrt(s)] (for sdre a weight, e.g. 1; for ekf/ukf a physical "
                        "intensity, e.g. 0.02; not with --load; default off); estimate writes columns "
                        "offset1.. [N] (robot file's load_offset plus the drift)")
    p.add_argument("--Q", default=None, metavar="Q",
                   help="sdre state weight: a scalar (Q I) or a comma-separated diagonal of 2n values "
                        f"(default {d.SDRE_Q:g}, the paper's)")
    p.add_argument("--R", default=None, metavar="R",
                   help=f"sdre output weight: scalar or diagonal of n_tendons values (default {d.SDRE_R:g})")
    p.add_argument("--alpha", default=None, metavar="A",
                   help=f"sdre decay-rate shift [1/s] (default {d.SDRE_ALPHA:g})")
    p.add_argument("--substeps", default=None, metavar="N",
                   help=f"sdre frozen-coefficient parts per sample interval (default {d.SDRE_SUBSTEPS})")
    p.add_argument("--measurement-noise", metavar="M",
                   help="ekf/ukf: standard deviation of each tendon length reading [m], scalar or one "
                        f"per tendon (default: the declared --tendon-std / '# tendon_std:', else "
                        f"{math.hypot(TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M):.3g}, the "
                        f"{TENDON_LENGTH_STD_M:g} sensor with the model's {TENDON_MODEL_ERROR_M:g} "
                        "tendon-length error in quadrature)")
    p.add_argument("--process-noise", metavar="S",
                   help="ekf/ukf: process-noise intensities of [q, qdot(, load)] [unit/sqrt(s)], a "
                        "scalar or one per state (default 1e-3 on q, 3 on qdot (0.3 with --load))")
    p.add_argument("--slack-tension", metavar="T", default=None,
                   help="slack threshold [N]: a tendon at or below this tension drops its length "
                        "reading from that sample's correction where the reading agrees with slack "
                        "(let out at least the estimate's path; one-sided) (sdre, ekf, ukf); 'auto' = 0.05 N "
                        "(tendoscope.setups.SLACK_TENSION); default off")
    p.add_argument("--sensors", default=",".join(d.DEFAULT_SENSORS), metavar="LIST",
                   help="readings the observer fuses, comma-separated: tendons (default), base-wrench "
                        "(a base force/torque sensor, columns Fb_x..Mb_z; offset from the first "
                        "samples at rest), imu (a tip IMU, columns imu_gx..imu_wz); docs/fusion.md")
    p.add_argument("--tendon-std", metavar="M",
                   help="noise of the tendon length readings against the model [m], one value or one per "
                        "tendon, > 0: overrides the recording's '# tendon_std:' (convert crl writes 2.5e-3); "
                        "sets the ekf/ukf covariance of those readings (unless --measurement-noise) and the "
                        "reference the sdre weights other sensors against (the sdre with the tendons alone "
                        "keeps the paper's weights: no effect there; default: the recording's, else "
                        f"{TENDON_LENGTH_STD_M:g}, encoder quantisation, to which the ekf/ukf add the model's "
                        f"{TENDON_MODEL_ERROR_M:g} error)")
    p.add_argument("--wrench-inertia", action="store_true", default=None,
                   help="with --sensors ...base-wrench: predict the base wrench [N, N m, base frame] with "
                        "the inertial terms (the rod's momentum rates from the forward dynamics at the "
                        "estimate) instead of quasi-statically (default off: better on slow motions and "
                        "the CRL runs, docs/fusion.md)")
    p.add_argument("--x0", default=d.DEFAULT_X0, choices=("straight", "statics"),
                   help="initial estimate: straight at rest (default, as the paper) or the model's "
                        "equilibrium under the first force sample")


def observer_settings(args, robot, basis=None):
    """The :class:`~tendoscope.estimation.setup.ObserverSettings` of
    :func:`add_observer_arguments`' options for ``robot`` (``--load tip`` is its length);
    ``basis``: a basis spec to use when ``--basis`` is not given (default by tendon count).
    The SDRE's weights with ``--estimator ekf|ukf``, or the filters' noises with another
    estimator, are errors (not silently ignored)."""
    from tendoscope.estimation.registry import FILTERS
    from tendoscope.estimation.setup import ObserverSettings
    from tendoscope.setups.observers import observer_basis

    sdre_only = {"Q": args.Q, "R": args.R, "alpha": args.alpha, "substeps": args.substeps}
    filter_only = {"measurement-noise": args.measurement_noise, "process-noise": args.process_noise}
    for k, v in (sdre_only if args.estimator in FILTERS else filter_only).items():
        if v is not None:
            raise InputError(k, v, f"no --{k} with --estimator {args.estimator} (see --help)")
    from tendoscope.estimation.sensors import parse_sensors
    from tendoscope.setups.observers import DEFAULT_SENSORS

    kw = {"estimator": args.estimator, "x0": args.x0,
          "sensors": parse_sensors(getattr(args, "sensors", None) or ",".join(DEFAULT_SENSORS)),
          "basis": basis_from_text("basis", args.basis or basis or observer_basis(robot, args.estimator))}
    if args.n_gauss is not None:
        kw["n_gauss"] = parse_int("n_gauss", args.n_gauss, 1, limits.MAX_N_GAUSS)
    kw.update(sensor_noise_settings(args, kw["sensors"], robot.n_tendons))
    if args.Q is not None:
        kw["Q"] = _weights("Q", args.Q)
    if args.R is not None:
        kw["R"] = _weights("R", args.R, "m")
    if args.alpha is not None:
        (kw["alpha"],) = parse_floats("alpha", args.alpha, n=1, unit="1/s", nonneg=True)
    if args.substeps is not None:
        kw["substeps"] = parse_int("substeps", args.substeps, 1, limits.MAX_SUBSTEPS)
    if args.measurement_noise is not None:
        kw["measurement_noise"] = _weights("measurement-noise", args.measurement_noise, "m")
    if args.process_noise is not None:
        kw["process_noise"] = _weights("process-noise", args.process_noise)
    slack = getattr(args, "slack_tension", None)
    if slack is not None:
        from tendoscope.setups import SLACK_TENSION

        kw["slack_tension"] = SLACK_TENSION if slack == "auto" else parse_floats(
            "slack-tension", slack, n=1, unit="N", nonneg=True)[0]
    if args.load is not None:
        from tendoscope.estimation.load import parse_load_spec

        kw["load_points"] = (parse_load_spec(args.load, robot.rod.L),)
    if args.load_noise is not None:
        if args.load is None:
            raise InputError("load-noise", args.load_noise, "--load-noise only with --load")
        (load_noise,) = parse_floats("load-noise", args.load_noise, n=1, unit="N/sqrt(s)")
        if not load_noise > 0:
            raise InputError("load-noise", load_noise, "a random-walk intensity > 0 [N/sqrt(s)]")
        kw["load_noise"] = load_noise
    if getattr(args, "offset_drift", None) is not None:
        (drift,) = parse_floats("offset-drift", args.offset_drift, n=1, unit="N/sqrt(s)")
        if not drift > 0:
            raise InputError("offset-drift", drift, "a random-walk intensity > 0 [N/sqrt(s)]")
        kw["offset_drift"] = drift
    return ObserverSettings(**kw)


def sensor_noise_settings(args, sensors, n_tendons=None) -> dict:
    """``tendon_std`` and ``wrench_inertia`` of ``--tendon-std`` and ``--wrench-inertia``
    (absent where not given), checked against the sensor set ``sensors`` and the tendon
    count ``n_tendons`` (if given): one-line InputErrors naming the option."""
    kw = {}
    if getattr(args, "tendon_std", None) is not None:
        v = parse_floats("tendon-std", args.tendon_std, unit="m")
        counts = (1,) if n_tendons is None else (1, n_tendons)
        if any(not x > 0 for x in v) or len(v) not in counts:
            raise InputError("tendon-std", args.tendon_std, "noises > 0 [m], one value"
                             + ("" if n_tendons in (None, 1) else f" or {n_tendons} (one per tendon)"))
        kw["tendon_std"] = v[0] if len(v) == 1 else tuple(v)
    if getattr(args, "wrench_inertia", None):
        if "base-wrench" not in sensors:
            raise InputError("wrench-inertia", "on", "--sensors with base-wrench (the inertial terms of the "
                             f"base-wrench prediction), not {','.join(sensors)}")
        kw["wrench_inertia"] = True
    return kw


def observer_gravity(args, recorded=None):
    """``--gravity`` [m/s^2], else the recording's ``recorded`` gravity, else ``None`` (the
    default of :data:`tendoscope.setups.observers.DEFAULT_GRAVITY`)."""
    if args.gravity is not None:
        return tuple(parse_floats("gravity", args.gravity, n=3, unit="m/s^2"))
    return recorded or None


def _weights(field, text, unit=""):
    vals = parse_floats(field, text, unit=unit)
    if any(v <= 0 for v in vals):
        raise InputError(field, text, "weights > 0")
    return vals[0] if len(vals) == 1 else vals
