"""Reading comma-separated tables with ``#`` comments, shared by the recording format
(:mod:`tendoscope.experiment.recording`) and the identification data
(:mod:`tendoscope.experiment.identify_data`): locating messages (file, line, column), the
table reader (comments, metadata, header), padded rows, number cells and the millimetre
checks of lengths and positions. Every problem raises :class:`~tendoscope.errors.InputError`.
"""

from __future__ import annotations

import io
import math
import os
import stat
import sys

from tendoscope import limits
from tendoscope.errors import InputError
from tendoscope.limits import MAX_CELL_CHARS, MAX_LINE_CHARS
from tendoscope.parsing import parse_float

LENGTH_CHANGE_LIMIT = (limits.LIMITS["length_change"].hi, 0.1)
"""Unit check of tendon length changes: ``|y| <= 0.4 L`` (0.1 m without a robot length) [m]."""

POSITION_LIMIT = (limits.LIMITS["position"].hi, 1.0)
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
    try:
        out = [parse_float(p) for p in parts]
    except ValueError:
        out = []
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise InputError(f"{_where(path)} '# {field_}:'", text, f"{n} comma-separated finite numbers [{unit}]")
    return tuple(out)


def _num(cell: str):
    """``(value, problem)``: a float, or ``None`` and what is wrong with the cell (strict
    ASCII decimal: :func:`tendoscope.parsing.parse_float`; at most
    :data:`~tendoscope.limits.MAX_CELL_CHARS` characters)."""
    if cell == "":
        return None, "empty"
    if len(cell) > MAX_CELL_CHARS:
        return None, f"not a number (a cell of {len(cell)} characters)"
    try:
        v = parse_float(cell)
    except ValueError:
        return None, "not a number"
    if not math.isfinite(v):
        return None, "not finite"
    return v, None


STDIN = "-"
"""The path that reads a table from standard input (a pipe, a FIFO or a live source)."""


class _TextSource:
    """A UTF-8 text source read line by line: a file, a FIFO, or stdin (``-``). A UTF-8 BOM
    is skipped, CRLF/CR line ends are accepted; lines longer than
    :data:`~tendoscope.limits.MAX_LINE_CHARS` (``/dev/zero``, a binary file) and undecodable
    bytes raise :class:`InputError` naming the line."""

    def __init__(self, path, what: str):
        self.path = os.fspath(path)
        self.what = what

    def __enter__(self):
        p = self.path
        try:
            if p == STDIN:
                self.fh = io.TextIOWrapper(sys.stdin.buffer, encoding="utf-8-sig", newline=None)
                self._detach = True
            else:
                if os.path.isdir(p):
                    raise IsADirectoryError(21, "is a directory", p)
                self.fh = open(p, encoding="utf-8-sig", newline=None)  # noqa: SIM115
                self._detach = False
        except (FileNotFoundError, ValueError):   # ValueError: a NUL in the path
            raise InputError(self.what, p, f"an existing {self.what} .csv file", full=True) from None
        except OSError as e:
            raise InputError(self.what, p, f"a readable UTF-8 .csv file ({e.strerror or e})", full=True) from None
        return self

    def __exit__(self, *exc):
        if self._detach:
            self.fh.detach()
        else:
            self.fh.close()
        return False

    def fraction(self) -> float | None:
        """The part of a regular file read so far (0..1, by bytes; ``None`` for a pipe,
        a FIFO or stdin, or after closing)."""
        if self._detach:
            return None
        try:
            st = os.fstat(self.fh.fileno())
            if not stat.S_ISREG(st.st_mode) or st.st_size <= 0:
                return None
            return min(1.0, self.fh.buffer.tell() / st.st_size)
        except (OSError, ValueError, AttributeError):
            return None

    def lines(self):
        """``(line number, stripped text)`` for every physical line (1-based)."""
        readline = self.fh.readline
        cap = MAX_LINE_CHARS
        lineno = 0
        while True:
            try:
                raw = readline(cap + 1)
            except UnicodeDecodeError:
                raise InputError(_where(self.path, lineno + 1), "bytes that are not UTF-8",
                                 f"a UTF-8 text {self.what} file") from None
            except OSError as e:
                raise InputError(_where(self.path, lineno + 1), self.path,
                                 f"a readable {self.what} file ({e.strerror or e})") from None
            if not raw:
                return
            lineno += 1
            if len(raw) > cap and raw[-1] != "\n":
                raise InputError(_where(self.path, lineno), f"a line of more than {cap} characters",
                                 f"lines of at most {cap} characters (is this a text {self.what} file?)")
            yield lineno, raw.strip()


def stream_table(path, what: str = "file", sources: list | None = None):
    """Like :func:`read_table`, but ``rows`` is an iterator that reads the file as it goes
    (bounded memory; the file stays open until the iterator is exhausted or closed).
    ``sources``: a list that gets the open source (for :meth:`_TextSource.fraction`)."""
    src = _TextSource(path, what).__enter__()
    if sources is not None:
        sources.append(src)
    it = src.lines()
    metadata: dict[str, str] = {}
    header = None
    header_line = 0
    try:
        for lineno, s in it:
            if not s:
                continue
            if s[0] == "#":
                key, sep, val = s[1:].partition(":")
                if sep and key.strip():
                    metadata[key.strip().lower()] = val.strip()
                continue
            header, header_line = [c.strip() for c in s.split(",")], lineno
            break
    except BaseException:
        src.__exit__(None, None, None)
        raise

    def rows():
        try:
            for lineno, s in it:
                if s and s[0] != "#":
                    yield lineno, (s.split(",") if " " not in s and "\t" not in s
                                   else [c.strip() for c in s.split(",")])
        finally:
            src.__exit__(None, None, None)

    if header is None:
        src.__exit__(None, None, None)
        return metadata, None, 0, iter(())
    return metadata, header, header_line, rows()


def read_table(path, what: str = "file"):
    """Read a comma-separated table with ``#`` comments: ``(metadata, header, header_line,
    rows)`` with ``metadata`` the ``# key: value`` comments before the header (keys
    lower-cased), ``header`` the list of column names (``None`` if there is none) and
    ``rows`` a list of ``(line_number, cells)`` (cells stripped, 1-based line numbers).
    ``path`` ``-`` reads stdin; see :class:`_TextSource` for BOM, line ends and caps."""
    metadata, header, header_line, rows = stream_table(path, what)
    return metadata, header, header_line, list(rows)


def header_columns(path, header, header_line) -> dict[str, int]:
    """Column name -> index; :class:`InputError` for an empty, overlong or duplicated name."""
    cols: dict[str, int] = {}
    for j, name in enumerate(header):
        if name == "" or len(name) > MAX_CELL_CHARS:
            raise InputError(_where(path, header_line, f"#{j + 1}"), name,
                             f"a non-empty column name of at most {MAX_CELL_CHARS} characters")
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



