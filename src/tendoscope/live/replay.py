"""Send a recording as a live stream (``tendoscope replay``).

Every row of the recording file is sent at its own time stamp (``--speed 1``: real time,
``X``: X times faster, ``0``: as fast as possible), in file order and *as written* (bad
rows too, so that the receiver's rules can be exercised):

- to ``-`` (stdout): the file's ``#`` comments, its header line, then one CSV line per
  row (cells as in the file);
- to ``udp://`` or ``zmq+tcp://``: one JSON message per row, ``{"t": s, "y": [m, ...],
  "u": [N, ...]}`` (``"T"`` for a file with tension columns), plus ``"tip": [x, y, z]`` m
  when the row has a tip triple; empty cells are ``null``, unreadable cells their text,
  numbers exactly as written (a decimal string read as a float, which JSON carries
  without loss), plus ``"seq"`` (0, 1, ... : the receiver counts gaps as lost messages)
  and ``"sent"`` (Unix time [s] of sending: the receiver measures latency from it). Then
  the end message ``{"end": true}``.

On ZeroMQ the XPUB socket queues at most :data:`~tendoscope.live.transport.ZMQ_HWM`
messages for a subscriber that does not keep up and drops the rest (counted in
``dropped``), so a stalled subscriber cannot grow the sender.

Times are taken relative to the first row; a row whose time cell is unreadable is sent
without waiting.
"""

from __future__ import annotations

import json
import time

from tendoscope.errors import InputError
from tendoscope.experiment.recording import _TIP, header_columns, read_table
from tendoscope.live.transport import END_MESSAGE, Address, LineSink, UdpSink, ZmqSink


def _value(cell: str):
    if cell == "":
        return None
    try:
        v = float(cell)
    except ValueError:
        return cell
    return v if v == v and abs(v) != float("inf") else cell


def row_messages(path):
    """``(metadata, header, [(t or None, csv_line, json_message), ...])`` of a recording
    file (:func:`~tendoscope.experiment.recording.read_table`)."""
    metadata, header, header_line, rows = read_table(path, "recording")
    if header is None:
        raise InputError(f"{path}", "no header line", "a recording with a header row")
    cols = header_columns(path, header, header_line)
    if "t" not in cols:
        raise InputError(f"{path} line {header_line}, column t", "missing", "a time column 't' [s]")
    ys = sorted((int(c[1:]), j) for c, j in cols.items() if c[:1] == "y" and c[1:].isdigit())
    fam = "T" if any(c[:1] == "T" and c[1:].isdigit() for c in cols) else "u"
    fs = sorted((int(c[1:]), j) for c, j in cols.items() if c[:1] == fam and c[1:].isdigit())
    tip = [cols[c] for c in _TIP] if all(c in cols for c in _TIP) else None
    out = []
    for _, cells in rows:
        cells = cells + [""] * (len(header) - len(cells))

        def get(j, cells=cells):
            return cells[j] if j < len(cells) else ""

        tv = _value(get(cols["t"]))
        msg = {"t": tv}
        yv = [_value(get(j)) for _, j in ys]
        fv = [_value(get(j)) for _, j in fs]
        if any(v is not None for v in yv + fv):
            msg["y"] = yv
            msg[fam] = fv
        if tip is not None:
            tv3 = [_value(get(j)) for j in tip]
            if any(v is not None for v in tv3):
                msg["tip"] = tv3
        line = ",".join(cells).rstrip(",") if len(cells) else ""
        out.append((tv if isinstance(tv, float) else None, line, json.dumps(msg, allow_nan=False)))
    comments = [f"# {k}: {v}" for k, v in metadata.items()]
    return comments, ",".join(header), out


def replay(path, addr: Address, speed: float = 1.0, stdout=None, wait_s: float = 10.0,
           progress=None) -> dict:
    """Send the recording ``path`` to ``addr`` at ``speed`` x real time (0: at once).
    For ZeroMQ, waits up to ``wait_s`` [s] for the first subscriber. Returns
    ``{"messages", "duration_s", "late_max_s", "dropped"}`` (``late``: how far behind
    schedule a send was; ``dropped``: ZeroMQ messages dropped at the high-water mark)."""
    if not (speed >= 0 and speed != float("inf")):
        raise InputError("speed", speed, "a speed factor >= 0 (1 = real time, 0 = as fast as possible)")
    comments, header, rows = row_messages(path)
    if addr.kind == "stdio":
        sink, as_json = LineSink(stdout), False
    elif addr.kind == "udp":
        sink, as_json = UdpSink(addr), True
    elif addr.kind == "zmq":
        sink, as_json = ZmqSink(addr, xpub=True), True
        if not sink.wait_subscriber(wait_s):
            sink.close()
            raise InputError("to", addr.text, f"a subscriber within {wait_s:g} s (none connected)")
    else:
        raise InputError("to", addr.text, "'-', udp://HOST:PORT or zmq+tcp://HOST:PORT")
    late = 0.0
    try:
        if not as_json:
            for c in comments:
                sink.send(c)
            sink.send(header)
        t_first = next((t for t, _, _ in rows if t is not None), 0.0)
        start = time.perf_counter()
        every = max(1, len(rows) // 100)
        for i, (t, line, msg) in enumerate(rows):
            if speed > 0 and t is not None:
                due = start + (t - t_first) / speed
                wait = due - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
                else:
                    late = max(late, -wait)
            if as_json:
                sink.send(f'{msg[:-1]}, "seq": {i}, "sent": {time.time():.6f}}}')
            else:
                sink.send(line)
            if progress is not None and (i % every == 0 or i == len(rows) - 1):
                progress((i + 1) / len(rows))
        if as_json:
            if isinstance(sink, ZmqSink):
                sink.send(END_MESSAGE, wait_s=2.0)
            else:
                sink.send(END_MESSAGE)
        elapsed = time.perf_counter() - start
    finally:
        sink.close()
    return {"messages": len(rows), "duration_s": elapsed, "late_max_s": late,
            "dropped": getattr(sink, "dropped", 0)}
