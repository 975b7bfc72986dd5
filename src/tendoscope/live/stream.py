"""The ``tendoscope live`` loop around a :class:`~tendoscope.live.engine.LiveEstimator`:
:func:`run_stream` (messages from a source, estimates to a sink, until EOF, the end message,
an idle timeout, a sample count or a stop request), the output formats (:func:`json_line`,
:func:`csv_header`, :func:`csv_line`), the stdin preamble (:func:`read_preamble`) and
:class:`StopRequest` (the signal handlers' flag)."""

from __future__ import annotations

import json
import math
import time
from typing import TYPE_CHECKING

from tendoscope.errors import InputError
from tendoscope.live.rows import parse_message
from tendoscope.live.stats import LiveStats

if TYPE_CHECKING:
    from tendoscope.live.engine import LiveEstimator

def json_line(rec: dict) -> str:
    """One output record as a strict JSON line (non-finite numbers as ``null``)."""
    return json.dumps(_finite(rec), allow_nan=False, separators=(",", ":"))


def _finite(x):
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def csv_header(model) -> list[str]:
    """Header lines of a live estimates CSV: the columns of
    :func:`tendoscope.experiment.evaluation.write_estimates` (``t, status, q1..qn,
    qd1..qdn, tip_x, tip_y, tip_z``) plus ``latency_us``; numbers at full precision."""
    from tendoscope.experiment.estimates_file import redraw_lines

    n = model.n
    return ["# tendoscope estimates v1 (live)", f"# robot: {model.robot.name}",
            f"# basis: {model.basis.spec} ({n} DoF)", *redraw_lines(model),
            ",".join(["t", "status"] + [f"q{j + 1}" for j in range(n)] + [f"qd{j + 1}" for j in range(n)]
                     + ["tip_x", "tip_y", "tip_z", "latency_us"])]


def csv_line(rec: dict) -> str:
    vals = [rec["t"]] + rec["q"] + rec["qdot"] + rec["tip"]
    return ",".join([repr(float(vals[0])), rec["status"]] + [repr(float(v)) for v in vals[1:]]
                    + [f"{rec['latency_us']:.1f}"])


def read_preamble(source):
    """The recording format's comments and header line at the start of a line stream
    (stdin): ``(metadata, header cells)``, metadata the ``# key: value`` comments (keys
    lower-cased) as in :func:`tendoscope.experiment.recording.read_table`."""
    metadata = {}
    n_line = 0
    while True:
        try:
            text, _ = source.receive()
        except EOFError:
            raise InputError("stdin", "end of input", "the recording format's header line "
                             "(t, y1.., u1.. or T1..) first") from None
        if text is None:
            continue
        n_line += 1
        kind, payload = parse_message(text)
        if kind == "empty":
            continue
        if kind == "comment":
            key, sep, val = payload[1:].partition(":")
            if sep and key.strip():
                metadata[key.strip().lower()] = val.strip()
            continue
        if kind != "csv" or not payload or payload[0] != "t":
            raise InputError(f"stdin line {n_line}", text.strip()[:40],
                             "the recording format's header line (t, y1.., u1.. or T1..) first")
        return metadata, payload


class StopRequest:
    """A stop asked for by a signal handler: ``requested`` is polled by :func:`run_stream`
    between samples; ``waiting`` is true while the loop blocks on input, the only time a
    handler may raise ``KeyboardInterrupt`` (never inside compiled code); ``signal`` the
    number of the signal that asked (``None``: none)."""

    def __init__(self):
        self.requested = False
        self.waiting = False
        self.signal = None


def run_stream(live: LiveEstimator, source, sink, csv: bool = False, idle_timeout: float | None = None,
               max_samples: int | None = None, stop: StopRequest | None = None, on_ready=None) -> LiveStats:
    """Feed ``source`` into ``live`` and write each estimate to ``sink`` (JSON lines, or
    CSV rows with ``csv``) until EOF, the end message, ``idle_timeout`` seconds [s] without
    an accepted sample (counted from the last one, or from ready), ``max_samples``
    estimates, Ctrl-C, or ``stop.requested``. ``on_ready()`` is called once the observer is
    compiled and the source is listening. ``stats.interrupted`` is set on Ctrl-C."""
    from tendoscope.limits import MAX_LINE_CHARS

    stop = StopRequest() if stop is None else stop
    if csv:
        for h in csv_header(live.model):
            sink.send(h)
    live.warmup()
    if on_ready is not None:
        on_ready()
    stats = live.stats

    def accepted():
        return stats.samples + stats.mocap + live.held

    def send(recs):
        for rec in recs:
            sink.send(csv_line(rec) if csv else json_line(rec))
            if max_samples is not None and stats.samples >= max_samples:
                live.ended = True
                return True
        return False

    last = time.perf_counter()
    seen = accepted()
    try:
        while not live.ended and not stop.requested:
            try:
                stop.waiting = True
                text, arrival = source.receive()
            except EOFError:
                break
            finally:
                stop.waiting = False
            if seen != accepted():
                seen, last = accepted(), arrival
            elif idle_timeout is not None and arrival - last > idle_timeout:
                break
            if text is None:
                continue
            address = getattr(source, "last_address", None)
            lines = [text] if len(text) > MAX_LINE_CHARS else (text.splitlines() or [""])
            for line in lines:
                if send(live.feed(line, arrival, address)):
                    break
            if seen != accepted():
                seen, last = accepted(), time.perf_counter()
    except KeyboardInterrupt:   # Ctrl-C / SIGTERM while waiting for input
        stop.requested = True
        send(live.finish())   # the held samples are estimated, as at the end of the stream
    else:
        send(live.finish())   # samples still held at the end (a stream shorter than the head)
    finally:
        drops = getattr(source, "kernel_drops", None)
        d = drops() if drops is not None else None
        stats.os_dropped = getattr(source, "dropped", None) if d is None else max(d, source.dropped or 0)
        stats.reconnects = getattr(source, "reconnects", 0)
    if stop.requested:
        stats.interrupted = stop.signal or 2
    return stats
