"""The per-line rules of the recording CSV format (``experiment.recording_rows``): a
:class:`RecordingParser` turns one line into a :class:`RecordingRow` (actuator, mocap, bad or
gap), usable on a live source one line at a time. The format and the whole-file policy are
documented in :mod:`tendoscope.experiment.recording`, which re-exports these names."""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

from tendoscope import limits
from tendoscope.errors import InputError
from tendoscope.experiment.recording_types import SkippedSample
from tendoscope.experiment.table import (
    _num,
    _parse_vector,
    _where,
    check_position,
    header_columns,
    length_change_limit,
    pad_row,
    position_limit,
)
from tendoscope.limits import MAX_CELL_CHARS, MAX_LINE_CHARS

DEFAULT_FORCE_TOLERANCE = 0.05
"""[N] forces ``0 < u <= this`` are load-cell noise around zero tension (clipped to 0)."""


_TIP = ("tip_x", "tip_y", "tip_z")
_FEXT = ("Fext_x", "Fext_y", "Fext_z")
_BASE = {"Fb": ("Fb_x", "Fb_y", "Fb_z"), "Mb": ("Mb_x", "Mb_y", "Mb_z")}   # base wrench [N], [N m]
_BASE_COLS = _BASE["Fb"] + _BASE["Mb"]
_AX = ("x", "y", "z")
_COL_Y = re.compile(r"^y(\d+)$")
_COL_U = re.compile(r"^u(\d+)$")
_COL_T = re.compile(r"^T(\d+)$")
_COL_M = re.compile(r"^m(\d+)_([xyz])$")

_NO_SKIPS: list = []   # shared, never modified


FORCE_WARN_FRACTION = 0.1
"""Forces above this fraction of the force limit (:data:`tendoscope.limits.LIMITS`
``force``, i.e. 1000 N) are plausible but large for a soft manipulator: a warning asks
whether the column is in mN."""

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

    :func:`~tendoscope.experiment.recording.load_recording` streams a file through it; a live source can use it directly::

        parser = RecordingParser("live", n_tendons=3, robot_length=0.25)
        for line in source:                 # text lines, in order, with or without '\\n'
            row = parser.feed(line)         # None for comments/blank/header lines
            if row is not None and row.kind == "actuator":
                observer.update(row.t, row.y, row.u)

    Structural problems (header, a time cell, time not increasing, a value that looks like
    millimetres or mN) raise :class:`InputError` naming the line and column; row problems
    return ``kind == "bad"`` with :attr:`RecordingRow.problem`. The skip policy over a
    whole file (isolated bad rows, at most ``max_skip_fraction``) and the time-scale checks
    are :class:`~tendoscope.experiment.recording.RecordingAccumulator`'s, used by :func:`~tendoscope.experiment.recording.load_recording`.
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
            if name == "t" or name in _TIP or name in _FEXT or name in _BASE_COLS:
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
        base_present = {}
        for key, names in _BASE.items():
            got = [c for c in names if c in cols]
            if got and len(got) != 3:
                miss = [c for c in names if c not in cols][0]
                raise InputError(_where(p, header_line, miss), "missing", f"all of {', '.join(names)}")
            base_present[key] = bool(got)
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
        self.base_present = base_present
        for key, names in _BASE.items():   # after the markers, before Fext
            if base_present[key]:
                self.triples.append((key, [cols[c] for c in names]))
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
            if name not in ("Fext", "Fb", "Mb"):   # forces and moments, not positions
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
