"""``tendoscope view RUN.csv --robot R``: a finished run in the browser (viser)."""

from __future__ import annotations

import argparse
import sys

_DESC = """\
Show a finished run in 3D in the browser: the estimated centre line and tube, the tendon
paths and the motion-capture tip and markers, with a time slider and a play checkbox. RUN is either an
estimates file (`tendoscope estimate --out FILE.csv` or `tendoscope live --output
FILE.csv`: the basis is read from its '# basis:' comment unless --basis is given, the
gravity from its '# gravity:' comment unless --gravity is given; a robot, gravity or basis fit
other than the run's is refused), or a
recording (estimated on the fly with the observer of `tendoscope estimate`, whose options
apply), or 'example'. The server runs until Ctrl-C (exit 130) or --duration seconds (exit 0).
The viewer has no authentication: it serves loopback unless --host says otherwise.
Scene frame: the spatial frame, metres, base at the origin, rest axis +x, +z up.
"""


def register(subparsers) -> argparse.ArgumentParser:
    from tendoscope.cli.common import add_observer_arguments

    p = subparsers.add_parser("view", help="3D view of a run in the browser", description=_DESC,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", help="estimates .csv, recording .csv, or 'example'")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="robot preset or .toml file (default: as `tendoscope estimate`)")
    p.add_argument("--recording", metavar="FILE",
                   help="recording whose motion-capture tip is shown with an estimates file "
                        "('example': the shipped one, and its identified robot by default)")
    p.add_argument("--port", default="8080", metavar="PORT", help="HTTP port (default 8080; 0: any free)")
    p.add_argument("--host", default="127.0.0.1", metavar="HOST",
                   help="address to serve on (default loopback). The viewer has no authentication: "
                        "anyone who can reach HOST:PORT sees the run; prefer loopback and an ssh tunnel "
                        "(ssh -L PORT:127.0.0.1:PORT) over 0.0.0.0")
    p.add_argument("--duration", metavar="S", help="stop serving after S seconds (default: Ctrl-C)")
    add_observer_arguments(p, basis_help="strain basis (default: the estimates file's, else the observer "
                                         "default of `tendoscope estimate`)")
    return p


def run(args) -> int:
    import time
    import warnings

    from tendoscope.cli.common import (
        EXAMPLE,
        estimate_robot_source,
        observer_gravity,
        observer_settings,
        parse_floats,
        parse_int,
    )
    from tendoscope.estimation.setup import observer_model
    from tendoscope.experiment.estimates_file import check_redraw, recorded_gravity
    from tendoscope.experiment.evaluation import estimate_recording, read_estimates
    from tendoscope.experiment.recording import RecordingWarning, load_recording, read_table
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.setups import resolve_robot
    from tendoscope.view.scene import RunView

    port = parse_int("port", args.port, minimum=0)
    duration = None if args.duration is None else parse_floats("duration", args.duration, n=1, unit="s",
                                                               nonneg=True)[0]
    path = example_path("recording") if args.run == EXAMPLE else args.run
    if args.recording == EXAMPLE:
        args.recording = example_path("recording")
        if args.robot is None:
            args.robot = example_path("identified")
    robot_src, _ = estimate_robot_source(args)
    robot = resolve_robot(robot_src)
    meta, header, _, _ = read_table(path, "run")
    is_estimates = header is not None and header[:2] == ["t", "status"]

    def truth(p):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RecordingWarning)
            return load_recording(p, robot.n_tendons, robot_length=robot.rod.L)

    if is_estimates:
        meta, t, q, _, status = read_estimates(path)
        settings = observer_settings(args, robot, basis=meta.get("basis"))
        rec = truth(args.recording) if args.recording else None
        g = observer_gravity(args, None) or recorded_gravity(meta) or (rec.gravity if rec else None)
        model = observer_model(robot, settings, g)
        check_redraw(meta, model, path)     # the run's gravity, robot and basis fit, or one line
        if q.shape[1] != model.n:
            from tendoscope.errors import InputError

            raise InputError("basis", settings.basis.spec,
                             f"a basis of {q.shape[1]} DoF (the estimates' q1..q{q.shape[1]})")
    else:
        rec = truth(path)
        report = estimate_recording(rec, robot, observer_settings(args, robot),
                                    gravity=observer_gravity(args, rec.gravity))
        model = report.model
        t, q, status = report.t, report.q, report.status
    tt, tip = (rec.truth_t, rec.truth_tip) if rec is not None else (None, None)
    mt, mk = (rec.mocap_t, rec.markers) if rec is not None else (None, None)
    view = RunView(model, t, q, status, tt, tip, port=port, host=args.host, marker_t=mt, markers=mk)
    print(f"tendoscope: view of {path} at {view.url} (Ctrl-C to stop)", file=sys.stderr)
    try:   # Ctrl-C / SIGTERM propagate: the command line exits 130 (tendoscope.cli)
        end = None if duration is None else time.monotonic() + duration
        while end is None or time.monotonic() < end:
            time.sleep(0.1)
    finally:
        view.close()
    return 0
