"""Reading a recording CSV block by block: the bounded-memory input of ``tendoscope estimate``.

:class:`RecordingReader` reads a recording (format: :mod:`tendoscope.experiment.recording`)
with the same :class:`~tendoscope.experiment.recording.RecordingParser` and the same
whole-file policy (:class:`~tendoscope.experiment.recording.RecordingAccumulator`) as
:func:`~tendoscope.experiment.recording.load_recording`, but hands the rows out as
:class:`RecordingBlock` s of at most ``block`` actuator rows (with the motion-capture rows read
up to the last of them) instead of keeping them all:

- each row is validated as it is read: a bad line raises the same
  :class:`~tendoscope.errors.InputError` (line, column) when the reader reaches it;
- the whole-file rules (the skip fraction and no two consecutive bad actuator rows, at least
  two actuator rows, the time-scale checks of
  :func:`~tendoscope.experiment.recording.check_time_scale`, the warnings) are applied by
  :meth:`RecordingReader.finish` after the last block, with the same messages. Where the
  whole file fits in the first block, :attr:`RecordingReader.done` is set with it and
  ``finish`` can run before any sample is used, as with the whole-file loader; otherwise a
  whole-file error comes at the end of the pass (nothing is written then: the estimates are
  spooled and copied only after it).

Memory: one block of rows, plus 8 bytes per actuator sample (the sample times, for the
median interval of the time-scale check and the report) and the skipped samples' records;
:meth:`RecordingReader.finish` returns a :class:`StreamedRecording` (the facts of the
recording without its arrays).
"""

from __future__ import annotations

import math
import os
import warnings
from array import array
from dataclasses import dataclass, field

import numpy as np

from tendoscope.experiment.recording import (
    DEFAULT_MAX_SKIP_FRACTION,
    RecordingAccumulator,
    check_time_scale,
    force_peak,
    split_positions,
)
from tendoscope.experiment.recording_rows import DEFAULT_FORCE_TOLERANCE, RecordingParser
from tendoscope.experiment.recording_types import RecordingFacts, RecordingWarning
from tendoscope.experiment.table import stream_table

BLOCK_ROWS = 1000
"""Actuator rows per :class:`RecordingBlock` of :class:`RecordingReader`."""


@dataclass
class RecordingBlock:
    """Consecutive rows of a recording: actuator samples ``t`` (B,) [s], ``y_a`` (B, n) [m],
    ``u_a`` (B, n) [N] and the motion-capture rows among them (after the previous block's
    last actuator row, up to this block's): ``mocap_t`` (M,) [s], ``tip`` (M, 3) [m],
    ``markers`` (M, n_markers, 3) [m], ``fext`` (M, 3) [N] or ``None``, ``NaN`` where a row
    has none; as the arrays of :class:`~tendoscope.experiment.recording.Recording`."""

    t: np.ndarray
    y_a: np.ndarray
    u_a: np.ndarray
    mocap_t: np.ndarray
    tip: np.ndarray
    markers: np.ndarray
    fext: np.ndarray | None


@dataclass
class StreamedRecording(RecordingFacts):
    """What :class:`~tendoscope.experiment.evaluation.EstimationReport` reports of a recording
    read by :class:`RecordingReader`: ``t`` (K,) every actuator sample time [s], and the
    fields of :class:`~tendoscope.experiment.recording.Recording` of the same names
    (no readings, no ground truth: those went by block by block)."""

    t: np.ndarray
    n_tendons: int
    path: str | None
    metadata: dict = field(default_factory=dict)
    marker_X: tuple = ()
    skipped: list = field(default_factory=list)
    clipped_forces: int = 0
    warnings: list = field(default_factory=list)
    force_columns: str = "u"


class _BlockAccumulator(RecordingAccumulator):
    """:class:`RecordingAccumulator` whose arrays are handed out and emptied per block; the
    policy state (bad rows, skips, clipping) runs over the whole file, with the sample times
    and the running figures that :meth:`RecordingAccumulator.finish` takes from whole arrays."""

    def __init__(self, parser):
        super().__init__(parser)
        self.all_t = array("d")
        self.peak = (-1.0, 0, 0)            # first largest |u|: value, line, tendon index
        self.gap = (-math.inf, 0, 0, 0)     # first largest interval: dt, index, lines before/after
        self._last = None                   # (t, line) of the previous block's last sample

    def take(self) -> RecordingBlock:
        P = self.parser
        n = P.n
        K, M = len(self.t), len(self.mt)
        t = np.frombuffer(self.t, dtype=float) if K else np.zeros(0)
        y = np.frombuffer(self.y, dtype=float).reshape(K, n) if K else np.zeros((0, n))
        u = np.frombuffer(self.u, dtype=float).reshape(K, n) if K else np.zeros((0, n))
        lines = np.frombuffer(self.lines, dtype=np.int64) if K else np.zeros(0, dtype=np.int64)
        mt = np.frombuffer(self.mt, dtype=float) if M else np.zeros(0)
        flat = np.frombuffer(self.mpos, dtype=float) if M else np.zeros(0)
        tip, mk, fext, _ = split_positions(P, flat, M)
        if K:
            self.all_t.extend(self.t)
            f = force_peak(u, lines)
            if f[0] > self.peak[0]:
                self.peak = f
            if self._last is not None:
                tt, ll = np.r_[self._last[0], t], np.r_[self._last[1], lines]
            else:
                tt, ll = t, lines
            if len(tt) > 1:
                dt = np.diff(tt)
                i = int(np.argmax(dt))
                if dt[i] > self.gap[0]:
                    i0 = len(self.all_t) - len(tt)   # index of tt[0] in the whole run
                    self.gap = (float(dt[i]), i0 + i, int(ll[i]), int(ll[i + 1]))
            self._last = (float(t[-1]), int(lines[-1]))
        self.t, self.y, self.u, self.lines = array("d"), array("d"), array("d"), array("q")
        self.mt, self.mpos = array("d"), array("d")
        return RecordingBlock(t, y, u, mt, tip, mk, fext)


class RecordingReader:
    """A recording CSV read block by block (module docstring); the arguments are those of
    :func:`~tendoscope.experiment.recording.load_recording` plus ``block`` (actuator rows per
    block). Iterate once for the :class:`RecordingBlock` s, then call :meth:`finish`. The
    header is read (and checked) on construction: :attr:`n_tendons`, :attr:`metadata`,
    :attr:`marker_X`, :attr:`gravity` are known before the first block. Use as a context
    manager, or :meth:`close` it, to close the file early."""

    def __init__(self, path, n_tendons: int | None = None, *, robot_length: float | None = None,
                 max_length_change: float | None = None, max_position: float | None = None,
                 force_tolerance: float = DEFAULT_FORCE_TOLERANCE,
                 max_skip_fraction: float = DEFAULT_MAX_SKIP_FRACTION, block: int = BLOCK_ROWS):
        if not (isinstance(block, int) and block >= 1):
            raise ValueError(f"block must be an int >= 1, not {block!r}")
        self.path = os.fspath(path)
        self.block = block
        self.max_skip_fraction = max_skip_fraction
        self.parser = RecordingParser(self.path, n_tendons, robot_length=robot_length,
                                      max_length_change=max_length_change, max_position=max_position,
                                      force_tolerance=force_tolerance)
        self._sources: list = []
        metadata, header, header_line, self._rows = stream_table(self.path, "recording", self._sources)
        try:
            self.parser.set_header(metadata, header, header_line)
        except BaseException:
            self.close()
            raise
        self.acc = _BlockAccumulator(self.parser)
        self.done = False
        self._started = False
        self._finished = None

    # ------------------------------------------------------------------ facts

    @property
    def n_tendons(self) -> int:
        return self.parser.n

    @property
    def metadata(self) -> dict:
        return self.parser.metadata

    @property
    def marker_X(self) -> tuple:
        return self.parser.marker_X

    @property
    def gravity(self):
        """The ``# gravity:`` metadata [m/s^2], or ``None`` (checked with the header)."""
        return RecordingFacts.gravity.fget(self)

    def fraction(self) -> float | None:
        """The part of the file read so far (by bytes; ``None`` for stdin or a pipe)."""
        return 1.0 if self.done else (self._sources[0].fraction() if self._sources else None)

    # ------------------------------------------------------------------ blocks

    def __iter__(self):
        if self._started:
            raise RuntimeError("a RecordingReader is read once")
        self._started = True
        return self._blocks()

    def _blocks(self):
        acc, row, B = self.acc, self.parser.row, self.block
        add = acc.add
        try:
            for lineno, cells in self._rows:
                add(row(lineno, cells))
                if len(acc.t) >= B:
                    yield acc.take()
            self.done = True
            if len(acc.t) or len(acc.mt):
                yield acc.take()
        finally:
            self.close()

    def close(self) -> None:
        """Close the file (idempotent)."""
        rows, self._rows = getattr(self, "_rows", None), iter(())
        if hasattr(rows, "close"):
            rows.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ------------------------------------------------------------------ end

    def finish(self, warn: bool = False) -> StreamedRecording:
        """The whole-file checks once every block has been read (module docstring;
        :class:`~tendoscope.errors.InputError` as the whole-file loader's) and the
        recording's facts; ``warn``: also issue the :class:`RecordingWarning` s."""
        if not self.done:
            raise RuntimeError("RecordingReader.finish before the last block")
        if self._finished is not None:
            return self._finished
        acc, P = self.acc, self.parser
        K = len(acc.all_t)
        acc.check_rows(self.max_skip_fraction, K)
        t = np.frombuffer(acc.all_t, dtype=float)
        _, i, l0, l1 = acc.gap
        msgs = acc.messages(check_time_scale(self.path, t, {i: l0, i + 1: l1}), acc.peak)
        if warn:
            for m in msgs:
                warnings.warn(m, RecordingWarning, stacklevel=2)
        self._finished = StreamedRecording(t, P.n, self.path, P.metadata, P.marker_X, acc.skipped(),
                                           acc.clipped, msgs, P.fam)
        return self._finished
