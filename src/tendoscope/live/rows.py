"""One message of a live stream: the parser, the column layout and the row check.

Every message is untrusted (anyone who can reach the port can send one), so
:func:`parse_message` bounds what it reads before it parses: at most
:data:`~tendoscope.limits.MAX_LINE_CHARS` characters (the recording format's line length),
JSON nesting at most :data:`~tendoscope.limits.MAX_MESSAGE_DEPTH` levels (checked before
``json.loads``, so a deeply nested datagram cannot raise ``RecursionError``), numbers at most
:data:`~tendoscope.limits.MAX_CELL_CHARS` characters (a 400-digit number is a bad message,
not an ``OverflowError``). It never raises: anything it cannot read is the kind ``"bad"``.

The rows carry the recording format of :mod:`tendoscope.experiment.recording` (its
columns, units and per-cell checks), one row at a time: :func:`check_row` runs the
recording loader's own row validator (:class:`~tendoscope.experiment.recording.RecordingParser`,
the one source of truth for the unit checks, the force range of :mod:`tendoscope.limits`
and the load-cell force tolerance).

What differs from loading a file (a live stream cannot be rejected as a whole): every
problem that would make the file loader fail or skip a row makes the live row *skipped and
counted* instead, under one of the reasons in :data:`SKIP_REASONS`.

Optional fields of a JSON sample message (ignored when absent, a bad value makes the
message ``bad``): ``"seq"`` an integer sequence number (gaps are counted as lost
messages), ``"sent"`` the sender's Unix time [s] when it sent the message (the latency is
then measured from it, so time queued in buffers counts), ``"sender"`` a sender id
(string; see the several-senders rule of :mod:`tendoscope.live.engine`).
"""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording import (
    _COL_M,
    _COL_T,
    _COL_U,
    _COL_Y,
    _TIP,
    DEFAULT_FORCE_TOLERANCE,
    RecordingParser,
    header_columns,
    length_change_limit,
    number_cell,
    position_limit,
)
from tendoscope.limits import MAX_CELL_CHARS, MAX_LINE_CHARS, MAX_MESSAGE_DEPTH

SKIP_BAD = "bad"
"""A bad message: unreadable (too long, too deep, a too long number, malformed JSON, a bad
header line), or a bad cell (time not a finite number, an actuator cell empty / not a
number / not finite / looking like millimetres or beyond the force range, a pushing force)."""
SKIP_DUPLICATE = "duplicate"
"""Time equal to the last accepted sample's (a repeated packet)."""
SKIP_OUT_OF_ORDER = "out_of_order"
"""Time earlier than the last accepted sample's by at most the clock-jump threshold (a late
packet); see :mod:`tendoscope.live.engine` for larger backward jumps."""
SKIP_CLOCK = "clock_jump"
"""A sample far before the last accepted one (a sender clock restart, or the last sample was
a wild time stamp), waiting for the resynchronisation rule of :mod:`tendoscope.live.engine`."""
SKIP_SENDER = "other_sender"
"""A message from a second sender (another UDP source address or ``"sender"`` id)."""
SKIP_REASONS = (SKIP_BAD, SKIP_DUPLICATE, SKIP_OUT_OF_ORDER, SKIP_CLOCK, SKIP_SENDER)

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_BRACKET = re.compile(r"[\[\]{}]")


class _TooLong(ValueError):
    pass


def _number(text: str) -> float:
    """A JSON number as a float, refusing number texts over ``MAX_CELL_CHARS``."""
    if len(text) > MAX_CELL_CHARS:
        raise _TooLong(f"a number of {len(text)} characters (at most {MAX_CELL_CHARS})")
    return float(text)


def json_depth(text: str) -> int:
    """Deepest nesting of arrays/objects in JSON ``text`` (brackets in strings ignored);
    linear time, no recursion."""
    if text.count("[") + text.count("{") <= MAX_MESSAGE_DEPTH:
        return text.count("[") + text.count("{")
    stripped = _STRING.sub("", text) if '"' in text else text
    steps = (1 if b in "[{" else -1 for b in _BRACKET.findall(stripped))
    return max(itertools.accumulate(steps, initial=0))


@dataclass(frozen=True)
class Layout:
    """Where the cells of a row are: ``n`` tendons, column indices of ``t``, ``y1..yn``,
    the forces (``fam`` ``"u"`` or ``"T"``) and the tip triple (``None`` without one);
    ``sensors``: the indices of further sensor columns (named ``sensor_names``: the
    ``columns`` of the observer's :class:`~tendoscope.model.measurement.Measurement` beyond
    ``y1..yn``), read after the tendon lengths into :attr:`Sample.y`."""

    n: int
    ncol: int
    t: int
    y: tuple[int, ...]
    f: tuple[int, ...]
    fam: str
    tip: tuple[int, int, int] | None
    header: tuple[str, ...]
    metadata: tuple[tuple[str, str], ...] = ()
    sensors: tuple[int, ...] = ()
    sensor_names: tuple[str, ...] = ()

    @classmethod
    def default(cls, n: int, sensors=()) -> Layout:
        """``t, y1..yn, u1..un, tip_x, tip_y, tip_z`` (then the ``sensors`` columns): the
        layout of JSON messages and of CSV messages sent without a header."""
        head = ["t"] + [f"y{k}" for k in range(1, n + 1)] + [f"u{k}" for k in range(1, n + 1)] + list(_TIP)
        return cls.from_header(head + [c for c in sensors if c not in head], n, sensors=sensors)

    @classmethod
    def from_header(cls, header, n: int, where: str = "stream header", sensors=(), metadata=None) -> Layout:
        """The layout of a recording-format header (:class:`InputError` naming the column
        for a header that the file loader would reject, with the ``metadata`` comments read
        before it, e.g. ``# markers:``); marker and unknown columns are ignored."""
        RecordingParser(where, n).set_header(dict(metadata or {}), _parser_header(header, metadata), 0)
        cols = header_columns(where, list(header), None)
        if "t" not in cols:
            raise InputError(f"{where}, column t", "missing", "a time column 't' [s]")
        ys, us, Ts = {}, {}, {}
        for name, j in cols.items():
            for rx, d in ((_COL_Y, ys), (_COL_U, us), (_COL_T, Ts)):
                m = rx.match(name)
                if m:
                    d[int(m.group(1))] = j
        want = set(range(1, n + 1))
        if set(ys) != want:
            raise InputError(f"{where}, column y", ",".join(f"y{k}" for k in sorted(ys)) or "missing",
                             f"tendon length change columns y1..y{n} [m] for {n} tendon(s)")
        if bool(us) == bool(Ts):
            raise InputError(f"{where}, column u1/T1", "both" if us else "missing",
                             f"either actuator forces u1..u{n} [N] or tensions T1..T{n} [N]")
        fam, fc = ("u", us) if us else ("T", Ts)
        if set(fc) != want:
            raise InputError(f"{where}, column {fam}", ",".join(f"{fam}{k}" for k in sorted(fc)),
                             f"force columns {fam}1..{fam}{n} [N] for {n} tendon(s)")
        tips = [c for c in _TIP if c in cols]
        if tips and len(tips) != 3:
            raise InputError(f"{where}, column tip", ",".join(tips), "all of tip_x, tip_y, tip_z [m]")
        extra = tuple(c for c in sensors if not _COL_Y.match(c))
        for c in extra:
            if c not in cols:
                raise InputError(f"{where}, column {c}", "missing", f"the sensor column {c!r} of the observer's measurement")
        return cls(n, len(header), cols["t"], tuple(ys[k] for k in sorted(ys)),
                   tuple(fc[k] for k in sorted(fc)), fam,
                   tuple(cols[c] for c in _TIP) if tips else None, tuple(header),
                   tuple(sorted((metadata or {}).items())), tuple(cols[c] for c in extra), extra)


@dataclass
class Sample:
    """A checked row: time ``t`` [s]; ``y`` [m] and ``u`` [N] (``None`` for a mocap-only
    row); ``tip`` [m] (``None`` if absent); ``clipped`` forces read as zero tension."""

    t: float
    y: np.ndarray | None
    u: np.ndarray | None
    tip: np.ndarray | None
    clipped: int = 0


@dataclass(frozen=True)
class Limits:
    """The recording format's limits for one robot: ``ymax`` [m] (length changes),
    ``pmax`` [m] (positions), ``force_tolerance`` [N]."""

    ymax: float
    pmax: float
    force_tolerance: float = DEFAULT_FORCE_TOLERANCE

    @classmethod
    def for_length(cls, L: float | None) -> Limits:
        return cls(length_change_limit(L), position_limit(L))


@lru_cache(maxsize=8)
def _parser(layout: Layout, limits: Limits) -> RecordingParser:
    p = RecordingParser("stream", layout.n, max_length_change=limits.ymax, max_position=limits.pmax,
                        force_tolerance=limits.force_tolerance)
    p.set_header(dict(layout.metadata), _parser_header(layout.header, dict(layout.metadata)), 0)
    return p


def _parser_header(header, metadata) -> list[str]:
    """The header as the recording parser should see it: marker columns (not used live)
    renamed to unknown names when no ``# markers:`` comment gives their arc lengths."""
    if metadata and "markers" in metadata:
        return list(header)
    return [f"~{c}" if _COL_M.match(c) else c for c in header]


def check_row(layout: Layout, cells, where: str, t_last: float, limits: Limits):
    """Check one row of cells (strings, stripped) with the recording loader's row rules
    (:class:`~tendoscope.experiment.recording.RecordingParser`).

    Returns ``(sample, None)`` for a usable actuator or mocap row, or ``(None, (reason,
    message))`` for a skipped one, ``reason`` in :data:`SKIP_REASONS`. ``t_last`` is the
    time of the last accepted sample [s] (``-inf``: no time-order check, the caller's
    job); ``where`` names the row in messages.
    """
    if len(cells) > layout.ncol:
        return None, (SKIP_BAD, f"{where}: {len(cells)} cells, expected at most {layout.ncol}")
    cells = list(cells) + [""] * (layout.ncol - len(cells))
    try:
        t = number_cell(where, None, "t", cells[layout.t], "s")
    except InputError as e:
        return None, (SKIP_BAD, str(e))
    if t == t_last:
        return None, (SKIP_DUPLICATE, f"{where}: t = {t:.9g} s repeats the last sample")
    if t < t_last:
        return None, (SKIP_OUT_OF_ORDER, f"{where}: t = {t:.9g} s is before the last sample ({t_last:.9g} s)")
    parser = _parser(layout, limits)
    parser.t_prev, parser.path = -math.inf, where
    try:
        row = parser.row(None, cells)
        extra = [number_cell(where, None, c, cells[j], "sensor unit")
                 for c, j in zip(layout.sensor_names, layout.sensors, strict=True)]
    except InputError as e:
        return None, (SKIP_BAD, str(e))
    tip = None
    if layout.tip is not None and row.positions is not None and row.positions[0] is not None:
        tip = np.array(row.positions[0], dtype=float)
    if row.kind == "mocap":
        if tip is not None:
            return Sample(t, None, None, tip), None
        return None, (SKIP_BAD, f"{where}: a motion-capture row without a tip")
    if row.kind == "gap":
        return None, (SKIP_BAD, f"{where}: row without data (gap)")
    if row.kind == "bad":
        pr = row.problem
        return None, (SKIP_BAD, f"{where}, column {pr.column}: {pr.value!r} -- {pr.reason}")
    return Sample(t, np.array(list(row.y) + extra, dtype=float), np.array(row.u, dtype=float), tip,
                  row.clipped), None


def _cell(v) -> str:
    """A JSON value as a recording cell: numbers exactly (``repr``), ``null`` as empty."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "not-a-number"
    if isinstance(v, int | float):
        return repr(float(v))
    return str(v).strip()


def json_cells(obj, layout: Layout):
    """The cells (in ``layout``, which must be :meth:`Layout.default`) of a JSON sample
    message ``{"t": s, "y": [m, ...], "u": [N, ...] (or "T"), "tip": [x, y, z] m}``;
    ``None`` for a malformed message."""
    if not isinstance(obj, dict) or "t" not in obj:
        return None
    cells = [""] * layout.ncol
    cells[layout.t] = _cell(obj["t"])
    fam = "T" if "T" in obj and "u" not in obj else "u"
    for key, idx in (("y", layout.y), (fam, layout.f), ("tip", layout.tip)):
        v = obj.get(key)
        if v is None:
            continue
        if not isinstance(v, list) or len(v) != len(idx):
            return None
        for j, x in zip(idx, v, strict=True):
            cells[j] = _cell(x)
    if fam == "T":   # tensions: the layout's force columns are u = -T
        for j in layout.f:
            c = cells[j]
            try:
                cells[j] = repr(-float(c)) if c else c
            except ValueError:
                pass
    return cells


def parse_message(text: str):
    """One stream message (stripped): ``("json", obj)``, ``("csv", cells)``,
    ``("comment", text)`` for a ``#`` line, ``("empty", "")`` for a blank one, or
    ``("bad", why)`` for anything unreadable (over :data:`~tendoscope.limits.MAX_LINE_CHARS`
    characters, JSON nested deeper than :data:`~tendoscope.limits.MAX_MESSAGE_DEPTH` or with
    a number over :data:`~tendoscope.limits.MAX_CELL_CHARS` characters, malformed JSON).
    Never raises for any ``str``."""
    if len(text) > MAX_LINE_CHARS:
        return "bad", f"a message of {len(text)} characters (at most {MAX_LINE_CHARS})"
    s = text.strip()
    if not s:
        return "empty", ""
    if s.startswith("#"):
        return "comment", s
    if s.startswith(("{", "[")):
        try:
            d = json_depth(s)
            if d > MAX_MESSAGE_DEPTH:
                return "bad", f"JSON nested {d} levels deep (at most {MAX_MESSAGE_DEPTH})"
            return "json", json.loads(s, parse_int=_number, parse_float=_number)
        except _TooLong as e:
            return "bad", f"JSON with {e}"
        except (ValueError, RecursionError, MemoryError, OverflowError):
            return "bad", "malformed JSON"
    return "csv", [c.strip() for c in s.split(",")]


def finite(x) -> bool:
    return all(math.isfinite(v) for v in np.asarray(x, dtype=float).ravel().tolist())
