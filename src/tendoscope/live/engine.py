"""The live estimation loop: messages in, one estimate out per accepted actuator sample.

:class:`LiveEstimator` takes messages (CSV lines of the recording format, header first, or
JSON objects ``{"t": s, "y": [m, ...], "u": [N, ...]}`` -- ``"T"`` for tensions instead of
``"u"``, optional ``"tip": [x, y, z]`` m) and runs the same observer as ``tendoscope
estimate`` (:func:`tendoscope.estimation.setup.build_observer`: same initial state,
weights and discretisation), so that on the same samples the estimates are the same to
floating-point round-off.

Output record per estimate (one JSON line on stdout / one ZeroMQ message)::

    {"t": s, "q": [...], "qdot": [...], "tip": [x, y, z] m (base frame),
     "status": "ok" | "gain_fallback" | "no_gain" | "diverged" | "reset",
     "latency_us": arrival of the sample -> estimate ready to be written [us]}

plus ``"load"`` when the estimator estimates loads (its estimate has a ``load``
attribute). ``status`` ``"reset"`` marks the first estimate after a gap (below).

Rules for bad and late samples (counted in :class:`LiveStats`, never fatal):

- a row the recording format would reject or skip (see :mod:`tendoscope.live.rows`) is
  skipped as ``bad``; a force within the load-cell tolerance above zero is read as zero,
  as in a file;
- a time equal to the last accepted sample's is a ``duplicate``, an earlier one
  ``out_of_order`` (a late packet): skipped;
- a gap longer than ``max_gap`` (default :data:`DEFAULT_MAX_GAP`) since the last accepted
  sample: the observer is restarted *from its current estimate* at the new sample (the
  readings over the gap are unknown, so no first-order hold is drawn across it), a warning
  is printed and the gap counted in ``resets``;
- a mocap-only row (actuator cells empty, tip filled) is ground truth: counted in
  ``mocap``, passed to the viewer, not estimated.
"""

from __future__ import annotations

import json
import math
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError
from tendoscope.live import DEFAULT_MAX_GAP
from tendoscope.live.rows import (
    SKIP_BAD,
    SKIP_REASONS,
    Layout,
    Limits,
    check_row,
    finite,
    json_cells,
    parse_message,
)

STATUS_RESET = "reset"


@dataclass
class LiveStats:
    """Counts and latencies of a live run (latencies in microseconds)."""

    samples: int = 0
    mocap: int = 0
    skipped: dict = field(default_factory=lambda: {r: 0 for r in SKIP_REASONS})
    resets: int = 0
    clipped_forces: int = 0
    non_finite: int = 0
    latency_us: list = field(default_factory=list)
    messages: list = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)

    @property
    def skipped_total(self) -> int:
        return sum(self.skipped.values())

    def percentile(self, p: float) -> float | None:
        return float(np.percentile(self.latency_us, p)) if self.latency_us else None

    def summary(self) -> dict:
        lat = self.latency_us
        return {"samples": self.samples, "skipped": self.skipped_total, **{f"skipped_{k}": v for k, v in
                self.skipped.items()}, "resets": self.resets, "mocap": self.mocap,
                "clipped_forces": self.clipped_forces, "non_finite": self.non_finite,
                "latency_p50_us": self.percentile(50), "latency_p99_us": self.percentile(99),
                "latency_max_us": float(max(lat)) if lat else None,
                "wall_time_s": time.perf_counter() - self.started}

    def summary_line(self) -> str:
        s = self.summary()

        def us(v):
            return "n/a" if v is None else f"{v:.0f} us"

        sk = ", ".join(f"{v} {k.replace('_', '-')}" for k, v in self.skipped.items() if v)
        return (f"live: {s['samples']} samples, {s['skipped']} skipped{f' ({sk})' if sk else ''}, "
                f"{s['resets']} gap resets, {s['mocap']} mocap"
                + (f", {s['non_finite']} NON-FINITE or diverged estimates" if s["non_finite"] else "")
                + f"; latency p50 {us(s['latency_p50_us'])}, "
                f"p99 {us(s['latency_p99_us'])}, max {us(s['latency_max_us'])}")


class LiveEstimator:
    """Estimate from a stream of messages for ``model``.

    ``observer_options``: an :class:`~tendoscope.estimation.setup.ObserverSettings` without
    model settings (:meth:`~tendoscope.estimation.setup.ObserverSettings.estimator_only`), or
    its fields as a dict (``Q``, ``R``, ``alpha``, ``x0``, ``substeps``, ``estimator``, ...);
    the observer is built by :func:`~tendoscope.estimation.setup.build_observer`.
    ``layout``: the CSV column layout if known in advance (stdin reads it from the header
    line; sockets use :meth:`Layout.default` until a header message arrives).
    ``on_estimate(record, estimate)`` and ``on_mocap(t, tip)`` are called for each output
    (the viewer uses them). ``sensors``: the recording columns of the observer's measurement
    beyond ``y1..yn`` (:attr:`Measurement.columns <tendoscope.model.measurement.Measurement>`),
    read into each sample after the tendon lengths.
    """

    def __init__(self, model, observer_options=None, max_gap: float = DEFAULT_MAX_GAP,
                 layout: Layout | None = None, warn=None, sensors=()):
        if not (isinstance(max_gap, int | float) and max_gap > 0 and math.isfinite(max_gap)):
            raise InputError("max_gap", max_gap, "a time > 0 [s]")
        from tendoscope.estimation.setup import ObserverSettings

        self.model = model
        self.settings = observer_options if isinstance(observer_options, ObserverSettings) \
            else ObserverSettings.from_options(**(observer_options or {}))
        self.max_gap = float(max_gap)
        self.layout = layout
        self.sensors = tuple(sensors)
        self.default_layout = Layout.default(model.n_a, self.sensors)
        self.limits = Limits.for_length(model.L)
        self.stats = LiveStats()
        self.observer = None
        self.t_last = -math.inf
        self.ended = False
        self.on_estimate = None
        self.on_mocap = None
        self._warn = warn or (lambda m: print(f"tendoscope: warning: {m}", file=sys.stderr))
        self._n_msg = 0
        self._last_x = None

    # ------------------------------------------------------------------ observer

    def _start(self, u0):
        from tendoscope.estimation.setup import build_observer

        obs = build_observer(self.model.robot, self.settings, u_a0=u0, model=self.model)
        self.observer, self.observer_record = obs.estimator, obs.record
        self.observer.warmup()
        self.model.tip(np.zeros(self.model.n))   # compile the output path too

    def warmup(self, u0=None) -> None:
        """Build the observer and compile its kernels before the first sample arrives
        (only possible when the initial state does not need the first sample)."""
        if self.observer is None and self.settings.x0 == "straight":
            self._start(np.zeros(self.model.n_a) if u0 is None else u0)

    # ------------------------------------------------------------------ messages

    def header(self, cells, where="stream header") -> None:
        """Use the columns of a recording header from now on."""
        self.layout = Layout.from_header(cells, self.model.n_a, where, self.sensors)

    def handle(self, text: str, arrival: float | None = None):
        """Take one message; returns the output record (a dict) for an estimate, else
        ``None``. ``arrival``: its ``time.perf_counter()`` on reception."""
        arrival = time.perf_counter() if arrival is None else arrival
        self._n_msg += 1
        where = f"message {self._n_msg}"
        kind, payload = parse_message(text)
        if kind in ("empty", "comment"):
            return None
        if kind == "json":
            if isinstance(payload, dict) and payload.get("end") is True:
                self.ended = True
                return None
            cells = json_cells(payload, self.default_layout)
            layout = self.default_layout
            if cells is None:
                return self._skip(SKIP_BAD, f"{where}: not a sample message {{\"t\", \"y\", \"u\"}}")
        elif kind == "csv":
            if payload and payload[0] == "t":
                self.header(payload, f"{where} (header)")
                return None
            cells, layout = payload, self.layout or self.default_layout
        else:
            return self._skip(SKIP_BAD, f"{where}: malformed JSON")
        return self.sample(layout, cells, where, arrival)

    def sample(self, layout, cells, where, arrival):
        s, skip = check_row(layout, cells, where, self.t_last, self.limits)
        if skip is not None:
            return self._skip(*skip)
        if s.y is None:
            self.stats.mocap += 1
            if self.on_mocap:
                self.on_mocap(s.t, s.tip)
            return None
        self.stats.clipped_forces += s.clipped
        status = None
        if self.observer is None:
            self._start(s.u)
        elif s.t - self.t_last > self.max_gap and math.isfinite(self.t_last):
            gap = s.t - self.t_last
            self.observer.reset(self._last_x)
            self.stats.resets += 1
            status = STATUS_RESET
            self._warn(f"{where}: gap of {gap:.4g} s > {self.max_gap:g} s after t = {self.t_last:.6g} s: "
                       "observer restarted from its current estimate")
        self.t_last = s.t
        with warnings.catch_warnings(record=True) as wl:
            warnings.simplefilter("always", RuntimeWarning)
            est = self.observer.update(s.t, s.y, s.u)
        self._last_x = est.x
        for w in wl:
            self._warn(str(w.message))
        tip = est.tip_position()
        lat = (time.perf_counter() - arrival) * 1e6
        rec = {"t": est.t, "q": est.q.tolist(), "qdot": est.qdot.tolist(), "tip": tip.tolist(),
               "status": status or est.status, "latency_us": round(lat, 1)}
        load = getattr(est, "load", None)
        if load is not None:   # a LoadEstimate (tendoscope.estimation.load) or a plain sequence
            rec["load"] = np.asarray(getattr(load, "values", load), dtype=float).tolist()
        self.stats.samples += 1
        self.stats.latency_us.append(lat)
        if est.status == "diverged" or not (finite(rec["q"]) and finite(rec["qdot"]) and finite(rec["tip"])):
            self.stats.non_finite += 1
        if self.on_estimate:
            self.on_estimate(rec, est, s)
        return rec

    def _skip(self, reason, message):
        self.stats.skipped[reason] += 1
        self.stats.messages.append(message)
        if self.stats.skipped[reason] <= 3:
            self._warn(f"skipped ({reason.replace('_', '-')}): {message}")
        return None


# --------------------------------------------------------------------------- output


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
    n = model.n
    return ["# tendoscope estimates v1 (live)", f"# robot: {model.robot.name}",
            f"# basis: {model.basis.spec} ({n} DoF)",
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
    handler may raise ``KeyboardInterrupt`` (never inside compiled code)."""

    def __init__(self):
        self.requested = False
        self.waiting = False


def run_stream(live: LiveEstimator, source, sink, csv: bool = False, idle_timeout: float | None = None,
               max_samples: int | None = None, stop: StopRequest | None = None) -> LiveStats:
    """Feed ``source`` into ``live`` and write each estimate to ``sink`` (JSON lines, or
    CSV rows with ``csv``) until EOF, the end message, ``idle_timeout`` seconds [s] without
    a message, ``max_samples`` estimates, Ctrl-C, or ``stop.requested``."""
    stop = StopRequest() if stop is None else stop
    if csv:
        for h in csv_header(live.model):
            sink.send(h)
    live.warmup()
    last = time.perf_counter()
    try:
        while not live.ended and not stop.requested:
            try:
                stop.waiting = True
                text, arrival = source.receive()
            except EOFError:
                break
            finally:
                stop.waiting = False
            if text is None:
                if idle_timeout is not None and arrival - last > idle_timeout:
                    break
                continue
            last = arrival
            for line in text.splitlines() or [""]:
                rec = live.handle(line, arrival)
                if rec is not None:
                    sink.send(csv_line(rec) if csv else json_line(rec))
                    if max_samples is not None and live.stats.samples >= max_samples:
                        live.ended = True
                        break
    except KeyboardInterrupt:
        pass
    return live.stats
