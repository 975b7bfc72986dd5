"""``tendoscope statics`` and ``tendoscope robot show|export``."""

from __future__ import annotations

import argparse
import math
import sys

from tendoscope.cli.common import (
    FRAMES_HELP,
    PROG,
    SHAPE_STATIONS,
    add_model_arguments,
    model_from_args,
    nonfinite_exit,
    parse_tensions,
    print_json,
    tendon_label,
)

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
    from tendoscope.simulation.statics import solve_statics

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
    if not finite or not math.isfinite(res.residual):
        return nonfinite_exit("statics", "the loads may be too large for the model (try smaller "
                              "tensions or loads, or a richer --basis)")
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
    from tendoscope.model.robotfile import dump_robot
    from tendoscope.setups import resolve_robot

    robot = resolve_robot(args.robot)
    if args.robot_action == "export":
        sys.stdout.write(dump_robot(robot))
    else:
        print(describe_robot(robot))
    return 0


def describe_robot(robot) -> str:
    """A readable multi-line summary of a :class:`~tendoscope.model.robot.Robot` (lengths in mm)."""
    from tendoscope.model.robot import RadiusTable, Taper
    from tendoscope.model.tendon_kinds import kind_of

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
             f"eta = {rod.eta:g} Pa*s, law = {rod.law}",
             f"radius  {rtxt}",
             f"tendons {robot.n_tendons}"]
    dk = robot.disks
    if dk is not None:
        lines.insert(3, f"disks   {dk.n}, total mass {dk.total_mass * 1e3:.4g} g: " + "; ".join(
            f"X = {mm(x)}: m = {m * 1e3:.4g} g, J = {ja:.3g} / {jd:.3g} kg m^2, R = {mm(R)}"
            for x, m, ja, jd, R in zip(dk.X, dk.mass, dk.inertia_axial, dk.inertia_diametral, dk.radius,
                                       strict=True)))
    for k, t in enumerate(robot.tendons):
        label = f"  [{k}] {tendon_label(robot, k)}:"
        lines.append(f"{label} {kind_of(t).describe(t, rod, mm)}")
    return "\n".join(lines)


