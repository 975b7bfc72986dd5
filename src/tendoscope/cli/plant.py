"""``tendoscope plant record``: a recording from the independent PyElastica plant
(:mod:`tendoscope.plant`, optional dependency ``tendoscope[plant]``)."""

from __future__ import annotations

import argparse

from tendoscope.errors import InputError

_DESC = """\
Simulate the independent plant (a PyElastica discrete Cosserat rod built from the robot: taper,
material, Kelvin-Voigt damping, gravity, continuous tendons through a hole at every node, disk
tendons with capstan friction) under a tension input and write a recording CSV (the format of
`tendoscope estimate`) with the paper's sensors: actuators at 100 Hz (encoder-quantised tendon
length change y_a [m], load-cell force u_a = -T [N] with 0.01 N noise), motion capture at 90 Hz
(tip and markers at L/2, 3L/4, 0.3 mm noise), base frame: clamped at the origin, rest axis +x.
Slow: about 10-60 s of computing per simulated second (20 elements, explicit time step).
"""


def register(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("plant", help="recordings from the independent PyElastica plant",
                              description=_DESC, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="plant_command", metavar="ACTION", required=True)
    r = sub.add_parser("record", help="simulate the plant and write a recording CSV",
                       description=_DESC, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--robot", required=True, help="robot preset or .toml file")
    r.add_argument("--input", default="sine", metavar="KIND[:k=v,...]",
                   help="tension input as for `tendoscope simulate` (tensions in N), e.g. "
                        "sine:amp=7,omega=5, circle:amp=7, random:amp=7,seed=3 (default sine)")
    r.add_argument("--duration", required=True, metavar="S", help="simulated time [s]")
    r.add_argument("--out", required=True, metavar="FILE.csv", help="recording to write")
    r.add_argument("--law", default="native", choices=("native", "linear"),
                   help="constitutive law: native (PyElastica: force / stretch, couple / stretch^3) "
                        "or linear (tendoscope's); default native")
    r.add_argument("--gravity", default="0,0,-9.81", metavar="GX,GY,GZ",
                   help="gravity [m/s^2], spatial frame (default 0,0,-9.81)")
    r.add_argument("--seed", default="0", metavar="N", help="sensor-noise seed (default 0)")
    r.add_argument("--load-drift", default="0", metavar="R[,R...]",
                   help="load-cell offset drift [N/s], one or one per tendon: the cells read "
                        "g T + o + R t (g, o: the robot file's load_gain, load_offset; default 0)")
    r.add_argument("--progress", action="store_true", help="progress bar even if stderr is not a terminal")
    return p


def run(args) -> int:
    from tendoscope.cli.common import check_output_path, parse_floats, parse_int
    from tendoscope.experiment.recording import save_recording
    from tendoscope.progress import ProgressBar
    from tendoscope.setups import resolve_robot
    from tendoscope.simulation.inputs import parse_input

    robot = resolve_robot(args.robot)
    (duration,) = parse_floats("duration", args.duration, n=1, unit="s")
    if duration <= 0:
        raise InputError("duration", duration, "a simulated time > 0 [s]")
    gravity = parse_floats("gravity", args.gravity, n=3, unit="m/s^2")
    seed = parse_int("seed", args.seed, minimum=0)
    drift = parse_floats("load-drift", args.load_drift, unit="N/s")
    if len(drift) not in (1, robot.n_tendons):
        raise InputError("load-drift", args.load_drift, f"1 or {robot.n_tendons} drift rates [N/s]")
    if not args.out.endswith(".csv"):
        raise InputError("out", args.out, "a .csv file path")
    check_output_path("out", args.out)
    wave = parse_input(args.input, robot.n_tendons)
    from tendoscope.plant import record
    bar = ProgressBar("plant", force=args.progress)
    try:
        rec, truth = record(robot, wave, duration, seed=seed, law=args.law, gravity=gravity,
                            progress=bar, load_drift=drift)
    finally:
        bar.close()
    save_recording(args.out, rec, t_decimals=5, y_decimals=7, force_decimals=3, position_decimals=5)
    print(f"wrote {args.out}: {len(rec.t)} actuator samples, {len(rec.mocap_t)} mocap samples; "
          f"{truth['n_elements']} elements, {truth['wall_time_s']:.1f} s computing")
    return 0
