"""Live estimation and replay: the streamed estimates equal the batch estimates of
`tendoscope estimate` (estimate_recording) on the same samples, through stdin, UDP and
ZeroMQ on loopback; bad, duplicate, late and dropped samples are counted and skipped as
documented in tendoscope.live.engine. Every socket has a timeout; runs are bounded."""

import io
import json
import os
import socket
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.experiment.evaluation import estimate_recording
from tendoscope.experiment.recording import load_recording
from tendoscope.experiment.synthetic import example_path
from tendoscope.live.engine import LiveEstimator, read_preamble, run_stream
from tendoscope.live.replay import replay
from tendoscope.live.rows import Layout
from tendoscope.live.transport import LineSink, LineSource, UdpSource, ZmqSource, parse_address
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import resolve_robot

ROBOT = example_path("identified")
BASIS = "ky=3,ex=0"
N_ROWS = 181   # the first 1.0 s of the example: 101 actuator rows + their 90 Hz mocap rows


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """The first second of the shipped example recording, its text unchanged."""
    lines = open(example_path("recording"), encoding="utf-8").read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    p = tmp_path_factory.mktemp("live") / "short.csv"
    p.write_text("\n".join(lines[:head + 1 + N_ROWS]) + "\n")
    return str(p)


@pytest.fixture(scope="module")
def model():
    robot = resolve_robot(ROBOT)
    return GVSModel(robot, BASIS, Loads(gravity=(0.0, 0.0, -9.81)))


def batch(path, model):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = load_recording(path, model.n_a, robot_length=model.L)
        return estimate_recording(rec, model)


def collect(live):
    out = []
    live.on_estimate = lambda rec, est, s: out.append(rec)
    return out


class ListSink:
    def __init__(self):
        self.lines = []

    def send(self, text):
        self.lines.append(text)

    def close(self):
        pass


def assert_same(records, report, rel=0.0):
    """Live records equal the batch estimate: to the last bits in one process; across two
    processes (``rel`` given) to round-off relative to each array's largest value, since the
    BLAS kernels a process picks may sum in another order (seen in CI: about 1e-11 of the
    largest value after 100 samples)."""
    assert len(records) == report.samples
    t = np.array([r["t"] for r in records])
    q = np.array([r["q"] for r in records])
    qd = np.array([r["qdot"] for r in records])
    tip = np.array([r["tip"] for r in records])
    np.testing.assert_array_equal(t, report.t)
    for got, want, floor in ((q, report.q, 1e-12), (qd, report.qdot, 1e-10), (tip, report.tip, 1e-12)):
        np.testing.assert_allclose(got, want, rtol=0, atol=max(floor, rel * np.abs(want).max()))


def free_port(kind=socket.SOCK_DGRAM):
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def live_thread(model, source, **kw):
    live = LiveEstimator(model)
    recs = collect(live)
    live.warmup()
    th = threading.Thread(target=run_stream, args=(live, source, ListSink()),
                          kwargs={"idle_timeout": 5.0, **kw}, daemon=True)
    th.start()
    return live, recs, th


# --------------------------------------------------------------------------- equality


def test_stdin_replay_equals_batch(short, model):
    text = io.StringIO()
    replay(short, parse_address("to", "-"), speed=0, stdout=text)
    text.seek(0)
    src = LineSource(text)
    meta, header = read_preamble(src)
    assert meta["gravity"] == "0, 0, -9.81"
    live = LiveEstimator(model, layout=Layout.from_header(header, 1))
    sink = ListSink()
    stats = run_stream(live, src, sink)
    recs = [json.loads(s) for s in sink.lines]
    report = batch(short, model)
    assert_same(recs, report)
    rec = report.recording
    assert stats.samples == 101 == rec.n_samples
    assert stats.mocap == np.sum(~np.isin(rec.mocap_t, rec.t)) > 50   # mocap-only rows
    assert stats.skipped_total == 0 and stats.resets == 0
    assert all(r["latency_us"] > 0 for r in recs)


def test_cli_pipe_replay_into_live(short, tmp_path):
    """Two processes, a real pipe: `tendoscope replay RUN --to - | tendoscope live`, and the
    CSV output (full precision) equals the batch estimate."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = tmp_path / "live.csv"
    cmd = (f"{sys.executable} -m tendoscope replay {short} --speed 0 | {sys.executable} -m tendoscope "
           f"live --robot {ROBOT} --basis {BASIS} --output {out}")
    r = subprocess.run(cmd, shell=True, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "live: 101 samples, 0 skipped" in r.stderr and "p99" in r.stderr
    lines = [s for s in out.read_text().splitlines() if not s.startswith("#")]
    head = lines[0].split(",")
    assert head[:2] == ["t", "status"] and head[-1] == "latency_us"
    rows = [s.split(",") for s in lines[1:]]
    m = GVSModel(resolve_robot(ROBOT), BASIS, Loads(gravity=(0, 0, -9.81)))
    recs = [{"t": float(c[0]), "q": [float(v) for v in c[2:2 + m.n]],
             "qdot": [float(v) for v in c[2 + m.n:2 + 2 * m.n]],
             "tip": [float(v) for v in c[2 + 2 * m.n:5 + 2 * m.n]]} for c in rows]
    assert_same(recs, batch(short, m), rel=1e-9)
    # the live CSV is an estimates file for `tendoscope view`
    from tendoscope.experiment.evaluation import read_estimates

    meta, t, q, _, status = read_estimates(out)
    assert meta["basis"] == BASIS and status[0] == "ok"
    np.testing.assert_array_equal(q, [r["q"] for r in recs])
    # an existing output is never clobbered without --overwrite (checked before reading)
    before = out.read_text()
    assert main(["live", "--robot", ROBOT, "--output", str(out)]) == 2
    assert out.read_text() == before


def test_udp_replay_equals_batch(short, model):
    port = free_port()
    src = UdpSource(parse_address("input", f"udp://127.0.0.1:{port}"))
    try:
        live, recs, th = live_thread(model, src)
        replay(short, parse_address("to", f"udp://127.0.0.1:{port}"), speed=0)
        th.join(timeout=60)
        assert not th.is_alive() and live.ended   # stopped on the end message
    finally:
        src.close()
    assert_same(recs, batch(short, model))


def test_zmq_replay_equals_batch(short, model):
    pytest.importorskip("zmq")
    port = free_port(socket.SOCK_STREAM)
    src = ZmqSource(parse_address("input", f"zmq+tcp://127.0.0.1:{port}"))
    try:
        live, recs, th = live_thread(model, src)
        replay(short, parse_address("to", f"zmq+tcp://127.0.0.1:{port}"), speed=0, wait_s=10)
        th.join(timeout=60)
        assert not th.is_alive() and live.ended
    finally:
        src.close()
    assert_same(recs, batch(short, model))


def test_zmq_output_publishes_the_estimates(short, model):
    zmq = pytest.importorskip("zmq")
    from tendoscope.live.transport import ZmqSink

    port = free_port(socket.SOCK_STREAM)
    sink = ZmqSink(parse_address("output", f"zmq+tcp://127.0.0.1:{port}"), xpub=True)
    sub = zmq.Context.instance().socket(zmq.SUB)
    sub.setsockopt(zmq.LINGER, 0)
    sub.setsockopt_string(zmq.SUBSCRIBE, "")
    sub.connect(f"tcp://127.0.0.1:{port}")
    try:
        assert sink.wait_subscriber(10)
        live = LiveEstimator(model)
        for i, line in enumerate(open(short).read().splitlines()):
            if not line.startswith("#") and not line.startswith("t,"):
                rec = live.handle(line)
                if rec is not None:
                    from tendoscope.live.engine import json_line

                    sink.send(json_line(rec))
            if i > 40:
                break
        got = []
        while sub.poll(2000):
            got.append(json.loads(sub.recv()))
            if len(got) == live.stats.samples:
                break
    finally:
        sub.close()
        sink.close()
    assert len(got) == live.stats.samples > 10
    assert set(got[0]) == {"t", "q", "qdot", "tip", "status", "latency_us"}


# --------------------------------------------------------------------------- bad samples


def msg(t, y=-1e-5, u=-0.2, **extra):
    return json.dumps({"t": t, "y": [y], "u": [u], **extra})


def test_bad_late_duplicate_and_dropped_samples_are_counted(model, tmp_path):
    """Accepted samples give exactly the batch estimate of a file holding just them; each
    rejected one is counted under its reason; a gap over max_gap restarts the observer."""
    good = [(k * 0.01, -1e-5 * k, -0.05 * k) for k in range(12)]
    stream = [msg(*good[0]), msg(*good[1]),
              msg(*good[1]),                              # duplicate
              msg(*good[2]), msg(*good[4]),               # good[3] dropped (0.02 s < max_gap)
              msg(*good[3]),                              # ... then arrives late: out of order
              msg(0.045, u=0.3),                          # pushing force: bad
              json.dumps({"t": 0.047, "y": ["nan"], "u": [-0.1]}),   # not finite: bad
              json.dumps({"t": 0.048, "y": [1e-5, 2e-5], "u": [-0.1]}),  # wrong count: bad
              "{not json",                                # malformed: bad
              msg(*good[5]), msg(*good[6]),
              msg(0.065, u=0.01),                          # within the load-cell noise: read as 0
              msg(0.065, u=0.01),                          # duplicate
              json.dumps({"t": 0.07, "tip": [0.25, 0.0, -0.01]}),  # mocap only
              msg(*good[7]), msg(*good[8])]
    warned = []
    live = LiveEstimator(model, warn=warned.append)
    recs = [r for r in (live.handle(s) for s in stream) if r is not None]
    s = live.stats
    assert s.skipped == {"bad": 4, "duplicate": 2, "out_of_order": 1, "clock_jump": 0, "other_sender": 0}
    assert s.samples == 9 and s.mocap == 1 and s.resets == 0 and s.clipped_forces == 1
    kept = [good[0], good[1], good[2], good[4], good[5], good[6], (0.065, -1e-5, 0.0), good[7], good[8]]
    rec_csv = tmp_path / "kept.csv"
    rec_csv.write_text("t,y1,u1\n" + "".join(f"{t!r},{y!r},{u!r}\n" for t, y, u in sorted(kept)))
    assert_same(recs, batch(str(rec_csv), model))
    assert any("duplicate" in w for w in warned) and any("out-of-order" in w for w in warned)

    # a gap over max_gap: restart from the current estimate, status "reset", warned
    q_before = np.array(recs[-1]["q"])
    r = live.handle(msg(0.08 + 0.5, -8e-5, -0.4))
    assert r["status"] == "reset" and live.stats.resets == 1
    np.testing.assert_array_equal(r["q"], q_before)
    assert any("gap of 0.5 s" in w for w in warned)
    r2 = live.handle(msg(0.59, -8e-5, -0.4))
    assert r2["status"] == "ok" and not np.array_equal(r2["q"], q_before)


def test_bad_udp_packets_are_counted(model):
    """The same rules over a real socket: duplicate and late datagrams, a CSV line
    message after a header message, an end message."""
    port = free_port()
    src = UdpSource(parse_address("input", f"udp://127.0.0.1:{port}"))
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        live, recs, th = live_thread(model, src)
        for m in [msg(0.0), msg(0.01), msg(0.01), msg(0.03), msg(0.02), "t,T1,y1", "0.04,0.2,-1e-5",
                  "0.05,-0.3,-1e-5", '{"end": true}']:
            out.sendto(m.encode(), ("127.0.0.1", port))
        th.join(timeout=30)
    finally:
        out.close()
        src.close()
    assert live.ended
    assert live.stats.samples == 4
    assert live.stats.skipped == {"bad": 1, "duplicate": 1, "out_of_order": 1, "clock_jump": 0, "other_sender": 0}   # T = -0.3 N: bad
    assert recs[-1]["t"] == 0.04


# --------------------------------------------------------------------------- CLI errors


@pytest.mark.parametrize("argv, field", [
    (["live", "--robot", "prototype", "--input", "tcp://x:1"], "input"),
    (["live", "--robot", "prototype", "--input", "udp://127.0.0.1:0"], "input"),
    (["live", "--robot", "prototype", "--output", "udp://127.0.0.1:9"], "output"),
    (["live", "--robot", "prototype", "--max-gap", "-1", "--input", "udp://127.0.0.1:1"], "max_gap"),
    (["live", "--robot", "prototype", "--estimator", "kalman", "--input", "udp://127.0.0.1:1"], "estimator"),
    (["replay", "example", "--speed", "-1"], "speed"),
    (["replay", "nofile.csv"], "recording"),
])
def test_cli_errors_are_one_line(argv, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"tendoscope: error: {field}"), err


def test_live_stdin_without_header_is_an_error(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.StringIO("0.0,1e-5,-0.2\n"))
    assert main(["live", "--robot", "prototype"]) == 2
    assert "header" in capsys.readouterr().err


def test_line_sink_flushes():
    buf = io.StringIO()
    LineSink(buf).send("x")
    assert buf.getvalue() == "x\n"


def test_registered_estimator_plugs_in_with_loads_and_non_finite_exits_1(monkeypatch, capsys):
    """A third-party estimator registered by name runs in `live --estimator`; its `load`
    is passed on; a non-finite estimate is a divergence: the record carries the restarted
    (straight, at rest, zero load) state with the status "diverged", never the NaN, and
    the exit code is 1."""
    from dataclasses import dataclass

    from tendoscope.estimation import registry
    from tendoscope.estimation.base import Estimate, Estimator

    @dataclass
    class LoadEstimate(Estimate):
        load: tuple = (0.0,)

    class Fake(Estimator):
        name = "fake"

        def __init__(self, model, x0, **_):
            super().__init__(model)
            self.k = 0

        def reset(self, x0=None, t0=None):
            self.k = 0

        def update(self, t, y_a, u_a, u_e=None):
            self.k += 1
            q = np.full(self.model.n, np.nan if self.k == 3 else 0.0)
            return LoadEstimate(t, q, np.zeros(self.model.n), "ok", "", self.model, (0.1 * self.k,))

    monkeypatch.setitem(registry.ESTIMATORS, "fake", Fake)
    monkeypatch.setattr(sys, "stdin", io.StringIO("t,y1,u1\n0,0,-0.1\n0.01,0,-0.1\n0.02,0,-0.1\n0.03,0,-0.1\n"))
    assert main(["live", "--robot", "prototype", "--estimator", "fake", "--json"]) == 1
    cap = capsys.readouterr()
    recs = [json.loads(s) for s in cap.out.splitlines()]
    assert [r["load"][0] for r in recs] == pytest.approx([0.1, 0.2, 0.0, 0.1])   # reset after #3
    assert [r["status"] for r in recs] == ["ok", "ok", "diverged", "ok"]
    assert recs[2]["q"][0] == 0.0 and recs[2]["tip"] == pytest.approx([0.25, 0, 0], abs=1e-9)
    summary = json.loads(cap.err.strip().splitlines()[-1])
    assert summary["non_finite"] == 1 and summary["diverged"] == 1 and summary["samples"] == 4
    assert "observer diverged" in cap.err


def test_ctrl_c_prints_the_summary(tmp_path):
    """SIGINT while waiting on a UDP socket (in a process started with SIGINT ignored, as a
    background job is): the run ends cleanly with the summary line and exit code 130 (the
    README's promise for Ctrl-C); the ready line came first."""
    import select
    import signal

    port = free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen([sys.executable, "-m", "tendoscope", "live", "--robot", "prototype",
                             "--input", f"udp://127.0.0.1:{port}"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, bufsize=0,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))  # as a background job
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    data = b""
    try:
        k = 0
        deadline = time.monotonic() + 120
        while data.count(b"\n") < 3 and time.monotonic() < deadline:   # until it is up and estimating
            out.sendto(msg(0.01 * k).encode(), ("127.0.0.1", port))
            k += 1
            if select.select([proc.stdout], [], [], 0.2)[0]:
                data += os.read(proc.stdout.fileno(), 65536)
        assert data.count(b"\n") >= 3
        proc.send_signal(signal.SIGINT)
        rest, err = proc.communicate(timeout=30)
        err = err.decode()
    finally:
        out.close()
        if proc.poll() is None:
            proc.kill()
    n = (data + rest).count(b"\n")
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert f"live: {n} samples, 0 skipped" in lines[-2] and lines[-1] == "tendoscope: interrupted"
    assert "live: ready" in lines[0]


# --------------------------------------------------------------------------- untrusted input (issue 20)


def test_hostile_messages_are_counted_and_skipped_never_fatal(model):
    """Each message that used to end a run (RecursionError, OverflowError, exit 2) is one
    counted `bad` skip; the good samples around them are estimated."""
    deep = "[" * 2000 + "]" * 2000                       # 4 KB deeply nested datagram
    hostile = [deep, '{"t": ' + deep + "}", '{"t": 0.015, "y": [' + "9" * 400 + '], "u": [-0.1]}',
               "t,foo",                                  # a bad header message
               msg(0.025, u=-1e9),                       # beyond the force limit of tendoscope.limits
               msg(0.027, y=1e300), "x" * 70_000, '{"t": 1e999, "y": [0], "u": [0]}',
               '{"t": 0.03, "y": [0], "u": [0], "seq": -1}', '{"t": 0.03, "y": [0], "u": [0], "sent": "x"}',
               "\x00" * 100, '{"t": NaN, "y": [0], "u": [0]}', '{"t": [1], "y": {"a": 1}, "u": 3}']
    warned = []
    live = LiveEstimator(model, warn=warned.append)
    good = [msg(0.01 * k) for k in range(5)]
    recs = [live.handle(s) for s in good[:2] + hostile + good[2:]]
    assert sum(r is not None for r in recs) == 5 and live.stats.samples == 5
    assert live.stats.skipped["bad"] == len(hostile)
    assert any("nested" in w for w in warned) and any("characters" in w for w in warned)
    assert any("counted only" in w for w in warned) and len(warned) < 10   # warnings bounded too
    assert live.layout is None                          # the bad header was not taken
    warned.clear()
    live = LiveEstimator(model, warn=warned.append)
    assert live.handle(msg(0.0, u=-1e9)) is None
    assert "force within 10000 N" in warned[0]   # the recording loader's own force check


def test_divergence_is_a_status_and_the_observer_restarts(model):
    """Readings inside the limits that drive the observer away (u = -3000 N, y = -0.02 m):
    never a traceback, never an implausible q marked ok."""
    warned = []
    live = LiveEstimator(model, warn=warned.append)
    recs = [live.handle(msg(0.01 * k, y=-0.02, u=-3000.0)) for k in range(40)]
    assert all(r is not None for r in recs)
    for r in recs:
        assert r["status"] in ("ok", "gain_fallback", "no_gain", "reset", "diverged")
        assert live.plausible(r["q"]), r
    assert live.stats.diverged >= 1 and any(r["status"] == "diverged" for r in recs)
    assert any("observer diverged" in w for w in warned)
    rec = live.handle(msg(0.41))   # plausible readings again: estimates go on
    assert rec is not None and live.plausible(rec["q"])


def test_clock_jumps_resynchronise(model):
    """One wild stamp (t = 1e300) changes nothing; a sender restarting its clock at 0 is
    followed after RESYNC_SAMPLES agreeing samples, with a warning and a count."""
    from tendoscope.live import RESYNC_SAMPLES

    warned = []
    live = LiveEstimator(model, warn=warned.append)
    ts = [1.0 + 0.01 * k for k in range(5)] + [1e300] + [1.05 + 0.01 * k for k in range(3)]
    recs = [live.handle(msg(t)) for t in ts]
    assert sum(r is not None for r in recs) == 8 and live.stats.skipped["clock_jump"] == 1
    assert live.stats.resyncs == 0
    restart = [0.01 * k for k in range(6)]                # the sender restarts at 0
    recs = [live.handle(msg(t)) for t in restart]
    assert [r is None for r in recs] == [True] * (RESYNC_SAMPLES - 1) + [False] * (7 - RESYNC_SAMPLES)
    assert recs[RESYNC_SAMPLES - 1]["status"] == "reset" and live.stats.resyncs == 1
    assert live.stats.skipped["clock_jump"] == 1 + RESYNC_SAMPLES - 1
    assert any("resynchronised" in w for w in warned)
    assert live.handle(msg(0.045)) is None and live.stats.skipped["out_of_order"] == 1   # late: still late


def test_second_sender_is_skipped_with_one_warning(model):
    warned = []
    live = LiveEstimator(model, warn=warned.append)
    a, b = "127.0.0.1:1000", "127.0.0.1:2000"
    for k in range(6):
        live.handle(msg(0.01 * k), address=a)
        live.handle(msg(0.01 * k + 0.003), address=b)
        live.handle(msg(0.01 * k + 0.005, sender="other"), address=a)
    assert live.stats.samples == 6 and live.stats.skipped["other_sender"] == 12
    assert sum("second sender" in w for w in warned) == 3   # then counted only
    assert sum("counted only" in w for w in warned) == 1


def test_sequence_gaps_and_sender_latency(model):
    live = LiveEstimator(model, warn=lambda m: None)
    for k in (0, 1, 2, 5, 6, 10):
        rec = live.handle(msg(0.01 * k, seq=k, sent=time.time() - 0.5))
    assert live.stats.lost == 2 + 3
    assert rec["latency_us"] > 4e5   # measured from the sender's stamp: the 0.5 s counts
    s = live.stats.summary()
    assert s["latency_from"] == "sender" and s["processing_p99_us"] < s["latency_p50_us"]


def test_latency_histogram_percentiles():
    from tendoscope.live.stats import LatencyHistogram

    h = LatencyHistogram()
    rng = np.random.default_rng(0)
    x = rng.lognormal(4.0, 1.0, 20_000)
    for v in x:
        h.add(float(v))
    for p in (50, 99):
        assert h.percentile(p) == pytest.approx(np.percentile(x, p), rel=0.015)
    assert h.max == x.max() and h.count == len(x) and h.bins.nbytes < 32_000


def test_stdin_line_cap_discards_overlong_lines():
    big = io.StringIO("a" * 300_000 + "\nnext\n")
    src = LineSource(big)
    line, _ = src.receive()
    assert len(line) == 65_537
    assert [src.receive()[0] for _ in range(5)] == [None] * 4 + ["next\n"]   # the rest dropped


def test_idle_timeout_counts_from_the_last_sample(model):
    """A stream of junk keeps arriving: --idle-timeout still ends the run, counted from the
    last accepted sample, and the ready callback came first."""

    class Junk:
        def __init__(self):
            self.k = 0

        def receive(self):
            self.k += 1
            time.sleep(0.002)
            if self.k <= 3:
                return msg(0.01 * self.k), time.perf_counter()
            return "junk", time.perf_counter()

    events = []
    live = LiveEstimator(model, warn=lambda m: None)
    t0 = time.perf_counter()
    stats = run_stream(live, Junk(), ListSink(), idle_timeout=0.3, on_ready=lambda: events.append("ready"))
    assert events == ["ready"] and stats.samples == 3 and stats.skipped["bad"] > 10
    assert 0.3 <= time.perf_counter() - t0 < 30


def test_zmq_oversized_message_is_refused(model):
    """MAXMSGSIZE: a 100 kB message never reaches the parser (ZeroMQ drops the peer for
    good; the source sees it on the socket monitor and reconnects); the next normal message
    arrives."""
    zmq = pytest.importorskip("zmq")
    port = free_port(socket.SOCK_STREAM)
    pub = zmq.Context.instance().socket(zmq.PUB)
    pub.bind(f"tcp://127.0.0.1:{port}")
    src = ZmqSource(parse_address("input", f"zmq+tcp://127.0.0.1:{port}"))
    try:
        time.sleep(0.3)
        pub.send(b"x" * 100_000)
        got = []
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and "small" not in got:
            pub.send(b"small")
            text, _ = src.receive()
            if text is not None:
                got.append(text)
        assert "small" in got and all(len(g) < 65_537 for g in got)
        assert src.reconnects == 1
    finally:
        src.close()
        pub.close(0)


def test_stdin_tendon_std_is_taken_as_estimate_takes_it(short, model, tmp_path, monkeypatch, capsys):
    """A '# tendon_std:' comment in the stdin preamble sets the tendon readings' noise as it
    does for `tendoscope estimate` on the same file (it moves the EKF's estimate, so the
    comment is not ignored), and a --tendon-std on the command line wins over it, as there."""
    from tendoscope.estimation.setup import ObserverSettings

    lines = open(short, encoding="utf-8").read().splitlines()
    declared = tmp_path / "declared.csv"
    declared.write_text("\n".join([lines[0], "# tendon_std: 2.5e-3", *lines[1:]]) + "\n")

    def live(path, *extra):
        monkeypatch.setattr(sys, "stdin", io.StringIO(open(path, encoding="utf-8").read()))
        assert main(["live", "--robot", ROBOT, "--basis", BASIS, "--estimator", "ekf", *extra]) == 0
        return [json.loads(s) for s in capsys.readouterr().out.splitlines()]

    def estimate(path, **kw):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rec = load_recording(path, model.n_a, robot_length=model.L)
        return estimate_recording(rec, model, ObserverSettings(estimator="ekf", **kw))

    got = live(declared)
    assert_same(got, estimate(declared))
    plain = np.array([r["q"] for r in live(short)])
    assert np.abs(np.array([r["q"] for r in got]) - plain).max() > 1e-6     # the comment matters
    assert_same(live(declared, "--tendon-std", "1e-3"), estimate(declared, tendon_std=1e-3))
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([lines[0], "# tendon_std: -1", *lines[1:]]) + "\n")
    monkeypatch.setattr(sys, "stdin", io.StringIO(bad.read_text()))
    assert main(["live", "--robot", ROBOT, "--estimator", "ekf"]) == 2
    assert "metadata tendon_std" in capsys.readouterr().err
