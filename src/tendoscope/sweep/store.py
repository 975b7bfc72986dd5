"""The sweep's result table: one row per task, streamed to a file as tasks finish.

Format by the file name: ``.parquet`` (needs pyarrow, the ``sweep`` extra: keeps the column
types -- numbers, booleans, empty cells -- and is what pandas / polars / DuckDB read fastest)
or ``.csv`` (no dependency: for a machine without the extra and for spreadsheets).

Safety: the whole table is rewritten after every finished batch through
:func:`tendoscope.fileio.atomic_write` (temporary file + ``os.replace``), so a reader -- or a
rerun after the sweep was killed -- only ever sees a complete table of finished tasks.
Rewriting is cheap next to the tasks (a few ms for a thousand rows). Rows whose key is not
part of the current specification are kept (the table accumulates). A CSV row cut short
(a table truncated by a full disk or a copy: fewer cells than the header, or a last line
without its line end) counts as missing, so its task runs again.
"""

from __future__ import annotations

import csv
import io
import os

from tendoscope.errors import InputError
from tendoscope.fileio import atomic_write, atomic_write_text, check_output_file

FORMATS = (".parquet", ".csv")

TEXT_COLUMNS = ("key", "status", "error", "worker")
"""Columns read from CSV as text whatever they look like."""


def table_format(path) -> str:
    """``".parquet"`` or ``".csv"`` from the file name (:class:`InputError` otherwise)."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in FORMATS:
        raise InputError("out", os.fspath(path), "a results file ending in .parquet or .csv")
    if ext == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError("out", os.fspath(path), "a .csv file (.parquet needs pyarrow: "
                             "pip install 'tendoscope[sweep]')") from None
    return ext


def _column(cells: list[str]) -> list:
    """CSV cells of one column with one type for the column: empty -> None, then bool if
    every other cell is True/False, int if every one is an integer, float if every one is
    a number, else the text."""
    vals = [c for c in cells if c != ""]
    for conv in (_bool, int, float):
        try:
            typed = {c: conv(c) for c in set(vals)}
        except ValueError:
            continue
        return [None if c == "" else typed[c] for c in cells]
    return [None if c == "" else c for c in cells]


def _bool(text: str) -> bool:
    if text not in ("True", "False"):
        raise ValueError(text)
    return text == "True"


def read_table(path) -> list[dict]:
    """The rows of a result table (``[]`` if the file does not exist)."""
    p = os.fspath(path)
    if not os.path.exists(p):
        return []
    if table_format(p) == ".parquet":
        import pyarrow.parquet as pq

        try:
            return pq.read_table(p).to_pylist()
        except Exception as e:  # noqa: BLE001
            raise InputError("out", p, f"a Parquet result table of tendoscope sweep ({e})") from None
    try:
        with open(p, "rb") as fh:
            text = fh.read().decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError("out", p, f"a UTF-8 CSV result table of tendoscope sweep (byte {e.start} is not "
                         "UTF-8)", full=True) from None
    if text and not text.endswith("\n"):   # cut mid-row (the writer ends every row): a missing row
        text = text[: text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text, newline=""))
    try:
        raw = list(reader)
    except csv.Error as e:
        raise InputError("out", p, f"a CSV result table of tendoscope sweep ({e})", full=True) from None
    cols = reader.fieldnames or []
    if "key" not in cols or any(None in r for r in raw):
        raise InputError("out", p, "a CSV result table of tendoscope sweep (with a key column)", full=True)
    raw = [r for r in raw if all(r[c] is not None for c in cols)]   # short rows: missing, rerun
    typed = {c: [r[c] for r in raw] if c in TEXT_COLUMNS else _column([r[c] or "" for r in raw]) for c in cols}
    return [{c: typed[c][i] for c in cols} for i in range(len(raw))]


class ResultTable:
    """Rows by task key, loaded from ``path`` if it exists; :meth:`add` then :meth:`flush`.
    ``path=None`` keeps the rows in memory only."""

    def __init__(self, path=None):
        self.path = None if path is None else check_output_file(path, "out")
        self.format = None if path is None else table_format(path)
        self.rows: dict[str, dict] = {}
        if self.path is not None:
            for r in read_table(self.path):
                self.rows[str(r["key"])] = r

    def add(self, rows) -> None:
        for r in rows:
            self.rows[r["key"]] = r

    def columns(self) -> list[str]:
        cols: dict[str, None] = {}
        for r in self.rows.values():
            cols.update(dict.fromkeys(r))
        return list(cols)

    def flush(self) -> None:
        """Rewrite the file atomically with every row (nothing without a path)."""
        if self.path is None:
            return
        cols = self.columns()
        rows = [{c: r.get(c) for c in cols} for r in self.rows.values()]
        if self.format == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pylist(rows) if rows else pa.table({})
            atomic_write(self.path, lambda tmp: pq.write_table(table, tmp))
        else:
            buf = io.StringIO()
            w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
            w.writeheader()
            for r in rows:
                w.writerow({c: "" if v is None else (repr(v) if isinstance(v, float) else v) for c, v in r.items()})
            atomic_write_text(self.path, buf.getvalue())
