"""Reading comma-separated tables with ``#`` comments, shared by the recording format
(:mod:`tendoscope.experiment.recording`) and the identification data
(:mod:`tendoscope.experiment.identify_data`): locating messages (file, line, column), the
table reader (comments, metadata, header), padded rows, number cells and the millimetre
checks of lengths and positions. Every problem raises :class:`~tendoscope.errors.InputError`.
"""

from __future__ import annotations

import math
import os

from tendoscope.errors import InputError

LENGTH_CHANGE_LIMIT = (0.4, 0.1)
"""Unit check of tendon length changes: ``|y| <= 0.4 L`` (0.1 m without a robot length) [m]."""

POSITION_LIMIT = (3.0, 1.0)
"""Unit check of measured positions: ``|coordinate| <= 3 L`` (1 m without a robot length) [m]."""


def _where(path, line=None, column=None) -> str:
    s = os.fspath(path) if path is not None else "recording"
    if line is not None:
        s += f" line {line}"
    if column is not None:
        s += f", column {column}"
    return s


def _parse_vector(field_, text, n, unit, path=None):
    parts = [p.strip() for p in str(text).split(",")]
    out = []
    try:
        out = [float(p) for p in parts]
    except ValueError:
        out = []
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise InputError(f"{_where(path)} '# {field_}:'", text, f"{n} comma-separated finite numbers [{unit}]")
    return tuple(out)


def _num(cell: str):
    """``(value, problem)``: a float, or ``None`` and what is wrong with the cell."""
    if cell == "":
        return None, "empty"
    try:
        v = float(cell)
    except ValueError:
        return None, "not a number"
    if not math.isfinite(v):
        return None, "not finite"
    return v, None


def read_table(path, what: str = "file"):
    """Read a comma-separated table with ``#`` comments: ``(metadata, header, header_line,
    rows)`` with ``metadata`` the ``# key: value`` comments before the header (keys
    lower-cased), ``header`` the list of column names (``None`` if there is none) and
    ``rows`` a list of ``(line_number, cells)`` (cells stripped, 1-based line numbers)."""
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise InputError(what, p, f"an existing {what} .csv file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(what, p, f"a readable UTF-8 .csv file ({e})") from None
    metadata: dict[str, str] = {}
    header = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            if header is None:
                key, sep, val = s[1:].partition(":")
                if sep and key.strip():
                    metadata[key.strip().lower()] = val.strip()
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header, header_line = cells, lineno
        else:
            rows.append((lineno, cells))
    return metadata, header, header_line, rows


def header_columns(path, header, header_line) -> dict[str, int]:
    """Column name -> index; :class:`InputError` for an empty or duplicated name."""
    cols: dict[str, int] = {}
    for j, name in enumerate(header):
        if name == "":
            raise InputError(_where(path, header_line, f"#{j + 1}"), name, "a non-empty column name")
        if name in cols:
            raise InputError(_where(path, header_line, name), f"column {name!r} twice",
                             "each column at most once")
        cols[name] = j
    return cols


def parse_vector(field_, text, n, unit, path=None):
    """``n`` comma-separated finite numbers from a metadata value (:class:`InputError`
    otherwise)."""
    return _parse_vector(field_, text, n, unit, path)


def length_change_limit(robot_length: float | None = None, override: float | None = None) -> float:
    """Largest plausible tendon length change [m] (:data:`LENGTH_CHANGE_LIMIT`); larger
    values look like millimetres."""
    if override is not None:
        return float(override)
    f, default = LENGTH_CHANGE_LIMIT
    return f * robot_length if robot_length is not None else default


def position_limit(robot_length: float | None = None, override: float | None = None) -> float:
    """Largest plausible position coordinate [m] (:data:`POSITION_LIMIT`); larger values
    look like millimetres."""
    if override is not None:
        return float(override)
    f, default = POSITION_LIMIT
    return f * robot_length if robot_length is not None else default


def pad_row(path, lineno: int, cells: list[str], ncol: int) -> list[str]:
    """``cells`` padded with empty cells to the header's ``ncol``; :class:`InputError` for a
    row with more cells than the header."""
    if len(cells) > ncol:
        raise InputError(_where(path, lineno), f"{len(cells)} cells",
                         f"at most {ncol} cells (one per header column)")
    return cells + [""] * (ncol - len(cells)) if len(cells) < ncol else cells


def number_cell(path, lineno: int, column: str, text: str, unit: str, *, nonneg: bool = False) -> float:
    """A required finite number in a cell (:class:`InputError` naming line and column)."""
    v, prob = _num(text)
    if prob:
        what = "a finite number" if prob == "not finite" else "a number"
        raise InputError(_where(path, lineno, column), text, f"{what} [{unit}]")
    if nonneg and v < 0:
        raise InputError(_where(path, lineno, column), v, f"a number >= 0 [{unit}]")
    return v


def check_position(path, lineno: int, column: str, v: float, limit: float) -> float:
    """``v`` [m] unless it exceeds the unit-check ``limit`` (:func:`position_limit`)."""
    if abs(v) > limit:
        raise InputError(_where(path, lineno, column), v,
                         f"a position within {limit:g} m of the base [m] "
                         "(values this large look like millimetres)")
    return v
