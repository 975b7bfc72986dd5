"""``tendoscope basis fit``: a fitted (snapshot/POD) strain basis file for a robot."""

from __future__ import annotations

import argparse

from tendoscope.cli.common import FRAMES_HELP, add_progress_arguments

_FIT_DESC = """\
Fit a strain basis of N modes to a robot: statics of a converged reference model (one
polynomial per disk interval for disk-guided tendons, compliance-weighted high-degree
polynomials otherwise) over the actuation envelope (each tendon, each pair and random
directions, 0 .. --max-tension), then an energy-weighted POD (inner product
int xi^T K_s xi dX). Writes a JSON basis file (mode values on a fine X grid, linearly
interpolated) that --basis FILE accepts, and reports the strain energy captured per mode.
"""

DEFAULT_MAX_TENSION_N = 7.0
"""Default top of the snapshot envelope [N] per tendon (the prototype's pulling range)."""


def register(subparsers) -> argparse.ArgumentParser:
    from tendoscope.setups import PRESETS

    p = subparsers.add_parser("basis", help="fitted (POD) strain bases", description=_FIT_DESC,
                              epilog=FRAMES_HELP)
    sub = p.add_subparsers(dest="basis_action", metavar="ACTION")
    sub.required = True
    f = sub.add_parser("fit", help="fit a POD basis to a robot and write it to a file",
                       description=_FIT_DESC, epilog=FRAMES_HELP)
    f.add_argument("--robot", required=True, metavar="NAME|FILE",
                   help="a preset (" + ", ".join(sorted(PRESETS)) + ") or a robot .toml file")
    f.add_argument("--dof", required=True, metavar="N", help="number of modes (generalised coordinates)")
    f.add_argument("--max-tension", metavar="T", default=str(DEFAULT_MAX_TENSION_N),
                   help=f"largest tension per tendon in the snapshots [N] (default {DEFAULT_MAX_TENSION_N:g})")
    f.add_argument("--gravity", metavar="GX,GY,GZ",
                   help="gravity [m/s^2] in the spatial frame during the snapshots (default none)")
    f.add_argument("--reference", metavar="SPEC",
                   help="basis of the snapshot model (default: the converged reference for the robot)")
    f.add_argument("--out", required=True, metavar="FILE.json", help="basis file to write")
    f.add_argument("--json", action="store_true",
                   help="print one JSON object: out, dof, energy_fraction, reference_basis, snapshots")
    add_progress_arguments(f)
    return p


def run(args) -> int:
    from tendoscope.cli.common import check_output_path, parse_floats, parse_int, print_json
    from tendoscope.errors import InputError
    from tendoscope.progress import ProgressBar
    from tendoscope.setups import resolve_robot
    from tendoscope.simulation.basis_fit import fit_pod_basis

    robot = resolve_robot(args.robot)
    n = parse_int("dof", args.dof, minimum=1)
    (T,) = parse_floats("max_tension", args.max_tension, n=1, unit="N")
    if not T > 0:
        raise InputError("max_tension", args.max_tension, "a tension > 0 [N]")
    g = (0.0, 0.0, 0.0) if args.gravity is None else tuple(parse_floats("gravity", args.gravity, n=3, unit="m/s^2"))
    if not str(args.out).lower().endswith(".json"):
        raise InputError("out", args.out, "a file name ending in .json")
    check_output_path("out", args.out)
    if args.reference is not None:
        from tendoscope.model.basis import StrainBasis

        StrainBasis.parse(args.reference)
    bar = ProgressBar("basis fit", enabled=args.progress is not False, force=bool(args.progress))
    try:
        fb = fit_pod_basis(robot, n, T, g, reference=args.reference, progress=bar)
    finally:
        bar.close()
    fb.save(args.out)
    out = {"out": args.out, "dof": fb.ndof, "energy_fraction": fb.energy_fraction.tolist(),
           "captured": float(fb.energy_fraction.sum()), **fb.source}
    if args.json:
        print_json(out)
    else:
        print(f"robot {robot.name}: {fb.ndof} POD modes from {fb.source['snapshots']} static snapshots "
              f"({fb.source['reference_basis']}, 0-{T:g} N, gravity {g})")
        for k, e in enumerate(fb.energy_fraction):
            print(f"  mode {k + 1}: {100 * e:9.5f} % of the strain energy")
        print(f"  captured {100 * fb.energy_fraction.sum():.5f} %; wrote {args.out}")
    return 0
