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

Rules for bad and late samples (counted in :class:`~tendoscope.live.stats.LiveStats`,
never fatal: no message can end the run):

- a message that cannot be read (too long, too deeply nested, a too long number, malformed
  JSON, a bad CSV header line: see :mod:`tendoscope.live.rows`) or a row the recording
  format would reject or skip (bad cells, mm-sized values, forces beyond the range of
  :mod:`tendoscope.limits`, pushing forces) is skipped as ``bad``; a force within the
  load-cell tolerance above zero is read as zero, as in a file. Any exception while reading
  one message is caught and counted as ``bad``;
- a time equal to the last accepted sample's is a ``duplicate``, an earlier one by at most
  ``max_gap`` ``out_of_order`` (a late packet): skipped;
- a gap longer than ``max_gap`` (default :data:`DEFAULT_MAX_GAP`) since the last accepted
  sample: the observer is restarted *from its current estimate* at the new sample (the
  readings over the gap are unknown, so no first-order hold is drawn across it), a warning
  is printed and the gap counted in ``resets``;
- **clock jumps**: a sample more than ``max_gap`` *before* the last accepted one, or more
  than :data:`CLOCK_JUMP_FACTOR` x ``max_gap`` after it, is not trusted alone (skipped as
  ``clock_jump``): one wild time stamp (``t = 1e300``) changes nothing. When
  :data:`RESYNC_SAMPLES` such samples in a row agree with each other (increasing, spaced by
  at most ``max_gap``) -- a sender that restarted its clock, or a real pause longer than the
  jump threshold -- the stream is **resynchronised** on them: a warning, ``resyncs``
  counted, the observer restarted from its current estimate at the new clock (status
  ``reset``);
- **several senders**: the first sender of an accepted sample is kept (its UDP source
  address, and its ``"sender"`` id when the messages carry one); messages from any other
  are skipped as ``other_sender``, with one warning;
- **divergence**: an update that raises (e.g. ``LinAlgError``), or gives a non-finite or
  implausible state (a strain beyond :data:`DIVERGENCE_STRAIN` anywhere on the rod: a
  surface bending strain ``r |kappa|`` or a stretch/shear over 100 % is not a rod), is
  reported with the status ``diverged`` and the observer restarted straight and at rest
  at that sample, with a warning; the record then carries that safe state, never the
  divergent numbers. Counted in ``diverged`` (the run exits 1);
- ``x0 = "statics"`` whose statics do not converge under the first forces: the observer
  starts straight and at rest, with one warning naming the forces and the residual, counted
  in ``statics_failed`` (``tendoscope estimate`` on a file refuses instead);
- ``"seq"`` numbers (optional) that skip values count the missing messages as ``lost``;
- a mocap-only row (actuator cells empty, tip filled) is ground truth: counted in
  ``mocap``, passed to the viewer, not estimated;
- a ``# key: value`` comment that changes an estimate (:data:`~tendoscope.experiment.recording_types.OBSERVER_METADATA`)
  arriving as a message, after the preamble, is ignored with one warning naming it: as in a
  file, only the comments before the header line are settings.

**Settings of the preamble.** The observer is built as ``tendoscope estimate`` builds it for
a recording (:func:`~tendoscope.estimation.setup.build_observer` given a
:class:`~tendoscope.experiment.recording_types.RecordingHead`): the ``metadata`` (a stdin
preamble's ``# key: value`` comments, :func:`read_preamble`) set the tendons' noise
(``# tendon_std:``, unless the settings' ``tendon_std`` is given) and the base sensor's
sign, tension feed-through and noise (``# base_wrench_sign:``, ``# tension_feedthrough:``,
``# base_wrench_std:``), and with the base wrench among the sensors the sensor's offset is
estimated from the first :data:`~tendoscope.setups.sensors.BIAS_SAMPLES` samples (the robot
at rest), as from a recording's first rows. Those samples are **held** until the last of them
(or the end of the stream, Ctrl-C or SIGTERM) arrives; then the observer is built and runs over them, and their
estimates come out at once (their latency includes the wait). The estimates are then the
batch estimates of the same samples.
"""

from __future__ import annotations

import math
import sys
import time
import warnings

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording_types import OBSERVER_METADATA
from tendoscope.live import CLOCK_JUMP_FACTOR, DEFAULT_MAX_GAP, DIVERGENCE_STRAIN, RESYNC_SAMPLES
from tendoscope.live.rows import (
    SKIP_BAD,
    SKIP_CLOCK,
    SKIP_DUPLICATE,
    SKIP_OUT_OF_ORDER,
    SKIP_SENDER,
    Layout,
    Limits,
    check_row,
    finite,
    json_cells,
    parse_message,
)
from tendoscope.live.stats import LiveStats

STATUS_RESET = "reset"
STATUS_DIVERGED = "diverged"
WARN_EACH = 3
"""Warnings per kind printed in full; later ones of that kind are counted only."""


def _int_field(obj, key):
    v = obj.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v != int(v) or v < 0:
        raise ValueError(f'"{key}" must be an integer >= 0')
    return int(v)


class LiveEstimator:
    """Estimate from a stream of messages for ``model``.

    ``observer_options``: an :class:`~tendoscope.estimation.setup.ObserverSettings` without
    model settings (:meth:`~tendoscope.estimation.setup.ObserverSettings.estimator_only`), or
    its fields as a dict (``Q``, ``R``, ``alpha``, ``x0``, ``substeps``, ``estimator``, ...);
    the observer is built by :func:`~tendoscope.estimation.setup.build_observer`.
    ``layout``: the CSV column layout if known in advance (stdin reads it from the header
    line; sockets use :meth:`Layout.default` until a header message arrives).
    ``on_estimate(record, estimate, sample)`` and ``on_mocap(t, tip)`` are called for each
    output (the viewer uses them). ``sensors``: the recording columns of the observer's
    measurement beyond ``y1..yn`` (:attr:`Measurement.columns <tendoscope.model.measurement.Measurement>`),
    read into each sample after the tendon lengths. ``metadata``: the stream's preamble
    (``# key: value`` comments, keys lower-cased; :func:`read_preamble`), which sets the
    observer as a recording's does (module docstring); ``source`` names the stream in
    messages. Records: :meth:`feed` returns every record a message releases (with the base
    wrench, the first :attr:`head_samples` samples come out together), :meth:`handle` the
    last of them; :meth:`finish` releases samples still held at the end of the stream.
    """

    def __init__(self, model, observer_options=None, max_gap: float = DEFAULT_MAX_GAP,
                 layout: Layout | None = None, warn=None, sensors=(), metadata=None, source: str = "stream"):
        if not (isinstance(max_gap, int | float) and max_gap > 0 and math.isfinite(max_gap)):
            raise InputError("max_gap", max_gap, "a time > 0 [s]")
        from tendoscope.estimation.setup import ObserverSettings

        self.model = model
        self.settings = observer_options if isinstance(observer_options, ObserverSettings) \
            else ObserverSettings.from_options(**(observer_options or {}))
        self.max_gap = float(max_gap)
        self.layout = layout
        self.sensors = tuple(sensors)
        self.metadata = dict(metadata or {})
        self.source = str(source)
        from tendoscope.setups.sensors import BIAS_SAMPLES

        # the base sensor's offset comes from the first readings (sensor_measurement)
        self.head_samples = BIAS_SAMPLES if "base-wrench" in self.settings.sensors else 1
        self._head: list | None = []     # samples held until the observer is built from them
        self._backlog: list[dict] = []   # records released before the one handle() returns
        self.default_layout = Layout.default(model.n_a, self.sensors)
        self.limits = Limits.for_length(model.L)
        self.stats = LiveStats()
        self.observer = None
        self.t_last = -math.inf
        self.ended = False
        self.on_estimate = None
        self.on_mocap = None
        self._warn_fn = warn or (lambda m: print(f"tendoscope: warning: {m}", file=sys.stderr))
        self._warned: dict[str, int] = {}
        self._n_msg = 0
        self._last_x = None
        self._candidates: list[float] = []
        self.sender = None          # (address, id) of the kept sender
        self._seq_last = None
        r = np.sqrt(np.asarray(model.area, dtype=float) / np.pi)
        # strain scale per node and component: r for the bending/twist rows, 1 for stretch/shear
        self._strain_scale = np.concatenate([np.repeat(r[:, None], 3, axis=1),
                                             np.ones((len(r), 3))], axis=1)

    def _warn(self, message: str, kind: str = "") -> None:
        k = self._warned.get(kind, 0) + 1
        self._warned[kind] = k
        if not kind or k <= WARN_EACH:
            self._warn_fn(message)
        elif k == WARN_EACH + 1:
            self._warn_fn(f"further {kind.replace('_', '-')} warnings are counted only (see the summary)")

    # ------------------------------------------------------------------ observer

    def recording_head(self, samples=()):
        """The :class:`~tendoscope.experiment.recording_types.RecordingHead` the observer is
        built from: the stream's metadata and the first ``samples`` (:class:`Sample` s; none:
        a zero force sample and no sensor readings, for an observer that needs neither)."""
        from tendoscope.experiment.recording_types import RecordingHead

        na = self.model.n_a
        if not samples:
            return RecordingHead(self.source, self.metadata, [0.0], np.zeros((1, na)))
        sensors = {c: [s.y[na + i] for s in samples] for i, c in enumerate(self.sensors)} if self.sensors else None
        return RecordingHead(self.source, self.metadata, [s.t for s in samples], [s.u for s in samples], sensors)

    def _start(self, head, recording=True):
        """Build the observer from ``head``. With ``x0 = "statics"`` the first forces may have
        no converged statics (:class:`~tendoscope.errors.ConvergenceError`): a stream never
        ends on one message, so the observer then starts straight and at rest, with one
        warning naming the forces and the residual, counted in ``statics_failed``."""
        from dataclasses import replace

        from tendoscope.errors import ConvergenceError
        from tendoscope.estimation.setup import build_observer

        def build(settings):
            return build_observer(self.model.robot, settings, u_a0=head.u_a[0], model=self.model,
                                  recording=head if recording else None)

        try:
            obs = build(self.settings)
        except ConvergenceError as e:
            if not (isinstance(self.settings.x0, str) and self.settings.x0 == "statics"):
                raise
            self.stats.statics_failed += 1
            self._warn(f"x0 = statics: {str(e)[:300]}; started from the straight state instead")
            obs = build(replace(self.settings, x0="straight"))
        self.observer, self.observer_record = obs.estimator, obs.record
        self.observer.warmup()
        self.model.tip(np.zeros(self.model.n))   # compile the output path too

    def warmup(self, u0=None) -> None:
        """Build the observer and compile its kernels before the first sample arrives
        (only possible when the initial state does not need the first sample). When the
        observer needs its first samples (the base sensor's offset), a provisional one is
        built to compile the kernels, and replaced once they are in."""
        if self.observer is None and self.settings.x0 == "straight":
            head = self.recording_head()
            if u0 is not None:
                head.u_a[0] = np.asarray(u0, dtype=float)
            if self.head_samples == 1:
                self._start(head)
                self._head = None
            else:
                self._start(head, recording=False)

    @property
    def held(self) -> int:
        """Accepted samples held until the observer is built (see the module docstring)."""
        return len(self._head or ())

    def plausible(self, q) -> bool:
        """``q`` finite and every strain within :data:`DIVERGENCE_STRAIN` (surface bending and
        twist ``r |kappa|``, stretch and shear) at every node of the rod."""
        q = np.asarray(q, dtype=float)
        if not np.all(np.isfinite(q)):
            return False
        xi = np.abs(self.model.Phi @ q) * self._strain_scale
        return bool(np.all(xi <= DIVERGENCE_STRAIN))

    # ------------------------------------------------------------------ messages

    def header(self, cells, where="stream header") -> None:
        """Use the columns of a recording header from now on."""
        self.layout = Layout.from_header(cells, self.model.n_a, where, self.sensors)

    def handle(self, text: str, arrival: float | None = None, address=None):
        """Take one message; returns the output record (a dict) for an estimate, else
        ``None`` (when the message completes the held first samples, the last of their
        records: :meth:`feed` returns them all). ``arrival``: its ``time.perf_counter()`` on reception; ``address``: the
        transport's sender address (UDP), if any. Never raises for a bad message: it is
        counted and skipped (an error of the observer itself is a divergence, see the
        module docstring)."""
        arrival = time.perf_counter() if arrival is None else arrival
        self._n_msg += 1
        where = f"message {self._n_msg}"
        try:
            parsed = self._parse(text, where, address)
        except Exception as e:   # noqa: BLE001 -- an untrusted message can never end the run
            return self._skip(SKIP_BAD, f"{where}: unreadable ({type(e).__name__}: {str(e)[:80]})")
        if parsed is None or isinstance(parsed, tuple) and parsed[0] == "skip":
            return None if parsed is None else self._skip(*parsed[1:])
        layout, cells, sender, seq, sent = parsed
        return self.sample(layout, cells, where, arrival, sender=sender, seq=seq, sent=sent)

    def feed(self, text: str, arrival: float | None = None, address=None) -> list[dict]:
        """Take one message (as :meth:`handle`); returns every output record it releases, in
        order (several when it completes the held first samples, module docstring)."""
        rec = self.handle(text, arrival, address)
        out, self._backlog = self._backlog, []
        return out + ([rec] if rec is not None else [])

    def finish(self) -> list[dict]:
        """At the end of the stream: the records of samples still held (fewer than
        :attr:`head_samples` arrived), the observer built from them as ``estimate`` builds it
        from a recording that short; ``[]`` if none."""
        if not self._head:
            return []
        last = self._release()
        out, self._backlog = self._backlog, []
        return out + ([last] if last is not None else [])

    def _parse(self, text, where, address):
        kind, payload = parse_message(text)
        if kind == "comment":
            key = payload[1:].partition(":")[0].strip().lower() if ":" in payload else ""
            if key in OBSERVER_METADATA:
                self._warn(f"{where}: '# {key}:' ignored: an estimate's settings are the comments before the "
                           "header line (the stdin preamble; command-line options)", "late_setting")
            return None
        if kind == "empty":
            return None
        sender_id = seq = sent = None
        if kind == "json":
            if isinstance(payload, dict) and payload.get("end") is True:
                if self.sender is None or self.sender[0] == address:
                    self.ended = True
                return None
            cells = json_cells(payload, self.default_layout)
            layout = self.default_layout
            if cells is None:
                return "skip", SKIP_BAD, f"{where}: not a sample message {{\"t\", \"y\", \"u\"}}"
            sid = payload.get("sender")
            if sid is not None and not isinstance(sid, str):
                return "skip", SKIP_BAD, f'{where}: "sender" must be a string'
            sender_id = sid
            try:
                seq = _int_field(payload, "seq")
                st = payload.get("sent")
                if st is not None and not (isinstance(st, float) and math.isfinite(st) and st > 0):
                    raise ValueError('"sent" must be a Unix time > 0 [s]')
                sent = st
            except ValueError as e:
                return "skip", SKIP_BAD, f"{where}: {e}"
        elif kind == "csv":
            if payload and payload[0] == "t":
                if self._other(address, None):
                    return "skip", SKIP_SENDER, f"{where}: a header from another sender ({address})"
                try:
                    self.header(payload, f"{where} (header)")
                except InputError as e:
                    return "skip", SKIP_BAD, f"{e} (header message ignored)"
                return None
            cells, layout = payload, self.layout or self.default_layout
        else:
            return "skip", SKIP_BAD, f"{where}: {payload}"
        return layout, cells, (address, sender_id), seq, sent

    def _other(self, address, sender_id) -> bool:
        return self.sender is not None and (self.sender[0] != address
                                            or (sender_id is not None and self.sender[1] != sender_id))

    def sample(self, layout, cells, where, arrival, sender=(None, None), seq=None, sent=None):
        """Check and estimate one row of cells (see :meth:`handle`)."""
        if self._other(*sender):
            self._warn(f"{where}: a message from a second sender ({sender[0] or ''}"
                       f"{' id ' + repr(sender[1]) if sender[1] is not None else ''}); only the first "
                       f"({self.sender[0] or ''}{' id ' + repr(self.sender[1]) if self.sender[1] is not None else ''})"
                       " is used", SKIP_SENDER)
            self.stats.skipped[SKIP_SENDER] += 1
            return None
        s, skip = check_row(layout, cells, where, -math.inf, self.limits)
        if skip is not None:
            return self._skip(*skip)
        status = self._clock(s.t, where)
        if status == "skip":
            return None
        if self.sender is None:
            self.sender = sender
        if seq is not None:
            if self._seq_last is not None and self._seq_last < seq <= self._seq_last + 1_000_000:
                self.stats.lost += seq - self._seq_last - 1
            self._seq_last = seq
        if s.y is None:
            self.stats.mocap += 1
            if self.on_mocap:
                self.on_mocap(s.t, s.tip)
            return None
        self.stats.clipped_forces += s.clipped
        self.t_last = s.t
        if self._head is not None:   # the observer is built from the first samples
            self._head.append((s, where, status, arrival, sent))
            return self._release() if len(self._head) >= self.head_samples else None
        if status == STATUS_RESET:
            self.observer.reset(self._last_x)
        return self._estimate(s, where, status, arrival, sent)

    def _release(self):
        """Build the observer from the held samples and estimate each: the records but the
        last go to the backlog (:meth:`feed`), the last is returned."""
        held, self._head = self._head, None
        self._start(self.recording_head([h[0] for h in held]))
        recs = []
        for k, (s, where, status, arrival, sent) in enumerate(held):
            if k and status == STATUS_RESET:
                self.observer.reset(self._last_x)
            recs.append(self._estimate(s, where, status if k else None, arrival, sent))
        self._backlog.extend(recs[:-1])
        return recs[-1]

    def _estimate(self, s, where, status, arrival, sent):
        """The estimate of one accepted actuator sample: its output record."""
        est, status = self._update(s, where, status)
        tip = est.tip_position()
        now = time.perf_counter()
        proc = (now - arrival) * 1e6
        lat = proc if sent is None else (time.time() - sent) * 1e6
        rec = {"t": est.t, "q": est.q.tolist(), "qdot": est.qdot.tolist(), "tip": tip.tolist(),
               "status": status or est.status, "latency_us": round(lat, 1)}
        load = getattr(est, "load", None)
        if load is not None:   # a LoadEstimate (tendoscope.estimation.load) or a plain sequence
            rec["load"] = np.asarray(getattr(load, "values", load), dtype=float).tolist()
        self.stats.samples += 1
        self.stats.latency.add(lat)
        self.stats.processing.add(proc)
        self.stats.sender_stamped += sent is not None
        if rec["status"] == STATUS_DIVERGED or not (finite(rec["q"]) and finite(rec["qdot"])
                                                     and finite(rec["tip"])):
            self.stats.non_finite += 1
        if self.on_estimate:
            self.on_estimate(rec, est, s)
        return rec

    def _clock(self, t, where):
        """The time rules of the module docstring: ``"skip"``, ``STATUS_RESET`` or ``None``."""
        t_last, gap = self.t_last, self.max_gap
        if not math.isfinite(t_last):
            return None
        if t == t_last:
            self._skip(SKIP_DUPLICATE, f"{where}: t = {t:.9g} s repeats the last sample")
            return "skip"
        if t_last - gap <= t < t_last:
            self._skip(SKIP_OUT_OF_ORDER, f"{where}: t = {t:.9g} s is before the last sample ({t_last:.9g} s)")
            return "skip"
        if t < t_last - gap or t > t_last + CLOCK_JUMP_FACTOR * gap:
            c = self._candidates
            if c and c[-1] < t <= c[-1] + gap:
                c.append(t)
            else:
                c[:] = [t]
            if len(c) < RESYNC_SAMPLES:
                self._skip(SKIP_CLOCK, f"{where}: t = {t:.9g} s jumps {t - t_last:+.4g} s from the last "
                                       f"sample ({t_last:.9g} s); waiting for {RESYNC_SAMPLES} agreeing samples")
                return "skip"
            self.stats.resyncs += 1
            self._warn(f"{where}: the sender's clock jumped from t = {t_last:.9g} s to {c[0]:.9g} s "
                       f"({len(c)} samples agree): resynchronised, observer restarted from its current "
                       "estimate", "resync")
            c.clear()
            return STATUS_RESET
        self._candidates.clear()
        if t - t_last > gap:
            self.stats.resets += 1
            self._warn(f"{where}: gap of {t - t_last:.4g} s > {gap:g} s after t = {t_last:.6g} s: "
                       "observer restarted from its current estimate", "gap")
            return STATUS_RESET
        return None

    def _update(self, s, where, status):
        """One observer update, with the divergence rule of the module docstring."""
        problem, est = None, None
        try:
            with warnings.catch_warnings(record=True) as wl:
                warnings.simplefilter("always", RuntimeWarning)
                est = self.observer.update(s.t, s.y, s.u)
            for w in wl:
                self._warn(str(w.message), "runtime")
            if est.status == STATUS_DIVERGED:
                problem = est.message or "the estimator reported divergence"
            elif not (self.plausible(est.q) and np.all(np.isfinite(est.qdot))):
                problem = f"implausible state (max |q| = {np.max(np.abs(est.q)):.3g})"
        except Exception as e:   # noqa: BLE001 -- a numerical failure of the update is a divergence
            problem = f"{type(e).__name__}: {str(e)[:120]}"
        if problem is None:
            self._last_x = est.x
            return est, status
        self.stats.diverged += 1
        self._warn(f"{where} (t = {s.t:.6g} s): observer diverged ({problem}): restarted straight and "
                   "at rest", "diverged")
        self.observer.reset(None, s.t)
        self._last_x = None
        from tendoscope.estimation.base import STATUS_DIVERGED as DIVERGED
        from tendoscope.estimation.base import Estimate

        n = self.model.n
        safe = Estimate(s.t, np.zeros(n), np.zeros(n), DIVERGED, problem, self.model)
        load = getattr(est, "load", None)
        if load is not None:   # the restarted observer's loads: zero, of the same shape
            try:
                safe.load = np.zeros(np.asarray(getattr(load, "values", load), dtype=float).shape)
            except (TypeError, ValueError):
                safe.load = None
        return safe, STATUS_DIVERGED

    def _skip(self, reason, message):
        self.stats.skipped[reason] += 1
        self._warn(f"skipped ({reason.replace('_', '-')}): {message}", reason)
        return None


# the loop and output formats live in tendoscope.live.stream; kept importable from here
from tendoscope.live.stream import (  # noqa: E402, F401
    StopRequest,
    csv_header,
    csv_line,
    json_line,
    read_preamble,
    run_stream,
)
