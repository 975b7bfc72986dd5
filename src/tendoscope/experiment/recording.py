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
import re
import warnings
from array import array
from dataclasses import dataclass, field

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError
from tendoscope.fileio import atomic_write, atomic_write_text, check_output_file  # noqa: F401  (re-exported)
from tendoscope.limits import MAX_CELL_CHARS, MAX_LINE_CHARS

FORMAT_TAG = "tendoscope recording v1"
"""First comment line written by :func:`save_recording`."""

DEFAULT_FORCE_TOLERANCE = 0.05
"""[N] forces ``0 < u <= this`` are load-cell noise around zero tension (clipped to 0)."""

DEFAULT_MAX_SKIP_FRACTION = 0.01
"""Largest fraction of actuator rows that may be skipped (isolated bad rows) [-]."""

_TIP = ("tip_x", "tip_y", "tip_z")
_FEXT = ("Fext_x", "Fext_y", "Fext_z")
_AX = ("x", "y", "z")
_COL_Y = re.compile(r"^y(\d+)$")
_COL_U = re.compile(r"^u(\d+)$")
_COL_T = re.compile(r"^T(\d+)$")
_COL_M = re.compile(r"^m(\d+)_([xyz])$")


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


FORCE_WARN_FRACTION = 0.1
"""Forces above this fraction of the force limit (:data:`tendoscope.limits.LIMITS`
``force``, i.e. 1000 N) are plausible but large for a soft manipulator: a warning asks
whether the column is in mN."""

GAP_WARN_FACTOR = 50.0
"""An actuator-sample interval longer than this many median intervals gets a warning."""


@dataclass(slots=True)
class RecordingRow:
    """One data line of a recording, validated by :class:`RecordingParser`.

    ``kind``: ``"actuator"`` (``y`` [m] and ``u`` [N, u = -T] filled), ``"mocap"`` (positions
    only), ``"bad"`` (an actuator row with a problem: ``problem``; its usable positions are
    still given) or ``"gap"`` (nothing but ``t``). ``positions``: one entry per triple (the tip
    first if present, then markers ``m1``, ..., then the ground-truth force ``Fext`` [N] if
    present), ``[x, y, z]`` [m] or ``None``; ``None`` as a
    whole if no triple is usable. ``mocap_skips``: the dropped triples. ``clipped``: force
    cells within the tolerance above zero that were read as zero."""

    line: int
    t: float
    kind: str
    y: list | None = None
    u: list | None = None
    positions: list | None = None
    problem: SkippedSample | None = None
    mocap_skips: list = field(default_factory=list)
    clipped: int = 0


class RecordingParser:
    """The recording format's header and row rules, one line at a time (no file access).

    ``load_recording`` streams a file through it; a live source can use it directly::

        parser = RecordingParser("live", n_tendons=3, robot_length=0.25)
        for line in source:                 # text lines, in order, with or without '\\n'
            row = parser.feed(line)         # None for comments/blank/header lines
            if row is not None and row.kind == "actuator":
                observer.update(row.t, row.y, row.u)

    Structural problems (header, a time cell, time not increasing, a value that looks like
    millimetres or mN) raise :class:`InputError` naming the line and column; row problems
    return ``kind == "bad"`` with :attr:`RecordingRow.problem`. The skip policy over a
    whole file (isolated bad rows, at most ``max_skip_fraction``) and the time-scale checks
    are :class:`RecordingAccumulator`'s, used by :func:`load_recording`.
    """

    def __init__(self, source="recording", n_tendons: int | None = None, *,
                 robot_length: float | None = None, max_length_change: float | None = None,
                 max_position: float | None = None, force_tolerance: float = DEFAULT_FORCE_TOLERANCE):
        self.path = os.fspath(source)
        self.n_tendons_arg = n_tendons
        self.robot_length = robot_length
        self.ymax = length_change_limit(robot_length, max_length_change)
        self.pmax = position_limit(robot_length, max_position)
        self.fmax = limits.LIMITS["force"].hi
        self.force_tolerance = force_tolerance
        self.metadata: dict[str, str] = {}
        self.header: list[str] | None = None
        self.header_line = 0
        self.lineno = 0
        self.t_prev, self.line_prev = -math.inf, None
        self.messages: list[str] = []

    # ------------------------------------------------------------------ lines

    def feed(self, line: str, lineno: int | None = None) -> RecordingRow | None:
        """Take one physical line (``lineno``: its 1-based number, default: the next);
        returns the validated row, or ``None`` for comment, blank and header lines."""
        self.lineno = self.lineno + 1 if lineno is None else lineno
        if len(line) > MAX_LINE_CHARS:
            raise InputError(_where(self.path, self.lineno), f"a line of {len(line)} characters",
                             f"lines of at most {MAX_LINE_CHARS} characters")
        s = line.strip()
        if self.lineno == 1 and s.startswith("\ufeff"):
            s = s[1:].strip()
        if not s:
            return None
        if s[0] == "#":
            if self.header is None:
                key, sep, val = s[1:].partition(":")
                if sep and key.strip():
                    self.metadata[key.strip().lower()] = val.strip()
            return None
        cells = [c.strip() for c in s.split(",")]
        if self.header is None:
            self.set_header(self.metadata, cells, self.lineno)
            return None
        return self.row(self.lineno, cells)

    # ------------------------------------------------------------------ header

    def set_header(self, metadata: dict, header: list[str] | None, header_line: int) -> None:
        """Resolve the columns (structural checks; :class:`InputError` naming the column)."""
        p = self.path
        self.metadata = metadata
        if header is None:
            raise InputError(_where(p), "no header line", "a header row of column names (t, y1, u1 or T1, ...)")
        self.header, self.header_line = header, header_line
        cols = header_columns(p, header, header_line)
        if "t" not in cols:
            raise InputError(_where(p, header_line, "t"), "missing", "a time column 't' [s]")
        ys, us, Ts, ms, unknown = {}, {}, {}, {}, []
        for name, j in cols.items():
            if name == "t" or name in _TIP or name in _FEXT:
                continue
            for rx, d in ((_COL_Y, ys), (_COL_U, us), (_COL_T, Ts)):
                mt = rx.match(name)
                if mt:
                    d[int(mt.group(1))] = j
                    break
            else:
                mt = _COL_M.match(name)
                if mt:
                    ms.setdefault(int(mt.group(1)), {})[mt.group(2)] = j
                else:
                    unknown.append(name)
        if not ys:
            raise InputError(_where(p, header_line, "y1"), "missing",
                             "tendon length change columns y1..yn [m]")
        n = max(ys) if self.n_tendons_arg is None else int(self.n_tendons_arg)
        want = set(range(1, n + 1))
        _check_family(p, header_line, ys, want, "y", f"tendon length change columns y1..y{n} [m] for {n} tendon(s)")
        if us and Ts:
            raise InputError(_where(p, header_line, "u1/T1"), "both u and T columns",
                             "either actuator forces u1..un [N] or tensions T1..Tn [N], not both")
        if not us and not Ts:
            raise InputError(_where(p, header_line, "u1"), "missing",
                             f"actuator force columns u1..u{n} [N] (or tensions T1..T{n} [N])")
        fam, fcols = ("u", us) if us else ("T", Ts)
        _check_family(p, header_line, fcols, want, fam, f"force columns {fam}1..{fam}{n} [N] for {n} tendon(s)")
        tip_present = [c for c in _TIP if c in cols]
        if tip_present and len(tip_present) != 3:
            miss = [c for c in _TIP if c not in cols][0]
            raise InputError(_where(p, header_line, miss), "missing", "all of tip_x, tip_y, tip_z [m]")
        fext_present = [c for c in _FEXT if c in cols]
        if fext_present and len(fext_present) != 3:
            miss = [c for c in _FEXT if c not in cols][0]
            raise InputError(_where(p, header_line, miss), "missing", "all of Fext_x, Fext_y, Fext_z [N]")
        if ms:
            if sorted(ms) != list(range(1, len(ms) + 1)):
                raise InputError(_where(p, header_line, "m<i>_*"), sorted(ms),
                                 "markers numbered 1, 2, ... consecutively")
            for i, d in sorted(ms.items()):
                if set(d) != set(_AX):
                    miss = [a for a in _AX if a not in d][0]
                    raise InputError(_where(p, header_line, f"m{i}_{miss}"), "missing",
                                     f"all of m{i}_x, m{i}_y, m{i}_z [m]")
            if "markers" not in metadata:
                raise InputError(_where(p, header_line, "m1_x"), "no '# markers:' comment",
                                 f"a '# markers: X1, ..., X{len(ms)}' comment line [m] before the header")
        marker_X: tuple[float, ...] = ()
        if "markers" in metadata:
            marker_X = _parse_vector("markers", metadata["markers"], len(ms), "m", p) if ms else ()
            if ms and any(x < 0 for x in marker_X):
                raise InputError(_where(p) + " '# markers:'", metadata["markers"], "arc lengths >= 0 [m]")
            L = self.robot_length
            if L is not None and any(x > L * (1 + 1e-9) for x in marker_X):
                raise InputError(_where(p) + " '# markers:'", metadata["markers"],
                                 f"arc lengths within the robot length L = {L:g} m "
                                 "(values this large look like millimetres)")
        if "gravity" in metadata:
            check_gravity(_parse_vector("gravity", metadata["gravity"], 3, "m/s^2", p), p)
        if unknown:
            self.messages.append(f"{_where(p, header_line)}: ignored unknown column(s) {', '.join(unknown)}")
        self.n, self.fam, self.cols, self.ms, self.marker_X = n, fam, cols, ms, marker_X
        self.tip_present = bool(tip_present)
        self.fext_present = bool(fext_present)
        self.act_names = [f"y{k}" for k in range(1, n + 1)] + [f"{fam}{k}" for k in range(1, n + 1)]
        self.act_idx = [ys[k] for k in range(1, n + 1)] + [fcols[k] for k in range(1, n + 1)]
        self.triples: list[tuple[str, list[int]]] = []
        if tip_present:
            self.triples.append(("tip", [cols[c] for c in _TIP]))
        for i in range(1, len(ms) + 1):
            self.triples.append((f"m{i}", [ms[i][a] for a in _AX]))
        if fext_present:
            self.triples.append(("Fext", [cols[c] for c in _FEXT]))   # last: a force [N]
        self.ncol = len(header)
        self.t_col = cols["t"]
        self._mocap_idx = [j for _, idx in self.triples for j in idx]

    # ------------------------------------------------------------------ rows

    def row(self, lineno: int, cells: list[str]) -> RecordingRow:
        """Validate one data row (cells stripped) after the header."""
        if len(cells) != self.ncol:
            cells = pad_row(self.path, lineno, cells, self.ncol)
        # fast path: a clean actuator row (strict ASCII, short cells, all numbers, no
        # clipping, in range); anything else takes the careful path below
        joined = ",".join(cells)
        if joined.isascii() and "_" not in joined and max(map(len, cells)) <= MAX_CELL_CHARS:
            try:
                tv = float(cells[self.t_col])
                vals = [float(cells[j]) for j in self.act_idx]
            except ValueError:
                vals = None
            if vals is not None and tv > self.t_prev and math.isfinite(tv) and all(map(math.isfinite, vals)):
                n = self.n
                y, f = vals[:n], vals[n:]
                if self.fam == "u":
                    ok = max(f) <= 0.0 and min(f) >= -self.fmax
                    u = f
                else:
                    ok = min(f) >= 0.0 and max(f) <= self.fmax
                    u = [-v for v in f]
                if ok and max(map(abs, y)) <= self.ymax:
                    self.t_prev, self.line_prev = tv, lineno
                    if self._mocap_idx and any(cells[j] for j in self._mocap_idx):
                        positions, skips = self._positions(lineno, tv, cells)
                        return RecordingRow(lineno, tv, "actuator", y, u, positions, None, skips, 0)
                    return RecordingRow(lineno, tv, "actuator", y, u, None, None, _NO_SKIPS, 0)
        return self._row_careful(lineno, cells)

    def _positions(self, lineno, tv, cells):
        """``(positions or None, dropped triples, any mocap cell filled)`` of a row."""
        pos = []
        any_pos = False
        any_mocap = False
        skips = []
        for name, idx in self.triples:
            raw = [cells[j] for j in idx]
            if raw[0] == "" and raw[1] == "" and raw[2] == "":
                pos.append(None)
                continue
            any_mocap = True
            vals = [_num(c) for c in raw]
            probs = [(a, c, pr) for a, c, (_, pr) in zip(_AX, raw, vals, strict=True) if pr]
            if probs:
                a, c, pr = probs[0]
                why = "incomplete position triple" if pr == "empty" else f"position {pr}"
                skips.append(SkippedSample(lineno, tv, f"{name}_{a}", _clip(c), why, "mocap"))
                pos.append(None)
                continue
            v = [x for x, _ in vals]
            if name != "Fext":   # a force [N], not a position
                for a, x in zip(_AX, v, strict=True):
                    check_position(self.path, lineno, f"{name}_{a}", x, self.pmax)
            pos.append(v)
            any_pos = True
        self._any_mocap = any_mocap
        return (pos if any_pos else None), skips

    def _row_careful(self, lineno: int, cells: list[str]) -> RecordingRow:
        p, n = self.path, self.n
        tc = cells[self.t_col]
        tv, prob = _num(tc)
        if prob:
            raise InputError(_where(p, lineno, "t"), tc, "a finite time [s]")
        if not tv > self.t_prev:
            raise InputError(_where(p, lineno, "t"), tv,
                             f"a time later than {self.t_prev:.9g} s (line {self.line_prev}): time must be strictly increasing")
        self.t_prev, self.line_prev = tv, lineno
        positions, skips = self._positions(lineno, tv, cells)
        any_mocap = self._any_mocap
        # ------- actuator cells
        raw = [cells[j] for j in self.act_idx]
        if all(c == "" for c in raw):
            if any_mocap:
                return RecordingRow(lineno, tv, "mocap", positions=positions, mocap_skips=skips)
            gap = SkippedSample(lineno, tv, self.act_names[0], "", "row without data (gap)", "actuator")
            return RecordingRow(lineno, tv, "gap", problem=gap, mocap_skips=skips)
        problem = None
        vals = []
        for name, c in zip(self.act_names, raw, strict=True):
            v, pr = _num(c)
            if pr:
                problem = (name, c, "empty cell (gap)" if pr == "empty" else pr)
                break
            if name[0] == "y":
                if abs(v) > self.ymax:
                    raise InputError(_where(p, lineno, name), v,
                                     f"a tendon length change within {self.ymax:g} m [m] "
                                     "(values this large look like millimetres)")
            elif abs(v) > self.fmax:
                hint = "; values this large look like millinewtons: divide by 1000" if abs(v) <= 1e3 * self.fmax else ""
                raise InputError(_where(p, lineno, name), v,
                                 f"a force within {self.fmax:g} N [N] (tendoscope.limits{hint})")
            vals.append(v)
        clipped = 0
        u = []
        if problem is None:
            tol = self.force_tolerance
            for k, v in enumerate(vals[n:]):
                uk = v if self.fam == "u" else -v
                if uk > tol:
                    what = (f"a pushing force u = {v:g} N > 0 (tendons only pull: u <= 0)" if self.fam == "u"
                            else f"a negative tension T = {v:g} N (tendons only pull: T >= 0)")
                    problem = (f"{self.fam}{k + 1}", raw[n + k], what)
                    break
                if uk > 0:
                    clipped += 1
                    uk = 0.0
                u.append(uk)
        if problem is not None:
            bad = SkippedSample(lineno, tv, problem[0], _clip(problem[1]), problem[2], "actuator")
            return RecordingRow(lineno, tv, "bad", positions=positions, problem=bad, mocap_skips=skips)
        return RecordingRow(lineno, tv, "actuator", vals[:n], u, positions, None, skips, clipped)


def _check_family(path, header_line, got: dict, want: set, prefix: str, expected: str) -> None:
    """Columns ``prefix1..prefixn`` exactly (:class:`InputError` naming the first missing or
    unexpected one)."""
    if set(got) != want:
        miss = sorted(want - set(got))
        extra = sorted(set(got) - want)
        col = f"{prefix}{miss[0]}" if miss else f"{prefix}{extra[0]}"
        raise InputError(_where(path, header_line, col), "missing" if miss else "unexpected", expected)


def _clip(text: str) -> str:
    """A cell as kept in :class:`SkippedSample` (long cells cut to the echo limit)."""
    return text if len(text) <= limits.MAX_ECHO_CHARS else text[: limits.MAX_ECHO_CHARS] + "..."


def check_gravity(g, path=None):
    """A gravity vector [m/s^2] within :data:`tendoscope.limits.LIMITS` ``gravity``;
    :class:`InputError` saying when it looks like mm/s^2."""
    norm = math.hypot(*g)
    hi = limits.LIMITS["gravity"].hi
    if norm > hi:
        hint = " (this looks like mm/s^2: divide by 1000)" if 1e3 * 1.0 <= norm <= 1e3 * hi else ""
        raise InputError(f"{_where(path)} '# gravity:'", ", ".join(f"{v:g}" for v in g),
                         f"a gravity vector with |g| <= {hi:g} m/s^2{hint}")
    return g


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

    def finish(self, max_skip_fraction: float = DEFAULT_MAX_SKIP_FRACTION, warn: bool = True,
               stacklevel: int = 3) -> Recording:
        P = self.parser
        p, n = P.path, P.n
        msgs = list(P.messages)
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
        K = len(self.t)
        if K < 2:
            raise InputError(_where(p), f"{K} usable actuator rows",
                             "at least two actuator rows (t, y1.., u1.. or T1..)")
        t = np.frombuffer(self.t, dtype=float).copy()
        lines = np.frombuffer(self.lines, dtype=np.int64).astype(int)
        msgs += check_time_scale(p, t, lines)
        u = np.frombuffer(self.u, dtype=float).reshape(K, n)
        i, k = np.unravel_index(int(np.argmax(np.abs(u))), u.shape)
        if abs(u[i, k]) > FORCE_WARN_FRACTION * P.fmax:
            msgs.append(f"{_where(p, int(lines[i]), f'{P.fam}{k + 1}')}: a force of {abs(u[i, k]):g} N is large "
                        "for a soft manipulator (are the forces in mN?)")
        skipped = sorted(bad_rows + self.mocap_skips, key=lambda s: s.line)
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
        if warn:
            for m in msgs:
                warnings.warn(m, RecordingWarning, stacklevel=stacklevel)
        M = len(self.mt)
        ntr = len(P.triples)
        pos = np.frombuffer(self.mpos, dtype=float).reshape(M, ntr, 3) if M else np.zeros((0, ntr, 3))
        nm = len(P.ms)
        tip = pos[:, 0, :].copy() if P.tip_present else np.full((M, 3), np.nan)
        m0 = 1 if P.tip_present else 0
        mk = pos[:, m0:m0 + nm, :].copy().reshape(M, nm, 3)
        fext = pos[:, -1, :].copy() if P.fext_present else None
        return Recording(t, np.frombuffer(self.y, dtype=float).reshape(K, n).copy(),
                         u.copy(),
                         np.frombuffer(self.mt, dtype=float).copy(), tip, P.marker_X, mk, skipped,
                         self.clipped, P.metadata, P.fam, lines, p, msgs, fext)


_NAN3 = (math.nan, math.nan, math.nan)
_NO_SKIPS: list = []   # shared, never modified


def check_time_scale(path, t: np.ndarray, lines: np.ndarray) -> list[str]:
    """Unit checks of actuator time stamps ``t`` [s] (at their file ``lines``): the median
    sample rate within :data:`tendoscope.limits.LIMITS` ``sample_rate`` (else the times
    look like ms or us: :class:`InputError` on column ``t``), no interval longer than
    ``time_gap`` (error naming the line); warnings (returned) for intervals longer than
    :data:`GAP_WARN_FACTOR` median intervals."""
    dt = np.diff(t)
    med = float(np.median(dt))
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
    i = int(np.argmax(dt))
    gmax = limits.LIMITS["time_gap"].hi
    if dt[i] > gmax:
        raise InputError(_where(path, int(lines[i + 1]), "t"), float(t[i + 1]),
                         f"at most {gmax:g} s after the previous actuator sample (line {int(lines[i])}, "
                         f"t = {t[i]:.9g} s): a gap of {dt[i]:.4g} s; split the recording there")
    msgs = []
    if dt[i] > GAP_WARN_FACTOR * med:
        big = int(np.sum(dt > GAP_WARN_FACTOR * med))
        msgs.append(f"{_where(path, int(lines[i + 1]), 't')}: a gap of {dt[i]:.4g} s between actuator samples "
                    f"({dt[i] / med:.0f} x the median interval {med:.3g} s; {big} such gap(s))")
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
            (has_fext and bool(np.all(np.isfinite(rec.fext[j]))))
        if not usable and key not in keys:
            continue   # a dropout with no actuator sample at its time: nothing to write
        keys.setdefault(key, [None, None])[1] = j

    def fmt(fmt_, v):
        s = fmt_.format(float(v))
        return "0" + s[2:] if s.startswith("-0") and float(s) == 0.0 else s

    nmcell = (3 if has_tip else 0) + 3 * nm + (3 if has_fext else 0)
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
