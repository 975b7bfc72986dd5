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

Put both in your own module of this package (e.g. ``tendoscope/cli/live.py``), keep physics
in the library, import the module at the top of this file and add one line to
:data:`COMMANDS`, e.g. ``Command("live", live.register, live.run)``. Import numpy, numba
and the library inside ``run``, not at module level, so that ``tendoscope --help`` stays
fast. :func:`main` catches
:class:`~tendoscope.errors.TendoscopeError` (including ``InputError``) raised by ``run``
and prints it as the one-line error above, so ``run`` should simply raise
``InputError(field, value, expected)`` for bad input.

Shared helpers for commands (in :mod:`tendoscope.cli.common`): :func:`add_model_arguments` / :func:`model_from_args`
(``--robot --basis --gravity --point-force --n-gauss`` -> ``GVSModel``),
:func:`parse_tensions` (``--tension`` -> ``u_a = -T``), :func:`parse_floats`,
:func:`parse_int`, :func:`print_json`, and :data:`FRAMES_HELP` (text for ``--help``).
Values starting with ``-`` (``--gravity -9.81,0,0``) are accepted as option values.
"""


from __future__ import annotations

import argparse
import sys

from tendoscope import __version__
from tendoscope.cli import bench, experiment, plant, sim, statics
from tendoscope.cli.common import (  # noqa: F401  (the helpers named in the docstring)
    FRAMES_HELP,
    PROG,
    Command,
    _Parser,
    add_model_arguments,
    check_output_path,
    model_from_args,
    parse_floats,
    parse_int,
    parse_tensions,
    print_json,
)
from tendoscope.errors import TendoscopeError

# --------------------------------------------------------------------------- main

COMMANDS: list[Command] = [
    Command("statics", statics.register_statics, statics.run_statics),
    Command("robot", statics.register_robot, statics.run_robot),
    Command("simulate", sim.register_simulate, sim.run_simulate),
    Command("observability", sim.register_observability, sim.run_observability),
    Command("reproduce", sim.register_reproduce, sim.run_reproduce),
    Command("bench", bench.register, bench.run),
    Command("estimate", experiment.register_estimate, experiment.run_estimate),
    Command("identify", experiment.register_identify, experiment.run_identify),
    Command("example", experiment.register_example, experiment.run_example),
    Command("plant", plant.register, plant.run),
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
