"""``tendoscope live`` (estimate from a stream) and ``tendoscope replay`` (send a recording
as a stream). Thin: the stream logic is in :mod:`tendoscope.live`."""

from __future__ import annotations

import argparse
import sys

from tendoscope.cli.signals import stop_on_signals as _stop_on_signals  # shared with estimate

_LIVE_DESC = """\
Run the observer sample by sample as readings arrive, and write one estimate per actuator
sample as soon as it is computed. The observer is the one of `tendoscope estimate` (same
initial state, weights and discretisation): on the same samples the estimates are equal to
floating-point round-off.

input (SRC):
  -                    CSV lines on stdin: the recording format's '#' comments and header
                       first (t, y1..yn [m], u1..un or T1..Tn [N], optional tip_x,tip_y,tip_z [m])
                       (its comments are settings as a recording's are for estimate: '# gravity:',
                       '# tendon_std:', '# base_wrench_sign:', '# tension_feedthrough:',
                       '# base_wrench_std:'; --gravity / --tendon-std win; a socket stream has
                       none: the defaults, --gravity, --tendon-std)
  udp://HOST:PORT      bind and receive one datagram per sample
  zmq+tcp://HOST:PORT  connect a ZeroMQ SUB socket to a publisher bound there
  A socket message is a JSON object {"t": s, "y": [m, ...], "u": [N, ...]} ("T": [N, ...]
  for tensions; optional "tip": [x, y, z] m), or one CSV line (columns t,y1..,u1..,tip_x..
  unless a header line message came first); {"end": true} ends the run.
output (DST):
  -                    JSON lines on stdout: {"t", "q", "qdot", "tip": [x,y,z] m, "status",
                       "latency_us"} (+ "load" [N] with --load)
  zmq+tcp://HOST:PORT  bind a ZeroMQ PUB socket, one JSON message per estimate
  FILE.csv             CSV (columns of `estimate --out` + latency_us), each row flushed as
                       it is written (not atomic: after a crash it holds the rows so far);
                       an existing file is refused without --overwrite
  Optional JSON fields: "seq" (integer: gaps are counted as lost), "sent" (sender's Unix
  time [s]: latency is measured from it), "sender" (id: only the first sender is used).
With --sensors base-wrench the sensor's offset is estimated from the first {bias_samples} samples (the
robot at rest), as estimate does from a recording's first rows: those samples are held, and
their estimates come out together once the last of them arrives (or the stream ends).
bad and late samples (counted, skipped, never fatal; no message can end the run):
unreadable messages (over 65536 characters, JSON nested over 4 levels, numbers over 64
characters, a bad header line), rows the recording format rejects (bad cells, pushing
forces, forces beyond the limits, mm-sized values), duplicate times, out-of-order (late)
samples, messages from a second sender (the first UDP address / "sender" id is kept). A
gap over --max-gap restarts the observer from its current estimate (status "reset",
warning). A clock jump (a sample more than --max-gap back, or more than 100 x --max-gap
ahead) is skipped until 3 agreeing samples resynchronise the stream on the new clock
(warning, counted). An update that fails or gives an implausible state (strain > 100 %)
restarts the observer straight at rest (status "diverged", warning).
A ready line goes to stderr once listening. A summary line goes to stderr at the end (EOF,
end message, --idle-timeout after the last sample, --max-samples or Ctrl-C): samples,
skipped by reason, losses (seq gaps; datagrams the OS dropped), p50/p99/max latency from
the sender's "sent" stamp (else from arrival) to the estimate being ready [us]; --json
prints it as JSON.
Security: no transport authenticates; keep HOST on 127.0.0.1 or a trusted network.
Exit code 0, 1 when any estimate was non-finite or diverged, 2 for bad options, 130 on
Ctrl-C or SIGTERM (after the summary line).
"""


def register_live(subparsers) -> argparse.ArgumentParser:
    from tendoscope.cli.common import EXPERIMENT_UNITS, add_observer_arguments
    from tendoscope.live import DEFAULT_MAX_GAP
    from tendoscope.setups.sensors import BIAS_SAMPLES

    p = subparsers.add_parser("live", help="estimate shape and velocity from streamed readings",
                              description=_LIVE_DESC.replace("{bias_samples}", str(BIAS_SAMPLES)), epilog=EXPERIMENT_UNITS,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", required=True, metavar="NAME|FILE", help="robot preset or .toml file")
    p.add_argument("--input", default="-", metavar="SRC", help="'-', udp://HOST:PORT or zmq+tcp://HOST:PORT")
    p.add_argument("--output", default="-", metavar="DST", help="'-', zmq+tcp://HOST:PORT or a .csv file")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output CSV file")
    add_observer_arguments(p)
    p.add_argument("--max-gap", default=str(DEFAULT_MAX_GAP), metavar="S",
                   help=f"longest time between actuator samples before the observer restarts [s] "
                        f"(default {DEFAULT_MAX_GAP:g})")
    p.add_argument("--idle-timeout", metavar="S",
                   help="stop after S seconds without an accepted sample [s], counted from the last one "
                        "(or from ready) (default: wait for ever)")
    p.add_argument("--max-samples", metavar="N", help="stop after N estimates")
    p.add_argument("--view", nargs="?", const="8080", default=None, metavar="PORT",
                   help="serve a live 3D view in the browser at http://127.0.0.1:PORT (default 8080, 0: any "
                        "free port; needs the 'viewer' extra)")
    p.add_argument("--json", action="store_true", help="print the end summary as one JSON object on stderr")
    return p


def run_live(args) -> int:
    import os

    from tendoscope.cli.common import observer_settings, parse_floats, parse_int
    from tendoscope.errors import InputError
    from tendoscope.fileio import check_not_input, check_output_file
    from tendoscope.live.transport import parse_address
    from tendoscope.setups import resolve_robot

    src = parse_address("input", args.input)
    dst = parse_address("output", args.output, files=True)
    if dst.kind == "udp":
        raise InputError("output", args.output, "'-', zmq+tcp://HOST:PORT or a .csv file")
    if dst.kind == "file":   # before any reading: never clobber, fail fast
        if os.path.exists(dst.path) and not args.overwrite:
            raise InputError("output", dst.path, "a new file (it exists; --overwrite to replace it)")
        check_output_file(dst.path, "output")
        check_not_input("output", dst.path, {"input": "-" if src.kind == "stdio" else src.path})
    robot = resolve_robot(args.robot)
    settings = observer_settings(args, robot)
    (max_gap,) = parse_floats("max_gap", args.max_gap, n=1, unit="s")
    idle = None if args.idle_timeout is None else parse_floats("idle_timeout", args.idle_timeout, n=1,
                                                               unit="s", nonneg=True)[0]
    nmax = None if args.max_samples is None else parse_int("max_samples", args.max_samples, minimum=1)
    restore, stop = _stop_on_signals()
    try:
        return _run_live(args, src, dst, robot, settings, max_gap, idle, nmax, stop)
    finally:
        restore()


def _run_live(args, src, dst, robot, settings, max_gap, idle, nmax, stop=None) -> int:
    import json

    from tendoscope.cli.common import observer_gravity, parse_int
    from tendoscope.estimation.sensors import sensor_columns
    from tendoscope.estimation.setup import observer_model
    from tendoscope.live.engine import LiveEstimator
    from tendoscope.live.rows import Layout
    from tendoscope.live.stream import read_preamble, run_stream
    from tendoscope.live.transport import open_sink, open_source

    cols = sensor_columns(settings.sensors)
    source = open_source(src)
    try:
        layout, gravity, meta = None, None, {}
        if src.kind == "stdio":
            meta, header = read_preamble(source)
            if "gravity" in meta:
                from tendoscope.experiment.recording import parse_vector

                gravity = parse_vector("gravity", meta["gravity"], 3, "m/s^2", "stdin")
            layout = Layout.from_header(header, robot.n_tendons, "stdin header", cols, metadata=meta)
        model = observer_model(robot, settings, observer_gravity(args, gravity))
        # the preamble's settings reach the observer as a recording's reach estimate's
        live = LiveEstimator(model, settings.estimator_only(), max_gap=max_gap, layout=layout, sensors=cols,
                             metadata=meta, source="stdin" if src.kind == "stdio" else src.text)
        viewer = None
        if args.view is not None:
            from tendoscope.view.scene import LiveViewProcess  # never in the estimator's process

            viewer = LiveViewProcess(model, port=parse_int("view", args.view, minimum=0))
            viewer.attach(live)
            print(f"tendoscope: live view at {viewer.url}", file=sys.stderr)
        sink = open_sink(dst, overwrite=args.overwrite)

        def ready():
            print(f"tendoscope: live: ready, reading {src.text}", file=sys.stderr, flush=True)

        try:
            stats = run_stream(live, source, sink, csv=dst.kind == "file", idle_timeout=idle,
                               max_samples=nmax, stop=stop, on_ready=ready)
        finally:
            sink.close()
            if viewer is not None:
                viewer.close()
    finally:
        source.close()
    print(json.dumps(stats.summary()) if args.json else stats.summary_line(), file=sys.stderr)
    if stats.interrupted:   # after the summary: the command line's own exit 130 (tendoscope.cli)
        raise KeyboardInterrupt
    return 1 if stats.non_finite else 0   # non-finite or diverged estimates never exit 0


_REPLAY_DESC = """\
Send a recording as a live stream, each row at its own time stamp: to '-' as CSV lines on
stdout (comments and header first), to udp://HOST:PORT or zmq+tcp://HOST:PORT as one JSON
message per row {"t": s, "y": [m...], "u": [N...], "tip": [x,y,z] m} then {"end": true}.
For ZeroMQ, replay binds HOST:PORT (XPUB) and waits for the first subscriber (--wait).
Rows are sent as written, bad rows too (the receiver counts and skips them).
"""


def register_replay(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("replay", help="send a recording as a live stream",
                              description=_REPLAY_DESC,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", help="recording .csv file, or 'example'")
    p.add_argument("--to", default="-", metavar="DST", help="'-', udp://HOST:PORT or zmq+tcp://HOST:PORT")
    p.add_argument("--speed", default="1", metavar="X",
                   help="time scale: 1 real time (default), 2 twice as fast, 0 as fast as possible")
    p.add_argument("--wait", default="10", metavar="S",
                   help="ZeroMQ: longest wait for a subscriber before sending [s] (default 10)")
    from tendoscope.cli.common import add_progress_arguments

    add_progress_arguments(p)
    return p


def run_replay(args) -> int:
    import os

    from tendoscope.cli.common import parse_floats, progress_bar
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.live.replay import replay
    from tendoscope.live.transport import parse_address

    addr = parse_address("to", args.to)
    (speed,) = parse_floats("speed", args.speed, n=1, nonneg=True)
    (wait,) = parse_floats("wait", args.wait, n=1, unit="s", nonneg=True)
    path = example_path("recording") if args.run == "example" else args.run
    bar = progress_bar(args, f"replay {os.path.basename(path)}")
    try:
        r = replay(path, addr, speed=speed, wait_s=wait, progress=bar)
    finally:
        if bar:
            bar.close()
    if addr.kind != "stdio":
        print(f"replay: {r['messages']} messages in {r['duration_s']:.3f} s "
              f"(at most {r['late_max_s'] * 1e3:.2f} ms behind schedule"
              + (f", {r['dropped']} dropped: subscriber too slow" if r["dropped"] else "") + ")",
              file=sys.stderr)
    return 0
