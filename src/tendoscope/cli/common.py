"""Shared pieces of the command line: the :class:`Command` record, the parser class, option
parsers (numbers, tensions, the model options) and JSON output. No physics here."""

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
                        "over 0..TMAX N of tension (default 7), about 5 s")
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
    :class:`~tendoscope.simulation.basis_fit.PodSpec`); errors name ``field`` (the option)."""
    from tendoscope.model.basis import StrainBasis
    from tendoscope.simulation.basis_fit import is_pod_spec, parse_pod_spec

    try:
        return parse_pod_spec(text) if is_pod_spec(text) else StrainBasis.parse(text)
    except InputError as e:
        sub = e.field[len("basis"):] if e.field.startswith("basis") else f".{e.field}"
        raise InputError(field + sub, e.value, e.expected) from None


def model_from_args(args):
    """The :class:`~tendoscope.model.gvs.GVSModel` described by :func:`add_model_arguments`."""
    from tendoscope.model.gvs import GVSModel
    from tendoscope.model.robotfile import resolve_robot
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


