"""The ``tendoscope`` command line: a thin layer over the library (no physics here).

Usage: ``tendoscope statics ...``, ``tendoscope robot show|export ...``; ``python -m
tendoscope`` is the same. Run ``tendoscope <command> --help`` for units and frames.

Exit codes: 0 success; 2 for every user mistake (one line ``tendoscope: error: <field>:
got <value>, expected <...>`` on stderr, never a traceback) and for a numerical solve
that did not converge.

Adding a subcommand
-------------------
Each subcommand is a :class:`Command` ``(name, register, run)`` in :data:`COMMANDS`:

- ``register(subparsers) -> argparse.ArgumentParser`` adds the subcommand's parser with
  ``subparsers.add_parser(name, help=..., description=...)``, its arguments, and returns it;
- ``run(args: argparse.Namespace) -> int`` does the work and returns the exit code.

Put both in your own module (e.g. ``tendoscope/simulate_cli.py``), keep physics in the
library, and add one line to :data:`COMMANDS` below, e.g.
``Command("simulate", simulate_cli.register, simulate_cli.run)`` (importing your module
at the top of this file is fine if it imports numpy/numba lazily, inside ``run``, so that
``tendoscope --help`` stays fast). :func:`main` catches
:class:`~tendoscope.errors.TendoscopeError` (including ``InputError``) raised by ``run``
and prints it as the one-line error above, so ``run`` should simply raise
``InputError(field, value, expected)`` for bad input.

Shared helpers for commands: :func:`add_model_arguments` / :func:`model_from_args`
(``--robot --basis --gravity --point-force --n-gauss`` -> ``GVSModel``),
:func:`parse_tensions` (``--tension`` -> ``u_a = -T``), :func:`parse_floats`,
:func:`parse_int`, :func:`print_json`, and :data:`FRAMES_HELP` (text for ``--help``).
Values starting with ``-`` (``--gravity -9.81,0,0``) are accepted as option values.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from typing import NamedTuple

from . import __version__
from .errors import InputError, TendoscopeError, check_finite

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
    """Raise :class:`InputError` unless ``path`` (if given) can be created as a file in an
    existing, writable directory. Call it before a long run, not after it."""
    import os

    if path is None:
        return
    from .recording import check_output_file

    check_output_file(path, field)
    if not os.access(os.path.dirname(os.path.abspath(path)), os.W_OK):
        raise InputError(field, path, "a file path in a writable directory")


def parse_int(field: str, text: str, minimum: int | None = None) -> int:
    """An integer option value (``>= minimum`` if given)."""
    try:
        v = int(str(text).strip())
    except ValueError:
        raise InputError(field, text, "an integer") from None
    if minimum is not None and v < minimum:
        raise InputError(field, v, f"an integer >= {minimum}")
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
    return T, -T


def add_model_arguments(p: argparse.ArgumentParser, loads: bool = True) -> None:
    """``--robot --basis [--gravity --point-force] --n-gauss`` (see :func:`model_from_args`)."""
    from .robot import PRESETS

    p.add_argument("--robot", required=True, metavar="NAME|FILE",
                   help="a preset (" + ", ".join(sorted(PRESETS)) + ") or a robot .toml file")
    p.add_argument("--basis", required=True, metavar="SPEC",
                   help="strain basis, e.g. 'ky=2' or 'ky=4,ex=4': mode=degree for modes tx "
                        "(torsion), ky, kz (bending), ex (elongation), sy, sz (shear); "
                        "optional family prefix 'chebyshev:' or 'monomial:' (default Legendre)")
    if loads:
        p.add_argument("--gravity", metavar="GX,GY,GZ",
                       help="gravity vector [m/s^2] in the spatial frame, e.g. 0,0,-9.81 "
                            "(default: no gravity)")
        p.add_argument("--point-force", action="append", default=[], metavar="X,FX,FY,FZ",
                       help="point force at arc length X [m], force [N] in the spatial frame; "
                            "repeatable")
    p.add_argument("--n-gauss", metavar="N",
                   help="Gauss points on the rod (default max(8, max degree + 6))")


def loads_from_args(args):
    """A :class:`~tendoscope.model.Loads` from ``--gravity`` and ``--point-force``."""
    from .model import Loads, PointLoad

    g = (0.0, 0.0, 0.0)
    if getattr(args, "gravity", None) is not None:
        g = tuple(parse_floats("gravity", args.gravity, n=3, unit="m/s^2"))
    points = []
    for j, text in enumerate(getattr(args, "point_force", None) or []):
        X, fx, fy, fz = parse_floats(f"point_force[{j}]", text, n=4, unit=("m", "N", "N", "N"),
                                     names=("X", "fx", "fy", "fz"))
        points.append(PointLoad(X, (fx, fy, fz), frame="spatial"))
    return Loads(gravity=g, points=tuple(points))


def model_from_args(args):
    """The :class:`~tendoscope.model.GVSModel` described by :func:`add_model_arguments`."""
    from .basis import StrainBasis
    from .model import GVSModel
    from .robotfile import resolve_robot

    robot = resolve_robot(args.robot)
    basis = StrainBasis.parse(args.basis)
    n_gauss = None if args.n_gauss is None else parse_int("n_gauss", args.n_gauss, minimum=1)
    return GVSModel(robot, basis, loads=loads_from_args(args), n_gauss=n_gauss)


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


# --------------------------------------------------------------------------- statics

_STATICS_DESC = """\
Static equilibrium K q = Ba(q) u_a + Be(q) u_e of the GVS Cosserat model under tendon
tensions, gravity and point forces (Newton with load continuation), then the tip
position, the tendon length changes and the centre line.
"""


def register_statics(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("statics", help="static equilibrium under tensions and loads",
                              description=_STATICS_DESC, epilog=FRAMES_HELP)
    add_model_arguments(p)
    p.add_argument("--tension", metavar="T1,T2,...",
                   help="tendon tensions T >= 0 [N], one per tendon in the robot's order "
                        "(default: all zero); actuator forces u_a = -T")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: q, tip_position [m], tendon_length_change [m], "
                        f"shape ({SHAPE_STATIONS} rows [X, x, y, z] [m], base to tip), converged, "
                        "iterations, basis, robot, units")
    return p


def run_statics(args) -> int:
    from .statics import solve_statics

    model = model_from_args(args)
    robot, basis = model.robot, model.basis
    T, u_a = parse_tensions(args.tension, robot)
    res = solve_statics(model, u_a)
    q = res.q
    finite = bool(all(math.isfinite(v) for v in q))
    if finite:
        tip, _ = model.tip(q)
        _, dl = model.tendons(q)
        X, r = model.shape(q, SHAPE_STATIONS)
        shape = [[x, *ri] for x, ri in zip(X.tolist(), r.tolist(), strict=True)]
    else:
        tip, dl, shape = [math.nan] * 3, [math.nan] * robot.n_tendons, []
    if args.json:
        print_json({
            "robot": robot.name,
            "basis": basis.spec,
            "q": q,
            "q_labels": basis.labels(),
            "q_units": basis.units(),
            "tension": T,
            "gravity": list(model.loads.gravity),
            "tip_position": tip,
            "tendon_length_change": dl,
            "tendon_names": [tendon_label(robot, k) for k in range(robot.n_tendons)],
            "shape": shape,
            "converged": res.converged,
            "iterations": res.iterations,
            "load_steps": res.load_steps,
            "residual": res.residual,
            "message": res.message,
            "units": {
                "q": "per q_units: rad (tx, ky, kz modes), - (ex, sy, sz modes)",
                "tension": "N", "gravity": "m/s^2",
                "tip_position": "m (spatial frame)",
                "tendon_length_change": "m (deformed minus rest)",
                "shape": "[X m, x m, y m, z m] (arc length, spatial position)",
                "residual": "- (relative)",
            },
        })
    else:
        _print_statics(model, T, res, tip, dl)
    if not res.converged:
        print(f"{PROG}: error: {res.message} (relative residual {res.residual:.3g} "
              f"after {res.iterations} Newton iterations)", file=sys.stderr)
        return 2
    return 0


def _print_statics(model, T, res, tip, dl) -> None:
    robot, basis, loads = model.robot, model.basis, model.loads
    g = "none" if not loads.has_gravity else ", ".join(f"{v:g}" for v in loads.gravity) + " m/s^2"
    pts = "; ".join(f"X = {p.X:g} m: ({', '.join(f'{v:g}' for v in p.force)}) N" for p in loads.points)
    status = "converged" if res.converged else "NOT CONVERGED"
    print(f"robot      {robot.name} ({robot.n_tendons} tendon{'s' if robot.n_tendons != 1 else ''})")
    print(f"basis      {basis.spec} ({basis.ndof} DoF, {model.n_gauss} Gauss points)")
    print(f"gravity    {g}")
    print(f"forces     {pts or 'none'}")
    print(f"statics    {status}: {res.iterations} Newton iterations, {res.load_steps} load "
          f"step(s), relative residual {res.residual:.2e}")
    print()
    print("tip position (spatial frame)")
    for axis, v in zip("xyz", tip, strict=True):
        print(f"  {axis} {v * 1e3:12.3f} mm")
    if robot.n_tendons:
        print()
        print(f"  {'tendon':<12} {'tension [N]':>12} {'length change [mm]':>20}")
        for k in range(robot.n_tendons):
            print(f"  {tendon_label(robot, k):<12} {T[k]:12.3f} {dl[k] * 1e3:20.4f}")
    print()
    print(f"  {'q':<6} {'value':>14}  unit")
    for lab, unit, v in zip(basis.labels(), basis.units(), res.q, strict=True):
        print(f"  {lab:<6} {v:14.6g}  {unit}")


# --------------------------------------------------------------------------- robot

_ROBOT_DESC = """\
Inspect robot descriptions: a preset name or a robot .toml file.
  show    print a readable summary (lengths in mm)
  export  print the robot as a robot file (TOML), e.g.
          tendoscope robot export paper-3tendon > my-robot.toml
"""


def register_robot(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("robot", help="show or export a robot description",
                              description=_ROBOT_DESC, epilog=FRAMES_HELP)
    sub = p.add_subparsers(dest="robot_action", metavar="ACTION", required=True)
    for name, hlp in (("show", "print a readable summary"),
                      ("export", "print the robot as a robot .toml file on stdout")):
        a = sub.add_parser(name, help=hlp, description=hlp, epilog=FRAMES_HELP)
        a.add_argument("robot", metavar="NAME|FILE", help="a preset name or a robot .toml file")
    return p


def run_robot(args) -> int:
    from .robotfile import dump_robot, resolve_robot

    robot = resolve_robot(args.robot)
    if args.robot_action == "export":
        sys.stdout.write(dump_robot(robot))
    else:
        print(describe_robot(robot))
    return 0


def describe_robot(robot) -> str:
    """A readable multi-line summary of a :class:`~tendoscope.robot.Robot` (lengths in mm)."""
    from .robot import DiskTendon, LinearRouting, RadialRouting, RadiusTable, Taper

    rod = robot.rod
    mm = lambda v: f"{v * 1e3:g} mm"  # noqa: E731
    rad = rod.radius
    if isinstance(rad, Taper):
        rtxt = f"taper, r = {mm(rad.r_base)} at the base to {mm(rad.r_tip)} at the tip"
    elif isinstance(rad, RadiusTable):
        rtxt = "table, " + ", ".join(f"r({mm(x)}) = {mm(r)}" for x, r in zip(rad.X, rad.r, strict=True))
    else:
        rtxt = "Python function"
    lines = [f"robot   {robot.name}",
             f"rod     L = {mm(rod.L)}, E = {rod.E:g} Pa, nu = {rod.nu:g}, rho = {rod.rho:g} kg/m^3, "
             f"eta = {rod.eta:g} Pa*s",
             f"radius  {rtxt}",
             f"tendons {robot.n_tendons}"]
    for k, t in enumerate(robot.tendons):
        label = f"  [{k}] {tendon_label(robot, k)}:"
        if isinstance(t, DiskTendon):
            holes = ", ".join(f"X = {mm(x)}: ({mm(o[0])}, {mm(o[1])})" for x, o in zip(t.X, t.offsets, strict=True))
            lines.append(f"{label} disks, base hole ({mm(t.base_offset[0])}, {mm(t.base_offset[1])}), "
                         f"{holes}; mu = {t.mu:g}")
            continue
        a, b = t.span(rod.L)
        rt = t.routing
        if isinstance(rt, RadialRouting):
            how = f"radial, angle {rt.angle_deg:g} deg, fraction {rt.fraction:g} of r(X)"
        elif isinstance(rt, LinearRouting):
            how = (f"linear, (y, z) = ({mm(rt.y0)}, {mm(rt.z0)}) -> ({mm(rt.y1)}, {mm(rt.z1)})")
        else:
            how = "Python function"
        lines.append(f"{label} {how}, X = {mm(a)} .. {mm(b)}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- main

def _lazy(module: str, name: str):
    """A function that imports ``tendoscope.<module>`` only when called."""

    def call(*a, **kw):
        import importlib

        return getattr(importlib.import_module(f"tendoscope.{module}"), name)(*a, **kw)

    return call


COMMANDS: list[Command] = [
    Command("statics", register_statics, run_statics),
    Command("robot", register_robot, run_robot),
    # Others add theirs here, e.g. Command("simulate", simulate_cli.register, simulate_cli.run).
    Command("simulate", _lazy("cli_sim", "register_simulate"), _lazy("cli_sim", "run_simulate")),
    Command("observability", _lazy("cli_sim", "register_observability"), _lazy("cli_sim", "run_observability")),
    Command("reproduce", _lazy("cli_sim", "register_reproduce"), _lazy("cli_sim", "run_reproduce")),
    Command("bench", _lazy("bench", "register"), _lazy("bench", "run")),
    *(Command(c, _lazy("cli_experiment", f"register_{c}"), _lazy("cli_experiment", f"run_{c}")) for c in ("estimate", "identify", "example")),
]
"""The subcommands, in ``--help`` order; see the module docstring to add one."""


def build_parser() -> argparse.ArgumentParser:
    """The full parser: one subparser per entry of :data:`COMMANDS`."""
    parser = _Parser(
        prog=PROG,
        description="tendoscope: shape and velocity estimation of tendon-driven soft "
                    "manipulators (GVS Cosserat model + SDRE observer).",
        epilog=FRAMES_HELP)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for cmd in COMMANDS:
        p = cmd.register(sub)
        p.set_defaults(_run=cmd.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: --help (0) or a usage error (2)
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    try:
        return int(args._run(args))
    except TendoscopeError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `tendoscope robot export x | head`: stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as e:  # a file could not be read or written: say which, no traceback
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"{PROG}: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
