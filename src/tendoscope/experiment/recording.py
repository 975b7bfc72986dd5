"""Experiment recordings: actuator readings plus optional motion-capture ground truth.

Recording CSV format (version 1)
================================

A recording is a UTF-8 text file of comma-separated values (cells may be padded with
spaces; no quoting). Lines whose first non-blank character is ``#`` are comments; blank
lines are ignored. Line numbers in messages are the 1-based physical lines of the file
(comments and the header included), so they can be found in any editor.

Metadata comments
-----------------
Comment lines of the form ``# key: value`` *before* the header are metadata, kept in
:attr:`Recording.metadata` (keys lower-cased). Keys with a meaning:

``markers``
    Comma-separated arc lengths ``X_1, X_2, ...`` [m] of the markers whose positions are in
    the columns ``m1_*``, ``m2_*``, ... (in that order), measured on the undeformed centre
    line from the clamped base. Required when marker columns are present, and it must list
    exactly one arc length per marker. Example: ``# markers: 0.125, 0.1875``.
``gravity``
    ``gx, gy, gz`` [m/s^2] in the base (spatial) frame during the experiment, e.g.
    ``0, 0, -9.81`` (optional; ``tendoscope estimate`` uses it when ``--gravity`` is not
    given). Parsed into :attr:`Recording.gravity`.
anything else (``robot``, ``source``, ``encoder``, ...)
    free text, kept as given.

Header and columns
------------------
The first non-comment, non-blank line is the header: column names (case-sensitive), each
at most once.

==========================  =====  ==========================================================
column                      unit   meaning
==========================  =====  ==========================================================
``t``                       s      time stamp, required; strictly increasing over all rows
``y1`` .. ``yn``            m      tendon length change inside the robot (the paper's
                                   ``y_a``): deformed minus rest length, *negative when the
                                   tendon is reeled in*; required, one per tendon
``u1`` .. ``un``            N      actuator force, ``u <= 0`` (negative = pulling, ``u = -T``)
``T1`` .. ``Tn``            N      *or* tendon tension ``T >= 0``; exactly one of the two
                                   families, complete (the loader converts to ``u = -T``)
``tip_x, tip_y, tip_z``     m      optional measured tip position (arc length ``L``), base
                                   frame: origin at the clamped base centre, rest axis +x
``m<i>_x, m<i>_y, m<i>_z``  m      optional measured position of marker ``i`` (1-based,
                                   consecutive), base frame, at the arc length given by the
                                   ``# markers:`` comment
``Fext_x, Fext_y, Fext_z``  N      optional ground-truth external tip force (unknown to the
                                   estimator; for ``tendoscope estimate --load``), spatial
                                   frame; filled like the mocap cells (a row with only
                                   these is a ground-truth row)
``Fb_x, Fb_y, Fb_z``        N      optional measured base wrench (a force/torque sensor at
``Mb_x, Mb_y, Mb_z``        N m    the base): force and moment about the sensor origin, as
                                   the sensor reports them, axes of the base frame; each
                                   triple filled like the mocap cells (not used by the
                                   estimators; kept in :attr:`Recording.base_wrench`)
==========================  =====  ==========================================================

Tendon ``k`` is the ``k``-th tendon of the robot description (``y<k>``, ``u<k>``/``T<k>``).
``y`` is zero on the straight rod (the model's rest configuration): an encoder zeroed in
another pose needs that pose's length change added. A pulley encoder gives ``y`` as
minus the reeled-in length, ``y = -r_pulley * angle`` (angle in the reeling direction).
Positions are those of the centre line (subtract any marker offset from the surface before
writing). Columns with other names are ignored with a warning.

Rows
----
Actuators and motion capture run at their own rates (e.g. 100 Hz and 90 Hz), so a row is
one of

- an *actuator row*: every ``y`` and ``u``/``T`` cell filled; the mocap cells are filled
  too when a mocap sample has the same time stamp, empty otherwise;
- a *mocap row*: every actuator cell empty, at least one ``tip_*``, ``m<i>_*`` or
  ``Fext_*`` cell filled. (A mocap row whose triples are all unusable -- occluded markers written as an
  incomplete triple such as ``t,,,0.24,,0.01`` -- is a mocap dropout, not an actuator gap.)

A row may have fewer cells than the header (missing trailing cells are empty), never more.
The observer runs at the actuator rows' own sample times; mocap rows are ground truth only.
Example (one tendon, tip only)::

    # tendoscope recording v1
    # gravity: 0, 0, -9.81
    t,y1,u1,tip_x,tip_y,tip_z
    0.00000,0.0000368,-0.201,0.24843,0.00002,-0.02261
    0.01000,0.0000368,-0.203,,,
    0.01111,,,0.24840,-0.00012,-0.02248

Bad data (what the loader does)
-------------------------------
Structural problems raise :class:`~tendoscope.errors.InputError` naming the line and the
column: missing file, no header, a missing, duplicated or malformed column (``y``/``u``/``T``
not for tendons 1..n, both ``u`` and ``T``, an incomplete ``m<i>`` triple, markers without a
matching ``# markers:`` comment), a row with more cells than the header, a time cell that
is empty, non-numeric or not finite, time not strictly increasing, values that look like
millimetres (``|y| > max_length_change``, default ``0.4 L`` or 0.1 m without a robot
length; a position coordinate ``> max_position``, default ``3 L`` or 1 m: see
:func:`length_change_limit` and :func:`position_limit`, which :mod:`tendoscope.experiment.identify`
uses too), and fewer than two usable actuator rows.

Actuator problems within a row -- an empty cell next to filled ones, a non-numeric or
non-finite cell, a pushing force ``u > force_tolerance`` or a negative tension
``T < -force_tolerance``, a row with nothing but ``t`` (no actuator and no mocap cell) --
make the row *bad* (its usable mocap triples, if any, are kept). Bad rows are
skipped with a :class:`RecordingWarning` when they are isolated (no two consecutive
actuator rows bad) and no more than ``max_skip_fraction`` (default 1 %, at least one row)
of the actuator rows; otherwise the load fails with an :class:`InputError` naming the first
bad row and column. A force within the load-cell noise of zero, ``0 < u <= force_tolerance``
(default 0.05 N, five times the 0.01 N noise of a 20 N cell at 0.05 % F.S.), is read as zero
tension, counted in :attr:`Recording.clipped_forces` and reported in a warning.

Mocap problems -- an incomplete, non-numeric or non-finite ``tip_*``/``m<i>_*`` triple
(dropouts, occlusions) -- drop that triple (``NaN`` in the arrays) with a warning naming
the line and column. They never count against the actuator rows' ``max_skip_fraction``,
whether the row also has actuator data or not (a mocap row left without any usable triple
is dropped as a whole, counted once per bad triple). Every skipped sample, actuator or
mocap, is listed in :attr:`Recording.skipped` with its line, column, value and reason.

Reading, streaming and live sources
-----------------------------------
:func:`load_recording` reads the file line by line (``-`` is standard input; a FIFO or a
pipe works), skipping a UTF-8 BOM and accepting CRLF line ends, and keeps the samples in
compact arrays: memory is O(samples), not O(file text). A line longer than
:data:`~tendoscope.limits.MAX_LINE_CHARS` (``/dev/zero``, a binary file) is an error; a cell
longer than :data:`~tendoscope.limits.MAX_CELL_CHARS` is "not a number". Numbers are
strict ASCII decimal (:func:`tendoscope.parsing.parse_float`: no ``1_0``, no non-ASCII
digits). The per-line rules are :class:`RecordingParser` (``feed(line) -> RecordingRow``),
usable on a live source one line at a time; the whole-file policy (skip fraction,
consecutive bad rows, time-scale checks) is :class:`RecordingAccumulator`'s.
:class:`~tendoscope.experiment.recording_blocks.RecordingReader` applies the same rules to a
file read block by block (``tendoscope estimate`` without ``--plot``), keeping only one block.

Unit heuristics (errors name the column and the likely unit): forces beyond
``tendoscope.limits`` (1e4 N: mN?) are errors, beyond 1000 N a warning; a median
actuator sample rate outside 1 Hz .. 100 kHz (times in ms or us?) and a gap of more than
10 s between actuator samples are errors, a gap of more than :data:`GAP_WARN_FACTOR`
median intervals a warning; ``# gravity:`` above 100 m/s^2 (mm/s^2?) and marker arc
lengths beyond the robot length are errors.

Writing
-------
:func:`save_recording` writes this format atomically (a temporary file in the target
directory, then :func:`os.replace`), so a failed write never leaves a half-written file.
The directory must exist (:func:`atomic_write` does not create directories). Mocap samples
without any finite triple (dropouts, ``NaN`` in the arrays) are not written, except as the
empty mocap cells of an actuator row at the same time.
"""

from __future__ import annotations

import math
import os
import warnings
from array import array

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError
from tendoscope.fileio import atomic_write, atomic_write_text, check_output_file  # noqa: F401  (re-exported)

FORMAT_TAG = "tendoscope recording v1"
"""First comment line written by :func:`save_recording`."""

DEFAULT_MAX_SKIP_FRACTION = 0.01
"""Largest fraction of actuator rows that may be skipped (isolated bad rows) [-]."""


from tendoscope.experiment.recording_rows import (  # noqa: E402,F401  (re-exported)
    _AX,
    _BASE,
    _BASE_COLS,
    _COL_M,
    _COL_T,
    _COL_U,
    _COL_Y,
    _FEXT,
    _TIP,
    DEFAULT_FORCE_TOLERANCE,
    FORCE_WARN_FRACTION,
    RecordingParser,
    RecordingRow,
    _check_family,
    _clip,
    check_gravity,
)
from tendoscope.experiment.recording_types import Recording, RecordingWarning, SkippedSample  # noqa: E402,F401
from tendoscope.experiment.table import (  # noqa: E402,F401  (re-exported)
    LENGTH_CHANGE_LIMIT,
    POSITION_LIMIT,
    STDIN,
    _num,
    _parse_vector,
    _where,
    check_position,
    header_columns,
    length_change_limit,
    number_cell,
    pad_row,
    parse_vector,
    position_limit,
    read_table,
    stream_table,
)

# --------------------------------------------------------------------------- loading


GAP_WARN_FACTOR = 50.0
"""An actuator-sample interval longer than this many median intervals gets a warning."""


class RecordingAccumulator:
    """Collects the rows of a :class:`RecordingParser` into compact arrays (8 bytes per
    number) and applies the whole-file policy in :meth:`finish`."""

    def __init__(self, parser: RecordingParser):
        self.parser = parser
        self.t, self.y, self.u, self.lines = array("d"), array("d"), array("d"), array("q")
        self.mt, self.mpos = array("d"), array("d")
        self.bad_rows: list[SkippedSample] = []
        self.mocap_skips: list[SkippedSample] = []
        self.n_act = 0
        self.prev_bad = False
        self.first_consecutive: SkippedSample | None = None
        self.clipped = 0

    def add(self, row: RecordingRow) -> None:
        if row.mocap_skips:
            self.mocap_skips.extend(row.mocap_skips)
        if row.positions is not None:
            self.mt.append(row.t)
            for v in row.positions:
                self.mpos.extend(v if v is not None else _NAN3)
        if row.kind == "mocap":
            return
        self.n_act += 1
        if row.kind in ("bad", "gap"):
            self.bad_rows.append(row.problem)
            if self.prev_bad and self.first_consecutive is None:
                self.first_consecutive = self.bad_rows[-2]
            self.prev_bad = True
            return
        self.prev_bad = False
        self.t.append(row.t)
        self.y.extend(row.y)
        self.u.extend(row.u)
        self.lines.append(row.line)
        self.clipped += row.clipped

    def check_rows(self, max_skip_fraction: float, K: int) -> None:
        """The whole-file policy on the actuator rows (``K`` kept): isolated bad rows within
        ``max_skip_fraction``, no two consecutive, at least two kept (:class:`InputError`)."""
        p = self.parser.path
        bad_rows = self.bad_rows
        if bad_rows:
            allowed = max(1, int(math.floor(max_skip_fraction * self.n_act)))
            if self.first_consecutive is not None or len(bad_rows) > allowed:
                b = self.first_consecutive or bad_rows[0]
                why = ("consecutive bad actuator rows (a gap in the data)" if self.first_consecutive else
                       f"{len(bad_rows)} bad actuator rows, more than the {allowed} "
                       f"({max_skip_fraction:.0%}) that may be skipped")
                raise InputError(_where(p, b.line, b.column), b.value,
                                 f"valid actuator data ({b.reason}; {why})")
        if K < 2:
            raise InputError(_where(p), f"{K} usable actuator rows",
                             "at least two actuator rows (t, y1.., u1.. or T1..)")

    def messages(self, time_msgs: list[str], peak) -> list[str]:
        """Every warning of the load, in order: the parser's, ``time_msgs``
        (:func:`check_time_scale`), a large force (``peak``: ``(|u|, line, tendon index)``
        of the first largest force), skipped rows, dropped mocap samples, clipped forces."""
        P = self.parser
        p = P.path
        msgs = list(P.messages) + list(time_msgs)
        f, line, k = peak
        if f > FORCE_WARN_FRACTION * P.fmax:
            msgs.append(f"{_where(p, line, f'{P.fam}{k + 1}')}: a force of {f:g} N is large "
                        "for a soft manipulator (are the forces in mN?)")
        bad_rows = self.bad_rows
        if bad_rows:
            first = "; ".join(s.describe() for s in bad_rows[:3])
            more = f" (and {len(bad_rows) - 3} more)" if len(bad_rows) > 3 else ""
            msgs.append(f"{_where(p)}: skipped {len(bad_rows)} isolated bad actuator row(s): {first}{more}")
        if self.mocap_skips:
            ms = self.mocap_skips
            first = "; ".join(s.describe() for s in ms[:3])
            more = f" (and {len(ms) - 3} more)" if len(ms) > 3 else ""
            msgs.append(f"{_where(p)}: dropped {len(ms)} bad motion-capture sample(s): {first}{more}")
        if self.clipped:
            msgs.append(f"{_where(p)}: {self.clipped} force reading(s) within {P.force_tolerance:g} N above zero "
                        "read as zero tension (load-cell noise)")
        return msgs

    def skipped(self) -> list[SkippedSample]:
        """Every skipped sample, by line."""
        return sorted(self.bad_rows + self.mocap_skips, key=lambda s: s.line)

    def finish(self, max_skip_fraction: float = DEFAULT_MAX_SKIP_FRACTION, warn: bool = True,
               stacklevel: int = 3) -> Recording:
        P = self.parser
        p, n = P.path, P.n
        K = len(self.t)
        self.check_rows(max_skip_fraction, K)
        t = np.frombuffer(self.t, dtype=float).copy()
        lines = np.frombuffer(self.lines, dtype=np.int64).astype(int, copy=False)
        u = np.frombuffer(self.u, dtype=float).reshape(K, n)
        msgs = self.messages(check_time_scale(p, t, lines), force_peak(u, lines))
        if warn:
            for m in msgs:
                warnings.warn(m, RecordingWarning, stacklevel=stacklevel)
        M = len(self.mt)
        # views of the one buffer (no copy: loading never holds the motion capture twice)
        tip, mk, fext, base = split_positions(P, np.frombuffer(self.mpos, dtype=float), M)
        return Recording(t, np.frombuffer(self.y, dtype=float).reshape(K, n).copy(),
                         u.copy(),
                         np.frombuffer(self.mt, dtype=float).copy(), tip, P.marker_X, mk, self.skipped(),
                         self.clipped, P.metadata, P.fam, lines, p, msgs, fext, base)


def force_peak(u: np.ndarray, lines) -> tuple[float, int, int]:
    """``(|u|, file line, tendon index)`` of the first largest force of ``u`` (K, n) (row-major
    order, as ``np.argmax``); ``(-1, 0, 0)`` without samples."""
    if u.size == 0:
        return -1.0, 0, 0
    i, k = np.unravel_index(int(np.argmax(np.abs(u))), u.shape)
    return float(abs(u[i, k])), int(lines[i]), int(k)


def split_positions(P: RecordingParser, flat: np.ndarray, M: int):
    """``(tip (M, 3), markers (M, nm, 3), fext (M, 3) or None, base wrench (M, 6) or None)``
    of the mocap numbers ``flat`` (M x triples x 3, the parser's triple order): views of
    ``flat`` where possible, ``NaN`` where a row had none."""
    ntr = len(P.triples)
    pos = flat.reshape(M, ntr, 3) if M else np.zeros((0, ntr, 3))
    nm = len(P.ms)
    tip = pos[:, 0, :] if P.tip_present else np.full((M, 3), np.nan)
    m0 = 1 if P.tip_present else 0
    mk = pos[:, m0:m0 + nm, :]
    fext = pos[:, -1, :] if P.fext_present else None
    base = None
    if any(P.base_present.values()):
        base = np.full((M, 6), np.nan)
        j = m0 + nm
        for i, key in enumerate(_BASE):
            if P.base_present[key]:
                base[:, 3 * i:3 * i + 3] = pos[:, j, :]
                j += 1
    return tip, mk, fext, base


_NAN3 = (math.nan, math.nan, math.nan)


def measurement_readings(rec: Recording, measurement) -> np.ndarray:
    """The readings (K, ny) of ``measurement`` (a
    :class:`~tendoscope.model.measurement.Measurement`) at the actuator rows of ``rec``, by
    its ``columns``: ``y<k>`` from :attr:`Recording.y_a`, any other column from
    ``rec.sensors`` (a dict column -> (K,) array; :class:`InputError` naming the column
    when the recording has none)."""
    if list(measurement.columns) == [f"y{k + 1}" for k in range(rec.n_tendons)]:
        return rec.y_a   # the tendon lengths in order: the recording's own array, no copy
    cols = []
    extra = getattr(rec, "sensors", None) or {}
    for c in measurement.columns:
        mt = _COL_Y.match(c)
        if mt and 1 <= int(mt.group(1)) <= rec.n_tendons:
            cols.append(rec.y_a[:, int(mt.group(1)) - 1])
        elif c in extra:
            cols.append(np.asarray(extra[c], dtype=float).reshape(len(rec.t)))
        else:
            raise InputError(f"{rec.path}: column {c}", "missing",
                             f"the column of the observer's {c!r} reading")
    return np.stack(cols, axis=1) if cols else np.zeros((len(rec.t), 0))


def check_time_scale(path, t: np.ndarray, lines: np.ndarray) -> list[str]:
    """Unit checks of actuator time stamps ``t`` [s] (at their file ``lines``): the median
    sample rate within :data:`tendoscope.limits.LIMITS` ``sample_rate`` (else the times
    look like ms or us: :class:`InputError` on column ``t``), no interval longer than
    ``time_gap`` (error naming the line); warnings (returned) for intervals longer than
    :data:`GAP_WARN_FACTOR` median intervals."""
    dt = np.diff(t)
    i = int(np.argmax(dt))
    dmax = dt[i]
    med = float(np.median(dt, overwrite_input=True))   # partitions dt in place: its order is not used below
    rate = 1.0 / med
    lo, hi = limits.LIMITS["sample_rate"].lo, limits.LIMITS["sample_rate"].hi
    if not lo <= rate <= hi:
        hint = ""
        for unit, f in (("milliseconds", 1e-3), ("microseconds", 1e-6), ("nanoseconds", 1e-9)):
            if lo <= rate / f <= hi:
                hint = f"; the time stamps look like {unit}: multiply by {f:g}"
                break
        raise InputError(_where(path, None, "t"), f"a median sample interval of {med:g} s ({rate:.3g} Hz)",
                         f"an actuator sample rate in [{lo:g}, {hi:g}] Hz [s]{hint}")
    gmax = limits.LIMITS["time_gap"].hi
    if dmax > gmax:
        raise InputError(_where(path, int(lines[i + 1]), "t"), float(t[i + 1]),
                         f"at most {gmax:g} s after the previous actuator sample (line {int(lines[i])}, "
                         f"t = {t[i]:.9g} s): a gap of {dmax:.4g} s; split the recording there")
    msgs = []
    if dmax > GAP_WARN_FACTOR * med:
        big = int(np.sum(dt > GAP_WARN_FACTOR * med))
        msgs.append(f"{_where(path, int(lines[i + 1]), 't')}: a gap of {dmax:.4g} s between actuator samples "
                    f"({dmax / med:.0f} x the median interval {med:.3g} s; {big} such gap(s))")
    return msgs


def load_recording(path, n_tendons: int | None = None, *, robot_length: float | None = None,
                   max_length_change: float | None = None, max_position: float | None = None,
                   force_tolerance: float = DEFAULT_FORCE_TOLERANCE,
                   max_skip_fraction: float = DEFAULT_MAX_SKIP_FRACTION,
                   warn: bool = True) -> Recording:
    """Read a recording CSV (format in the module docstring), streaming: memory grows with
    the number of samples kept (8 bytes per number), not with the file's text.

    Parameters
    ----------
    path : file path, or ``-`` for standard input (a FIFO or pipe works too).
    n_tendons : number of tendons of the robot (``None``: as many as ``y<k>`` columns).
    robot_length : robot length ``L`` [m], for the unit checks (default limits: 0.1 m
        tendon length change and 1 m position coordinates) and marker arc lengths <= L.
    max_length_change, max_position : override the unit-check limits [m].
    force_tolerance : [N] largest pushing force read as zero-tension noise.
    max_skip_fraction : largest fraction of actuator rows that may be skipped.
    warn : issue a :class:`RecordingWarning` for skipped samples / clipped forces.

    Raises
    ------
    InputError
        For a bad file, naming the line and the column.
    """
    p = os.fspath(path)
    parser = RecordingParser(p, n_tendons, robot_length=robot_length, max_length_change=max_length_change,
                             max_position=max_position, force_tolerance=force_tolerance)
    metadata, header, header_line, rows = stream_table(p, "recording")
    try:
        parser.set_header(metadata, header, header_line)
        acc = RecordingAccumulator(parser)
        add, row = acc.add, parser.row
        for lineno, cells in rows:
            add(row(lineno, cells))
    finally:
        rows.close() if hasattr(rows, "close") else None
    return acc.finish(max_skip_fraction, warn)


# --------------------------------------------------------------------------- saving


def save_recording(path, rec: Recording, *, tension_columns: bool = False,
                   t_decimals: int | None = 5, y_decimals: int | None = 7,
                   force_decimals: int | None = 4, position_decimals: int | None = 5) -> None:
    """Write ``rec`` in the recording CSV format, atomically.

    Actuator samples and mocap samples are merged by time (rows with equal time stamps,
    to within ``0.5e-{t_decimals}`` s, become one row). A mocap sample with no finite
    triple (a dropout) is not written unless an actuator sample has its time (its cells
    are then empty). ``tension_columns`` writes
    ``T1..Tn`` instead of ``u1..un``. Metadata: ``rec.metadata`` (``markers`` is rewritten
    from ``rec.marker_X``). Numbers are written with fixed decimals: ``t`` [s], ``y`` [m],
    forces [N], positions [m]; a ``*_decimals`` of ``None`` writes ``repr`` (every float64
    reads back exactly).
    """
    n = rec.n_tendons
    nm = len(rec.marker_X)
    has_tip = rec.has_tip
    lines = [f"# {FORMAT_TAG}"]
    meta = {k: v for k, v in rec.metadata.items() if k not in ("markers",)}
    if nm:
        meta["markers"] = ", ".join(f"{x:.10g}" for x in rec.marker_X)
    for k, v in meta.items():
        if "\n" in str(v) or ":" in k or not k:
            raise InputError(f"metadata[{k!r}]", v, "a one-line value and a key without ':'")
        lines.append(f"# {k}: {v}")
    fam = "T" if tension_columns else "u"
    head = ["t"] + [f"y{k}" for k in range(1, n + 1)] + [f"{fam}{k}" for k in range(1, n + 1)]
    if has_tip:
        head += list(_TIP)
    for i in range(1, nm + 1):
        head += [f"m{i}_{a}" for a in _AX]
    has_base = rec.base_wrench is not None
    if has_base:
        head += list(_BASE_COLS)
    has_fext = rec.fext is not None
    if has_fext:
        head += list(_FEXT)
    lines.append(",".join(head))
    tf, yf, ff, pf = ("{!r}" if d is None else f"{{:.{d}f}}"   # None: repr, exact round trip
                      for d in (t_decimals, y_decimals, force_decimals, position_decimals))
    scale = 10.0 ** (t_decimals if t_decimals is not None else 0)

    def tkey(v):   # rows merged on equal written times (exactly equal times with repr)
        return float(v) if t_decimals is None else int(round(v * scale))

    keys: dict = {}
    for k in range(rec.n_samples):
        keys.setdefault(tkey(rec.t[k]), [None, None])[0] = k
    for j in range(len(rec.mocap_t)):
        key = tkey(rec.mocap_t[j])
        usable = (has_tip and bool(np.all(np.isfinite(rec.tip[j])))) or \
            (nm > 0 and bool(np.any(np.all(np.isfinite(rec.markers[j]), axis=1)))) or \
            (has_fext and bool(np.all(np.isfinite(rec.fext[j])))) or \
            (has_base and bool(np.any(np.isfinite(rec.base_wrench[j]))))
        if not usable and key not in keys:
            continue   # a dropout with no actuator sample at its time: nothing to write
        keys.setdefault(key, [None, None])[1] = j

    def fmt(fmt_, v):
        s = fmt_.format(float(v))
        return "0" + s[2:] if s.startswith("-0") and float(s) == 0.0 else s

    nmcell = (3 if has_tip else 0) + 3 * nm + (6 if has_base else 0) + (3 if has_fext else 0)
    for key in sorted(keys):
        k, j = keys[key]
        tval = rec.t[k] if k is not None else rec.mocap_t[j]
        cells = [fmt(tf, tval)]
        if k is not None:
            cells += [fmt(yf, v) for v in rec.y_a[k]]
            f = -rec.u_a[k] if tension_columns else rec.u_a[k]
            cells += [fmt(ff, v) for v in f]
        else:
            cells += [""] * (2 * n)
        if j is not None:
            trip = []
            if has_tip:
                trip.append(rec.tip[j])
            trip += [rec.markers[j, i] for i in range(nm)]
            if has_base:
                trip += [rec.base_wrench[j, :3], rec.base_wrench[j, 3:]]
            if has_fext:
                trip.append(rec.fext[j])
            for v in trip:
                if np.all(np.isfinite(v)):
                    cells += [fmt(pf, x) for x in v]
                else:
                    cells += ["", "", ""]
        else:
            cells += [""] * nmcell
        while len(cells) > 1 + 2 * n and cells[-1] == "":
            cells.pop()
        lines.append(",".join(cells))
    atomic_write_text(path, "\n".join(lines) + "\n")
