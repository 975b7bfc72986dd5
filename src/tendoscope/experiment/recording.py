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
- a *mocap row*: every actuator cell empty, at least one ``tip_*`` or ``m<i>_*`` cell
  filled. (A mocap row whose triples are all unusable -- occluded markers written as an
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

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording_types import Recording, RecordingWarning, SkippedSample
from tendoscope.experiment.table import (  # noqa: F401  (re-exported)
    LENGTH_CHANGE_LIMIT,
    POSITION_LIMIT,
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
)
from tendoscope.fileio import atomic_write, atomic_write_text, check_output_file  # noqa: F401  (re-exported)

FORMAT_TAG = "tendoscope recording v1"
"""First comment line written by :func:`save_recording`."""

DEFAULT_FORCE_TOLERANCE = 0.05
"""[N] forces ``0 < u <= this`` are load-cell noise around zero tension (clipped to 0)."""

DEFAULT_MAX_SKIP_FRACTION = 0.01
"""Largest fraction of actuator rows that may be skipped (isolated bad rows) [-]."""

_TIP = ("tip_x", "tip_y", "tip_z")
_AX = ("x", "y", "z")
_COL_Y = re.compile(r"^y(\d+)$")
_COL_U = re.compile(r"^u(\d+)$")
_COL_T = re.compile(r"^T(\d+)$")
_COL_M = re.compile(r"^m(\d+)_([xyz])$")


# --------------------------------------------------------------------------- loading


def load_recording(path, n_tendons: int | None = None, *, robot_length: float | None = None,
                   max_length_change: float | None = None, max_position: float | None = None,
                   force_tolerance: float = DEFAULT_FORCE_TOLERANCE,
                   max_skip_fraction: float = DEFAULT_MAX_SKIP_FRACTION,
                   warn: bool = True) -> Recording:
    """Read a recording CSV (format in the module docstring).

    Parameters
    ----------
    path : file path.
    n_tendons : number of tendons of the robot (``None``: as many as ``y<k>`` columns).
    robot_length : robot length ``L`` [m], for the unit checks (default limits: 0.1 m
        tendon length change and 1 m position coordinates).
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
    metadata, header, header_line, rows = read_table(p, "recording")
    ymax = length_change_limit(robot_length, max_length_change)
    pmax = position_limit(robot_length, max_position)

    if header is None:
        raise InputError(_where(p), "no header line", "a header row of column names (t, y1, u1 or T1, ...)")
    cols = header_columns(p, header, header_line)
    if "t" not in cols:
        raise InputError(_where(p, header_line, "t"), "missing", "a time column 't' [s]")
    ys, us, Ts, ms, unknown = {}, {}, {}, {}, []
    for name, j in cols.items():
        if name == "t" or name in _TIP:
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
    n = max(ys) if n_tendons is None else int(n_tendons)
    want = set(range(1, n + 1))
    if set(ys) != want:
        miss = sorted(want - set(ys))
        extra = sorted(set(ys) - want)
        col = f"y{miss[0]}" if miss else f"y{extra[0]}"
        raise InputError(_where(p, header_line, col), "missing" if miss else "unexpected",
                         f"tendon length change columns y1..y{n} [m] for {n} tendon(s)")
    if us and Ts:
        raise InputError(_where(p, header_line, "u1/T1"), "both u and T columns",
                         "either actuator forces u1..un [N] or tensions T1..Tn [N], not both")
    if not us and not Ts:
        raise InputError(_where(p, header_line, "u1"), "missing",
                         f"actuator force columns u1..u{n} [N] (or tensions T1..T{n} [N])")
    fam, fcols = ("u", us) if us else ("T", Ts)
    if set(fcols) != want:
        miss = sorted(want - set(fcols))
        extra = sorted(set(fcols) - want)
        col = f"{fam}{miss[0]}" if miss else f"{fam}{extra[0]}"
        raise InputError(_where(p, header_line, col), "missing" if miss else "unexpected",
                         f"force columns {fam}1..{fam}{n} [N] for {n} tendon(s)")
    tip_present = [c for c in _TIP if c in cols]
    if tip_present and len(tip_present) != 3:
        miss = [c for c in _TIP if c not in cols][0]
        raise InputError(_where(p, header_line, miss), "missing", "all of tip_x, tip_y, tip_z [m]")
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
    if "gravity" in metadata:
        _parse_vector("gravity", metadata["gravity"], 3, "m/s^2", p)
    msgs: list[str] = []
    if unknown:
        msgs.append(f"{_where(p, header_line)}: ignored unknown column(s) {', '.join(unknown)}")

    yj = [ys[k] for k in range(1, n + 1)]
    fj = [fcols[k] for k in range(1, n + 1)]
    act_names = [f"y{k}" for k in range(1, n + 1)] + [f"{fam}{k}" for k in range(1, n + 1)]
    act_idx = yj + fj
    triples: list[tuple[str, list[int]]] = []
    if tip_present:
        triples.append(("tip", [cols[c] for c in _TIP]))
    for i in range(1, len(ms) + 1):
        triples.append((f"m{i}", [ms[i][a] for a in _AX]))
    ncol = len(header)

    # ---------------------------------------------------------------- rows
    t_list, y_list, u_list, line_list = [], [], [], []
    mt_list, mp_list = [], []
    bad_rows: list[SkippedSample] = []     # actuator rows found bad (decided below)
    bad_flags: list[bool] = []             # per actuator-bearing row, in order
    mocap_skips: list[SkippedSample] = []
    clipped = 0
    t_prev, line_prev = -math.inf, None
    for lineno, cells in rows:
        cells = pad_row(p, lineno, cells, ncol)
        tc = cells[cols["t"]]
        tv, prob = _num(tc)
        if prob:
            raise InputError(_where(p, lineno, "t"), tc, "a finite time [s]")
        if not tv > t_prev:
            raise InputError(_where(p, lineno, "t"), tv,
                             f"a time later than {t_prev:.9g} s (line {line_prev}): time must be strictly increasing")
        t_prev, line_prev = tv, lineno
        # ------- mocap triples
        pos = []
        any_pos = False        # a usable triple
        any_mocap = False      # any mocap cell filled (usable or not)
        for name, idx in triples:
            raw = [cells[j] for j in idx]
            if all(c == "" for c in raw):
                pos.append(None)
                continue
            any_mocap = True
            vals = [_num(c) for c in raw]
            probs = [(a, c, pr) for a, c, (_, pr) in zip(_AX, raw, vals, strict=True) if pr]
            if probs:
                a, c, pr = probs[0]
                col = f"{name}_{a}"
                why = "incomplete position triple" if pr == "empty" else f"position {pr}"
                mocap_skips.append(SkippedSample(lineno, tv, col, c, why, "mocap"))
                pos.append(None)
                continue
            v = [x for x, _ in vals]
            for a, x in zip(_AX, v, strict=True):
                check_position(p, lineno, f"{name}_{a}", x, pmax)
            pos.append(v)
            any_pos = True
        # ------- actuator cells
        raw = [cells[j] for j in act_idx]
        filled = [c != "" for c in raw]
        if not any(filled):
            if any_mocap:
                # a mocap row: its bad triples are already in mocap_skips (counted once,
                # never as an actuator gap); keep it if any triple is usable
                if any_pos:
                    mt_list.append(tv)
                    mp_list.append(pos)
                continue
            bad_flags.append(True)
            bad_rows.append(SkippedSample(lineno, tv, act_names[0], "", "row without data (gap)", "actuator"))
            continue
        problem = None
        vals = []
        for name, c in zip(act_names, raw, strict=True):
            v, pr = _num(c)
            if pr:
                problem = (name, c, "empty cell (gap)" if pr == "empty" else pr)
                break
            if name[0] == "y" and abs(v) > ymax:
                raise InputError(_where(p, lineno, name), v,
                                 f"a tendon length change within {ymax:g} m [m] "
                                 "(values this large look like millimetres)")
            vals.append(v)
        if problem is None:
            y = vals[:n]
            f = vals[n:]
            u = []
            for k, v in enumerate(f):
                uk = v if fam == "u" else -v
                if uk > force_tolerance:
                    what = (f"a pushing force u = {v:g} N > 0 (tendons only pull: u <= 0)" if fam == "u"
                            else f"a negative tension T = {v:g} N (tendons only pull: T >= 0)")
                    problem = (f"{fam}{k + 1}", raw[n + k], what)
                    break
                if uk > 0:
                    clipped += 1
                    uk = 0.0
                u.append(uk)
        if problem is not None:
            bad_flags.append(True)
            bad_rows.append(SkippedSample(lineno, tv, problem[0], problem[1], problem[2], "actuator"))
            if any_pos:   # the mocap sample of a bad actuator row is still ground truth
                mt_list.append(tv)
                mp_list.append(pos)
            continue
        bad_flags.append(False)
        t_list.append(tv)
        y_list.append(y)
        u_list.append(u)
        line_list.append(lineno)
        if any_pos:
            mt_list.append(tv)
            mp_list.append(pos)

    # ---------------------------------------------------------------- policy
    n_act = len(bad_flags)
    if bad_rows:
        allowed = max(1, int(math.floor(max_skip_fraction * n_act)))
        consecutive = any(a and b for a, b in zip(bad_flags, bad_flags[1:], strict=False))
        if consecutive or len(bad_rows) > allowed:
            b = bad_rows[0]
            if consecutive:
                i = next(i for i, (a, c) in enumerate(zip(bad_flags, bad_flags[1:], strict=False)) if a and c)
                b = bad_rows[sum(bad_flags[:i])]
                why = "consecutive bad actuator rows (a gap in the data)"
            else:
                why = (f"{len(bad_rows)} bad actuator rows, more than the {allowed} "
                       f"({max_skip_fraction:.0%}) that may be skipped")
            raise InputError(_where(p, b.line, b.column), b.value,
                             f"valid actuator data ({b.reason}; {why})")
    if len(t_list) < 2:
        raise InputError(_where(p), f"{len(t_list)} usable actuator rows",
                         "at least two actuator rows (t, y1.., u1.. or T1..)")
    skipped = sorted(bad_rows + mocap_skips, key=lambda s: s.line)
    if bad_rows:
        first = "; ".join(s.describe() for s in bad_rows[:3])
        more = f" (and {len(bad_rows) - 3} more)" if len(bad_rows) > 3 else ""
        msgs.append(f"{_where(p)}: skipped {len(bad_rows)} isolated bad actuator row(s): {first}{more}")
    if mocap_skips:
        first = "; ".join(s.describe() for s in mocap_skips[:3])
        more = f" (and {len(mocap_skips) - 3} more)" if len(mocap_skips) > 3 else ""
        msgs.append(f"{_where(p)}: dropped {len(mocap_skips)} bad motion-capture sample(s): {first}{more}")
    if clipped:
        msgs.append(f"{_where(p)}: {clipped} force reading(s) within {force_tolerance:g} N above zero "
                    "read as zero tension (load-cell noise)")
    if warn:
        for m in msgs:
            warnings.warn(m, RecordingWarning, stacklevel=2)

    M = len(mt_list)
    nm = len(ms)
    tip = np.full((M, 3), np.nan)
    mk = np.full((M, nm, 3), np.nan)
    for r, pos in enumerate(mp_list):
        off = 0
        if tip_present:
            if pos[0] is not None:
                tip[r] = pos[0]
            off = 1
        for i in range(nm):
            if pos[off + i] is not None:
                mk[r, i] = pos[off + i]
    return Recording(np.array(t_list), np.array(y_list).reshape(-1, n), np.array(u_list).reshape(-1, n),
                     np.array(mt_list), tip, marker_X, mk, skipped, clipped, metadata, fam,
                     np.array(line_list, dtype=int), p, msgs)


# --------------------------------------------------------------------------- saving


def save_recording(path, rec: Recording, *, tension_columns: bool = False,
                   t_decimals: int = 5, y_decimals: int = 7, force_decimals: int = 4,
                   position_decimals: int = 5) -> None:
    """Write ``rec`` in the recording CSV format, atomically.

    Actuator samples and mocap samples are merged by time (rows with equal time stamps,
    to within ``0.5e-{t_decimals}`` s, become one row). A mocap sample with no finite
    triple (a dropout) is not written unless an actuator sample has its time (its cells
    are then empty). ``tension_columns`` writes
    ``T1..Tn`` instead of ``u1..un``. Metadata: ``rec.metadata`` (``markers`` is rewritten
    from ``rec.marker_X``). Numbers are written with fixed decimals: ``t`` [s], ``y`` [m],
    forces [N], positions [m].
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
    lines.append(",".join(head))
    tf, yf, ff, pf = (f"{{:.{t_decimals}f}}", f"{{:.{y_decimals}f}}", f"{{:.{force_decimals}f}}",
                      f"{{:.{position_decimals}f}}")
    scale = 10.0 ** t_decimals
    keys: dict[int, list] = {}
    for k in range(rec.n_samples):
        keys.setdefault(int(round(rec.t[k] * scale)), [None, None])[0] = k
    for j in range(len(rec.mocap_t)):
        key = int(round(rec.mocap_t[j] * scale))
        usable = (has_tip and bool(np.all(np.isfinite(rec.tip[j])))) or \
            (nm > 0 and bool(np.any(np.all(np.isfinite(rec.markers[j]), axis=1))))
        if not usable and key not in keys:
            continue   # a dropout with no actuator sample at its time: nothing to write
        keys.setdefault(key, [None, None])[1] = j

    def fmt(fmt_, v):
        s = fmt_.format(v)
        return "0" + s[2:] if s.startswith("-0") and float(s) == 0.0 else s

    nmcell = (3 if has_tip else 0) + 3 * nm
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
