"""One sample row of a live stream: the column layout and the row check.

The stream carries the recording format of :mod:`tendoscope.experiment.recording` (its
columns, units and per-cell checks: :func:`~tendoscope.experiment.recording.number_cell`,
:func:`~tendoscope.experiment.recording.check_position`, the unit-check limits and the
load-cell force tolerance), one row at a time. :func:`check_row` is the whole per-row
logic, in one function, so that it can be replaced by the recording loader's row validator
when that is shared.

What differs from loading a file (a live stream cannot be rejected as a whole): every
problem that would make the file loader fail or skip a row makes the live row *skipped and
counted* instead, under one of the reasons in :data:`SKIP_REASONS`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording import (
    _COL_T,
    _COL_U,
    _COL_Y,
    _TIP,
    DEFAULT_FORCE_TOLERANCE,
    check_position,
    header_columns,
    length_change_limit,
    number_cell,
    position_limit,
)

SKIP_BAD = "bad"
"""A bad cell: time not a finite number, an actuator cell empty / not a number / not
finite / looking like millimetres, a pushing force, a malformed message."""
SKIP_DUPLICATE = "duplicate"
"""Time equal to the last accepted sample's (a repeated packet)."""
SKIP_OUT_OF_ORDER = "out_of_order"
"""Time earlier than the last accepted sample's (a late packet)."""
SKIP_REASONS = (SKIP_BAD, SKIP_DUPLICATE, SKIP_OUT_OF_ORDER)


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
    sensors: tuple[int, ...] = ()
    sensor_names: tuple[str, ...] = ()

    @classmethod
    def default(cls, n: int, sensors=()) -> Layout:
        """``t, y1..yn, u1..un, tip_x, tip_y, tip_z`` (then the ``sensors`` columns): the
        layout of JSON messages and of CSV messages sent without a header."""
        head = ["t"] + [f"y{k}" for k in range(1, n + 1)] + [f"u{k}" for k in range(1, n + 1)] + list(_TIP)
        return cls.from_header(head + [c for c in sensors if c not in head], n, sensors=sensors)

    @classmethod
    def from_header(cls, header, n: int, where: str = "stream header", sensors=()) -> Layout:
        """The layout of a recording-format header (:class:`InputError` naming the column
        for a header that the file loader would reject); marker and unknown columns are
        ignored."""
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
                   tuple(cols[c] for c in extra), extra)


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


def check_row(layout: Layout, cells, where: str, t_last: float, limits: Limits):
    """Check one row of cells (strings, stripped) against the recording rules.

    Returns ``(sample, None)`` for a usable actuator or mocap row, or ``(None, (reason,
    message))`` for a skipped one, ``reason`` in :data:`SKIP_REASONS`. ``t_last`` is the
    time of the last accepted sample [s] (``-inf`` before the first); ``where`` names the
    row in messages.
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
    tip = None
    if layout.tip is not None:
        raw = [cells[j] for j in layout.tip]
        if all(c != "" for c in raw):
            try:
                tip = np.array([check_position(where, None, c, number_cell(where, None, c, v, "m"), limits.pmax)
                                for c, v in zip(_TIP, raw, strict=True)])
            except InputError:
                tip = None   # a bad mocap triple is dropped, as in a file
    act = [cells[j] for j in layout.y + layout.f]
    if all(c == "" for c in act):
        if tip is not None:
            return Sample(t, None, None, tip), None
        return None, (SKIP_BAD, f"{where}: row without data (gap)")
    n = layout.n
    try:
        vals = [number_cell(where, None, f"y{k + 1}", c, "m") for k, c in enumerate(act[:n])]
        for k, v in enumerate(vals):
            if abs(v) > limits.ymax:
                raise InputError(f"{where}, column y{k + 1}", v, f"a tendon length change within "
                                 f"{limits.ymax:g} m [m] (values this large look like millimetres)")
        forces = [number_cell(where, None, f"{layout.fam}{k + 1}", c, "N") for k, c in enumerate(act[n:])]
        vals += [number_cell(where, None, c, cells[j], "sensor unit")
                 for c, j in zip(layout.sensor_names, layout.sensors, strict=True)]
    except InputError as e:
        return None, (SKIP_BAD, str(e))
    u = []
    clipped = 0
    for k, v in enumerate(forces):
        uk = v if layout.fam == "u" else -v
        if uk > limits.force_tolerance:
            return None, (SKIP_BAD, f"{where}, column {layout.fam}{k + 1}: got {v:g}, expected "
                          + ("u <= 0 [N] (tendons only pull)" if layout.fam == "u" else "T >= 0 [N]"))
        if uk > 0:
            clipped += 1
            uk = 0.0
        u.append(uk)
    return Sample(t, np.array(vals), np.array(u), tip, clipped), None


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
    """``("json", obj)`` or ``("csv", cells)`` for one stream message (stripped);
    ``("comment", text)`` for a ``#`` line, ``("empty", "")`` for a blank one, and
    ``("bad", text)`` for JSON that does not parse."""
    s = text.strip()
    if not s:
        return "empty", ""
    if s.startswith("#"):
        return "comment", s
    if s.startswith("{"):
        try:
            return "json", json.loads(s)
        except ValueError:
            return "bad", s
    return "csv", [c.strip() for c in s.split(",")]


def finite(x) -> bool:
    return all(math.isfinite(v) for v in np.asarray(x, dtype=float).ravel().tolist())
