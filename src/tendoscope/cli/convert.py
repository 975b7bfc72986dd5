"""``tendoscope convert IN -o OUT``: recordings between CSV, ROS 2 MCAP bags and HDF5;
``tendoscope convert crl RUN_DIR -o RUN.csv``: a run of the CRL dataset to a recording."""

from __future__ import annotations

import argparse

from tendoscope.cli.common import add_force_argument

_DESC = """\
Convert a recording between the CSV recording format, ROS 2 bags (.mcap) and HDF5
(.h5/.hdf5), by file extension. The converted recording is checked with the CSV loader's
rules (units, time order, pushing forces, ...) before it is written (atomically; the
directory must exist).

--map ROLE=TOPIC:FIELD (MCAP) says where each column family is: y (tendon length changes
[m], e.g. y=/tendons:position of sensor_msgs/JointState or y=/len:data of
std_msgs/Float64MultiArray), u (actuator forces [N], u = -T <= 0, e.g. u=/tendons:effort)
or T (tensions [N] >= 0), tip (measured tip [m], base frame, e.g.
tip=/mocap/tip:point of geometry_msgs/PointStamped), m1, m2, ... (markers). Without
--map, tendoscope's own layout (/tendons, /mocap/tip, /mocap/marker<i>). Time stamps:
--time header (message header stamp, default) or log (bag log time); --sync S pairs a
length sample with the force sample nearest in time within S seconds (default 0: equal
stamps).
--map ROLE=/dataset (HDF5) for the roles t, y, u or T, mocap_t, tip; default layout
/actuator/{t,y,u}, /mocap/{t,tip,markers}. Full description: tendoscope.experiment.bags.
Round trips CSV -> MCAP -> CSV and CSV -> HDF5 -> CSV keep every value.
The output is written atomically; an existing OUT needs --overwrite (and --force when it is
read-only); a symlink OUT is followed and its target replaced (the link stays); OUT may not
be the input file (compared by real path, device and inode).

tendoscope convert crl RUN_DIR -o RUN.csv reads a run folder of the CRL tendon-driven
continuum robot dataset (github aGotelli/dataset_CR_dynamics, no licence: evaluation only;
RUN_DIR/processed/ angles.csv, cable_tensions.csv, vicon_frames.csv, base_wrench.csv) and
writes a recording in tendoscope's base frame, derived from the data: origin at disk 0, +x
the rest axis (the robot hangs tip-down: '# gravity: 9.81, 0, 0'), the azimuth set so that
each pulled tendon moves the tip toward its hole angle (--robot FILE: the robot's holes;
default 0, 90, 180, 270 deg for tendons 1..4). y_k = s_k 0.02 m (theta_k - theta_k(0)),
s = +1, -1, +1, -1; T_k = -F_k >= 0 (filter ringing above zero clipped and counted);
disks 1-3 as markers m1..m3, disk 4 as the tip; the base wrench as Fb_x..Mb_z. The
motion-capture lead over the actuator stream is estimated and printed; --mocap-delay S
adds S seconds to the motion-capture stamps (auto: the estimate). The tension stream's
lead over the encoders is estimated and printed too; --tension-delay S adds S seconds to
the tension and base-wrench stamps (auto: the estimate). Both leads are searched within
+-@MAX_LAG@ s (setups.crl.CRL_MAX_LAG); a best fit at the window's edge is not a lead: it is
printed with a warning, and 'auto' then stops with an error (give the delay in seconds).
Full description:
tendoscope.experiment.crl.
"""


def register(subparsers) -> argparse.ArgumentParser:
    from tendoscope.setups.crl import CRL_MAX_LAG

    p = subparsers.add_parser("convert", help="convert recordings between CSV, ROS 2 MCAP and HDF5",
                              description=_DESC.replace("@MAX_LAG@", f"{CRL_MAX_LAG:g}"), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="input .csv, .mcap or .h5/.hdf5 file, or 'crl' (then RUN_DIR)")
    p.add_argument("run_dir", nargs="?", default=None, metavar="RUN_DIR",
                   help="with IN = crl: a run folder of the CRL dataset (holding processed/)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output .csv, .mcap or .h5 file")
    p.add_argument("--map", action="append", default=[], metavar="ROLE=SOURCE",
                   help="MCAP: ROLE=TOPIC:FIELD; HDF5: ROLE=/dataset (repeatable; see above)")
    p.add_argument("--time", default="header", choices=("header", "log"),
                   help="MCAP time stamps: message header stamp (default) or bag log time")
    p.add_argument("--sync", default="0", metavar="S",
                   help="MCAP: largest time between a length sample and its force sample [s] (default 0)")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="robot (its tendon count and length set the unit checks; default: from the file)")
    p.add_argument("--mocap-delay", default="0", metavar="S|auto",
                   help="crl: add S seconds (|S| <= 0.9) to the motion-capture stamps (auto: the estimated lead; default 0)")
    p.add_argument("--tension-delay", default="0", metavar="S|auto",
                   help="crl: add S seconds (|S| <= 0.9) to the tension and base-wrench stamps (auto: their "
                        "estimated lead over the encoders; default 0)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    add_force_argument(p)
    return p


def run(args) -> int:
    import os
    import warnings

    from tendoscope.cli.common import check_output_path, parse_floats
    from tendoscope.errors import InputError
    from tendoscope.experiment.bags import convert, kind_of
    from tendoscope.experiment.recording import RecordingWarning
    from tendoscope.fileio import check_not_input

    if args.input == "crl":
        return _run_crl(args)
    if args.run_dir is not None:
        raise InputError("RUN_DIR", args.run_dir, "nothing after IN (a second input is only for 'convert crl RUN_DIR')")
    kind_of(args.input)
    kind_of(args.out)
    check_output_path("out", args.out)
    if os.path.exists(args.out) and not args.overwrite:
        raise InputError("out", args.out, "a new file (it exists; --overwrite to replace it)")
    check_not_input("out", args.out, {"IN": args.input})   # real path, device and inode
    (sync,) = parse_floats("sync", args.sync, n=1, unit="s", nonneg=True)
    n, L = None, None
    if args.robot is not None:
        from tendoscope.setups import resolve_robot

        robot = resolve_robot(args.robot)
        n, L = robot.n_tendons, robot.rod.L
    with warnings.catch_warnings(record=True) as wl:
        warnings.simplefilter("always", RecordingWarning)
        rec = convert(args.input, args.out, args.map, args.time, sync, n, L)
    for w in wl:
        print(f"tendoscope: warning: {w.message}")
    print(f"{args.out}: {rec.n_samples} actuator samples ({rec.n_tendons} tendon(s)) over "
          f"{rec.duration:.3f} s, {len(rec.mocap_t)} mocap samples")
    return 0


def _run_crl(args) -> int:
    import os

    from tendoscope.cli.common import check_output_path, parse_delay
    from tendoscope.errors import InputError
    from tendoscope.experiment.crl import hole_angles, read_run, to_recording
    from tendoscope.experiment.recording import load_recording, save_recording
    from tendoscope.setups import crl as C

    if args.run_dir is None:
        raise InputError("RUN_DIR", "missing", "a run folder of the CRL dataset: tendoscope convert crl RUN_DIR -o RUN.csv")
    if os.path.splitext(args.out)[1].lower() != ".csv":
        raise InputError("out", args.out, "a .csv recording (convert it to .mcap/.h5 afterwards)")
    for opt, val in (("map", args.map), ("sync", args.sync != "0"), ("time", args.time != "header")):
        if val:
            raise InputError(f"--{opt}", val, "no --map/--sync/--time with 'convert crl' (MCAP options)")
    check_output_path("out", args.out)
    if os.path.exists(args.out) and not args.overwrite:
        raise InputError("out", args.out, "a new file (it exists; --overwrite to replace it)")
    angles, name, L = C.CRL_HOLE_ANGLES_DEG, None, C.CRL_LENGTH
    if args.robot is not None:
        from tendoscope.setups import resolve_robot

        robot = resolve_robot(args.robot)
        if robot.n_tendons != C.CRL_N_TENDONS:
            raise InputError("--robot", args.robot, f"a robot with {C.CRL_N_TENDONS} tendons (the CRL robot's)")
        angles, name, L = hole_angles(robot), robot.name, robot.rod.L
    run = read_run(args.run_dir)
    delay, t_delay = parse_delay("mocap-delay", args.mocap_delay), parse_delay("tension-delay", args.tension_delay)
    imp = to_recording(run, hole_angles_deg=angles, robot_name=name, mocap_delay=delay, tension_delay=t_delay)
    rec = imp.recording
    save_recording(args.out, rec, tension_columns=True)
    load_recording(args.out, C.CRL_N_TENDONS, robot_length=L, warn=False)   # the loader's own checks
    az = ", ".join(f"T{k} {a:.1f}" for k, a in imp.frame.azimuth_deg.items())
    print(f"{args.out}: {rec.n_samples} actuator samples (4 tendons) over {rec.duration:.3f} s, "
          f"{int(rec.has_tip and len(rec.truth_t))} mocap samples; {imp.clipped} tension reading(s) "
          f"above zero (filter ringing, at most {imp.clipped_max:.3g} N) clipped to 0")
    print(f"frame: +x rest axis from {imp.frame.n_rest} samples at rest; tip azimuth when pulling [deg]: {az}")
    print(f"mocap lead over the actuators: {imp.lead * 1e3:.1f} ms (estimated); applied --mocap-delay "
          f"{imp.delay * 1e3:.1f} ms" + (f", {imp.dropped_mocap} mocap sample(s) outside the actuator span dropped"
                                        if imp.dropped_mocap else ""))
    print(f"tension/wrench lead over the encoders: {imp.tension_lead * 1e3:.1f} ms (estimated); applied "
          f"--tension-delay {imp.tension_delay * 1e3:.1f} ms")
    return 0
