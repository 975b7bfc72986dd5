"""Identification data (paper Section V.B): static tests and free responses, their readers
and writers. The fits are in :mod:`tendoscope.experiment.identify`.

File formats
============
Both are comma-separated text with ``#`` comments (as :mod:`tendoscope.experiment.recording`);
``# key: value`` comments before the header are metadata; line numbers in errors are
1-based physical lines.

Static tests (one row per test)::

    # tendoscope static tests v1
    # markers: 0.125, 0.1875, 0.25
    # gravity: 0, 0, -9.81
    mass_kg,tension_N,m1_x,m1_z,m2_x,m2_z,m3_x,m3_z
    0.000,0.00,0.12462,-0.00912,0.18611,-0.01985,0.24719,-0.03340
    0.010,0.00,0.12361,-0.01571,0.18170,-0.03862,0.23170,-0.07580

- ``# markers:`` (required): arc lengths ``X_i`` [m] of markers ``m1``, ``m2``, ... on the
  undeformed centre line (paper: L/2, 3L/4, L).
- ``# gravity:`` (optional): ``gx, gy, gz`` [m/s^2], base frame; default
  :data:`~tendoscope.experiment.synthetic.PROTOTYPE_GRAVITY` ``(0, 0, -9.81)``.
- ``mass_kg`` [kg] ``>= 0``: weight hung at the tip (a point force ``m g`` at ``X = L``).
- ``tension_N`` [N] ``>= 0``: the tendon tension of a one-tendon robot, or ``T1``..``Tn`` for
  ``n`` tendons (``u_a = -T``). Omitted: 0 (unactuated).
- ``m<i>_x``, ``m<i>_z`` [m] (required), ``m<i>_y`` (optional): marker positions, base frame
  (origin at the clamped base centre, rest axis +x). An empty cell is a marker not seen; it
  is left out of the fit.

Free response::

    # tendoscope free response v1
    # release_mass_kg: 0.01
    # gravity: 0, 0, -9.81
    t,tip_x,tip_y,tip_z
    0.00000,0.23168,0.00003,-0.07577

- ``# release_mass_kg: m`` -- a weight ``m`` [kg] hung at the tip is released at ``t = 0``;
  or ``# release_force_N: fx, fy, fz`` -- a point force [N] at the tip (base frame) removed
  at ``t = 0``. Exactly one of them. Before ``t = 0`` the robot rests in static equilibrium
  under gravity and that load, tendons slack.
- ``t`` [s] from the release, strictly increasing (rows with ``t < 0`` are ignored);
  ``tip_x, tip_y, tip_z`` [m] the measured tip (base frame); empty cells = dropout.

Bad files raise :class:`~tendoscope.errors.InputError` naming line and column (missing or
duplicated columns, non-numeric cells, negative masses or tensions, time not increasing,
coordinates that look like millimetres). The table reading (comments, metadata, header,
short rows, number cells) and the millimetre check are those of
:mod:`tendoscope.experiment.recording`: a coordinate larger than ``3 L`` (1 m without a robot length,
:func:`~tendoscope.experiment.recording.position_limit`) is rejected.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.table import (
    _where,
    check_position,
    header_columns,
    number_cell,
    pad_row,
    parse_vector,
    position_limit,
    read_table,
)
from tendoscope.fileio import atomic_write_text
from tendoscope.model.robot import Robot


def _default_gravity():
    from tendoscope.setups.prototype import PROTOTYPE_GRAVITY

    return PROTOTYPE_GRAVITY


@dataclass
class StaticTests:
    """Static tests: ``masses`` (N,) [kg] at the tip, ``tensions`` (N, n_tendons) [N],
    measured ``markers`` (N, n_markers, 3) [m] (``NaN`` = not measured; the y column is
    ``NaN`` when the file has none), ``marker_X`` [m], ``gravity`` [m/s^2]."""

    masses: np.ndarray
    tensions: np.ndarray
    markers: np.ndarray
    marker_X: tuple[float, ...]
    gravity: tuple[float, float, float]
    lines: np.ndarray | None = None
    path: str | None = None

    def __len__(self):
        return len(self.masses)

    def subset(self, mask) -> StaticTests:
        mask = np.asarray(mask, dtype=bool)
        return StaticTests(self.masses[mask], self.tensions[mask], self.markers[mask],
                           self.marker_X, self.gravity,
                           None if self.lines is None else self.lines[mask], self.path)


@dataclass
class FreeResponse:
    """A free response: times ``t`` (M,) [s] after the release, measured ``tip`` (M, 3)
    [m] (``NaN`` = dropout), the released tip ``release_force`` (3,) [N] and ``gravity``."""

    t: np.ndarray
    tip: np.ndarray
    release_force: tuple[float, float, float]
    gravity: tuple[float, float, float]
    path: str | None = None


def _position(path, lineno, col, text, limit):
    """A position cell [m]: ``NaN`` when empty (not seen), else a finite number within
    ``limit`` (the millimetre check of :mod:`tendoscope.experiment.recording`)."""
    if text == "":
        return math.nan
    return check_position(path, lineno, col, number_cell(path, lineno, col, text, "m"), limit)


def load_static_tests(path, n_tendons: int = 1, robot_length: float | None = None) -> StaticTests:
    """Read a static-tests CSV (format in the module docstring); ``robot_length`` [m] sets
    the millimetre check (coordinates within ``3 L``; 1 m without it)."""
    p = os.fspath(path)
    pmax = position_limit(robot_length)
    meta, header, hl, rows = read_table(p, "static tests")
    if header is None:
        raise InputError(_where(p), "no header line", "a header mass_kg,tension_N,m1_x,m1_z,...")
    cols = header_columns(p, header, hl)
    if "markers" not in meta:
        raise InputError(_where(p), "no '# markers:' comment",
                         "a '# markers: X1, X2, ...' comment line [m] before the header")
    nm_cols = sorted({int(mt.group(1)) for c in cols if (mt := re.match(r"^m(\d+)_[xyz]$", c))})
    if not nm_cols or nm_cols != list(range(1, len(nm_cols) + 1)):
        raise InputError(_where(p, hl, "m1_x"), nm_cols or "missing",
                         "marker columns m1_x, m1_z, m2_x, ... numbered 1, 2, ... consecutively")
    nm = len(nm_cols)
    mX = parse_vector("markers", meta["markers"], nm, "m", p)
    for i in range(1, nm + 1):
        for a in ("x", "z"):
            if f"m{i}_{a}" not in cols:
                raise InputError(_where(p, hl, f"m{i}_{a}"), "missing", f"columns m{i}_x and m{i}_z [m]")
    if "mass_kg" not in cols:
        raise InputError(_where(p, hl, "mass_kg"), "missing", "a tip mass column mass_kg [kg] (0 for none)")
    tcols = []
    if "tension_N" in cols:
        if n_tendons != 1:
            raise InputError(_where(p, hl, "tension_N"), "tension_N",
                             f"tension columns T1..T{n_tendons} [N] for {n_tendons} tendons")
        tcols = ["tension_N"]
    elif any(re.match(r"^T\d+$", c) for c in cols):
        tcols = [f"T{k}" for k in range(1, n_tendons + 1)]
        for c in tcols:
            if c not in cols:
                raise InputError(_where(p, hl, c), "missing", f"tension columns T1..T{n_tendons} [N]")
    g = parse_vector("gravity", meta["gravity"], 3, "m/s^2", p) if "gravity" in meta else _default_gravity()
    masses, tens, mk, lines = [], [], [], []
    for lineno, cells in rows:
        cells = pad_row(p, lineno, cells, len(header))
        masses.append(number_cell(p, lineno, "mass_kg", cells[cols["mass_kg"]], "kg", nonneg=True))
        tens.append([number_cell(p, lineno, c, cells[cols[c]], "N", nonneg=True) for c in tcols]
                    or [0.0] * n_tendons)
        pos = np.full((nm, 3), np.nan)
        for i in range(nm):
            for k, a in enumerate("xyz"):
                c = f"m{i + 1}_{a}"
                if c in cols:
                    pos[i, k] = _position(p, lineno, c, cells[cols[c]], pmax)
            if np.isnan(pos[i, 0]) != np.isnan(pos[i, 2]):
                c = f"m{i + 1}_x" if np.isnan(pos[i, 0]) else f"m{i + 1}_z"
                raise InputError(_where(p, lineno, c), "", "both x and z of a marker (or neither)")
        mk.append(pos)
        lines.append(lineno)
    if not masses:
        raise InputError(_where(p), "no tests", "one row per static test")
    return StaticTests(np.array(masses), np.array(tens).reshape(-1, n_tendons), np.array(mk), mX,
                       tuple(g), np.array(lines), p)


def load_free_response(path, robot_length: float | None = None) -> FreeResponse:
    """Read a free-response CSV (format in the module docstring); ``robot_length`` [m] as
    for :func:`load_static_tests`."""
    p = os.fspath(path)
    pmax = position_limit(robot_length)
    meta, header, hl, rows = read_table(p, "free response")
    if header is None:
        raise InputError(_where(p), "no header line", "a header t,tip_x,tip_y,tip_z")
    cols = header_columns(p, header, hl)
    for c in ("t", "tip_x", "tip_z"):
        if c not in cols:
            raise InputError(_where(p, hl, c), "missing", "columns t [s], tip_x, tip_y, tip_z [m]")
    g = parse_vector("gravity", meta["gravity"], 3, "m/s^2", p) if "gravity" in meta else _default_gravity()
    has_m, has_f = "release_mass_kg" in meta, "release_force_n" in meta
    if has_m == has_f:
        raise InputError(_where(p), "both" if has_m else "neither",
                         "exactly one of '# release_mass_kg: m' or '# release_force_N: fx, fy, fz'")
    if has_m:
        (m,) = parse_vector("release_mass_kg", meta["release_mass_kg"], 1, "kg", p)
        if m <= 0:
            raise InputError(_where(p) + " '# release_mass_kg:'", m, "a mass > 0 [kg]")
        F = tuple(m * gi for gi in g)
    else:
        F = parse_vector("release_force_N", meta["release_force_n"], 3, "N", p)
    t, tip = [], []
    t_prev, l_prev = -math.inf, None
    for lineno, cells in rows:
        cells = pad_row(p, lineno, cells, len(header))
        tv = number_cell(p, lineno, "t", cells[cols["t"]], "s")
        if not tv > t_prev:
            raise InputError(_where(p, lineno, "t"), tv,
                             f"a time later than {t_prev:.9g} s (line {l_prev}): strictly increasing")
        t_prev, l_prev = tv, lineno
        if tv < 0:
            continue
        v = [(_position(p, lineno, c, cells[cols[c]], pmax) if c in cols else math.nan)
             for c in ("tip_x", "tip_y", "tip_z")]
        if np.isnan(v[0]) != np.isnan(v[2]):
            raise InputError(_where(p, lineno, "tip_x" if np.isnan(v[0]) else "tip_z"), "",
                             "both tip_x and tip_z (or neither)")
        t.append(tv)
        tip.append(v)
    if sum(1 for v in tip if not math.isnan(v[0])) < 3:
        raise InputError(_where(p), f"{len(tip)} samples", "at least 3 tip samples at t >= 0")
    return FreeResponse(np.array(t), np.array(tip), tuple(F), tuple(g), p)


def load_identification(robot: Robot, weights=None, tensions=None, free=None):
    """``(weights, tensions, free)``: the identification files given (``None`` for the
    others) read for ``robot`` (its tendon count and its length for the millimetre check)."""
    n, L = max(robot.n_tendons, 1), robot.rod.L
    w = load_static_tests(weights, n, robot_length=L) if weights else None
    t = load_static_tests(tensions, n, robot_length=L) if tensions else None
    f = load_free_response(free, robot_length=L) if free else None
    return w, t, f


def save_static_tests(path, masses, tensions, marker_X, positions, gravity=None,
                      comment: str | None = None, with_y: bool = False, decimals: int = 5) -> None:
    """Write static tests (format in the module docstring) atomically. ``tensions``: one
    per test (one tendon) or (N, n) arrays; ``positions`` (N, n_markers, 3) [m]."""
    g = _default_gravity() if gravity is None else gravity
    tens = np.asarray(tensions, dtype=float)
    tens = tens.reshape(len(masses), -1)
    nm = len(marker_X)
    out = ["# tendoscope static tests v1"]
    if comment:
        out.append(f"# {comment}")
    out.append("# markers: " + ", ".join(f"{x:.10g}" for x in marker_X))
    out.append("# gravity: " + ", ".join(f"{v:g}" for v in g))
    tc = ["tension_N"] if tens.shape[1] == 1 else [f"T{k + 1}" for k in range(tens.shape[1])]
    axes = ("x", "y", "z") if with_y else ("x", "z")
    head = ["mass_kg"] + tc + [f"m{i + 1}_{a}" for i in range(nm) for a in axes]
    out.append(",".join(head))
    idx = [{"x": 0, "y": 1, "z": 2}[a] for a in axes]
    P = np.asarray(positions, dtype=float)
    for k, m in enumerate(masses):
        cells = [f"{m:.4f}"] + [f"{v:.3f}" for v in tens[k]]
        for i in range(nm):
            cells += ["" if not np.isfinite(P[k, i, j]) else f"{P[k, i, j]:.{decimals}f}" for j in idx]
        out.append(",".join(cells))
    atomic_write_text(path, "\n".join(out) + "\n")


def save_free_response(path, t, tip, release_mass: float | None = None, release_force=None,
                       gravity=None, comment: str | None = None, decimals: int = 5) -> None:
    """Write a free response (format in the module docstring) atomically."""
    g = _default_gravity() if gravity is None else gravity
    if (release_mass is None) == (release_force is None):
        raise InputError("release", (release_mass, release_force), "exactly one of release_mass, release_force")
    out = ["# tendoscope free response v1"]
    if comment:
        out.append(f"# {comment}")
    if release_mass is not None:
        out.append(f"# release_mass_kg: {release_mass:g}")
    else:
        out.append("# release_force_N: " + ", ".join(f"{v:g}" for v in release_force))
    out.append("# gravity: " + ", ".join(f"{v:g}" for v in g))
    out.append("t,tip_x,tip_y,tip_z")
    for tv, p in zip(t, np.asarray(tip), strict=True):
        cells = [f"{tv:.5f}"] + ["" if not np.isfinite(v) else f"{v:.{decimals}f}" for v in p]
        out.append(",".join(cells))
    atomic_write_text(path, "\n".join(out) + "\n")
