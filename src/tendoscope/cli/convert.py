"""``tendoscope convert IN -o OUT``: recordings between CSV, ROS 2 MCAP bags and HDF5."""

from __future__ import annotations

import argparse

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
"""


def register(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("convert", help="convert recordings between CSV, ROS 2 MCAP and HDF5",
                              description=_DESC, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="input .csv, .mcap or .h5/.hdf5 file")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output .csv, .mcap or .h5 file")
    p.add_argument("--map", action="append", default=[], metavar="ROLE=SOURCE",
                   help="MCAP: ROLE=TOPIC:FIELD; HDF5: ROLE=/dataset (repeatable; see above)")
    p.add_argument("--time", default="header", choices=("header", "log"),
                   help="MCAP time stamps: message header stamp (default) or bag log time")
    p.add_argument("--sync", default="0", metavar="S",
                   help="MCAP: largest time between a length sample and its force sample [s] (default 0)")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="robot (its tendon count and length set the unit checks; default: from the file)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    return p


def run(args) -> int:
    import os
    import warnings

    from tendoscope.cli.common import check_output_path, parse_floats
    from tendoscope.errors import InputError
    from tendoscope.experiment.bags import convert, kind_of
    from tendoscope.experiment.recording import RecordingWarning

    kind_of(args.input)
    kind_of(args.out)
    check_output_path("out", args.out)
    if os.path.exists(args.out) and not args.overwrite:
        raise InputError("out", args.out, "a new file (it exists; --overwrite to replace it)")
    if os.path.abspath(args.out) == os.path.abspath(args.input):
        raise InputError("out", args.out, "a file other than the input")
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
