"""Plausibility limits: the one table of ranges for every physical input and every resource.

A value outside its range is an :class:`~tendoscope.errors.InputError` naming the field, the
value and the range, wherever it enters (robot descriptions and robot files, the command
line, recordings, the Python API). The ranges are deliberately wide -- they separate a
soft manipulator from a unit mistake (mm for m, mN for N, ms for s) or a typo (``1e300``),
not one robot from another. The table is printed by ``tendoscope limits`` and in the README
(:func:`limits_table` makes both). Nothing in the physics depends on these numbers.

Resource limits (``n_gauss``, observer substeps, output rows, integrator steps, line and
cell lengths of text inputs) bound memory and run time so that a typo cannot exhaust the
machine; each is far above anything the studies use.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tendoscope.errors import InputError
from tendoscope.text import (  # noqa: F401  (re-exported)
    MAX_ECHO_CHARS,
    MAX_PATH_ECHO_CHARS,
    escape_control,
    shorten,
)


class Limit(NamedTuple):
    """A closed range ``lo <= value <= hi`` (``abs(value)`` when ``absolute``) of one input."""

    lo: float
    hi: float
    unit: str
    meaning: str
    absolute: bool = False


# ----------------------------------------------------------------------- physical inputs
LIMITS: dict[str, Limit] = {
    "L": Limit(1e-3, 100.0, "m", "rod length"),
    "radius": Limit(1e-6, 1.0, "m", "cross-section radius (also <= L)"),
    "E": Limit(1e3, 1e12, "Pa", "Young's modulus (gel ~1e3 to steel 2e11)"),
    "rho": Limit(1.0, 1e5, "kg/m^3", "density (foam to tungsten)"),
    "eta": Limit(0.0, 1e9, "Pa*s", "Kelvin-Voigt damping coefficient"),
    "mu": Limit(0.0, 10.0, "-", "capstan friction coefficient"),
    "hole_offset": Limit(0.0, 5.0, "radii", "disk hole distance from the centre line, in local radii", True),
    "gravity": Limit(0.0, 100.0, "m/s^2", "gravity vector norm (Earth 9.81)", True),
    "force": Limit(0.0, 1e4, "N", "tendon tension, actuator force, point force (each component)", True),
    "moment": Limit(0.0, 1e3, "N*m", "point moment (each component)", True),
    "length_change": Limit(0.0, 0.4, "L", "tendon length change |y_a|, as a fraction of L", True),
    "position": Limit(0.0, 3.0, "L", "measured position coordinate, as a multiple of L", True),
    "input_frequency": Limit(0.0, 100.0, "Hz", "simulation input frequency (omega / 2 pi, bandwidth)", True),
    "sample_rate": Limit(1.0, 1e5, "Hz", "recording actuator sample rate (median)"),
    "time_gap": Limit(0.0, 10.0, "s", "largest gap between actuator samples of a recording"),
}
"""Physical ranges, by name (see the module docstring)."""

# ----------------------------------------------------------------------- resources
MAX_N_GAUSS = 1000
"""Largest number of Gauss points on the rod (memory grows as n_gauss * DoF^2)."""
MAX_SHAPE_STATIONS = 100_000
"""Largest number of centre-line stations asked of :meth:`GVSModel.shape`."""
MAX_SUBSTEPS = 1000
"""Largest number of observer sub-steps per sample interval."""
MAX_OUTPUT_ROWS = 1_000_000
"""Largest number of output samples of a simulation (duration / dt_out + 1)."""
MAX_FIXED_STEPS = 100_000_000
"""Largest number of steps of the fixed-step integrator (duration / dt)."""
MAX_STATE = 1e6
"""A simulated state ``|q_i|`` or ``|qdot_i|`` beyond this (rad, -, rad/s, 1/s) is a blow-up
(160 000 turns of curvature): the run stops with an error instead of printing nonsense."""
EXPLICIT_STEPS_WARN = 20_000
"""An explicit integration expected to need more steps than this (stiffness-limited)
warns once, suggesting the stiff integrator."""
MAX_LINE_CHARS = 65_536
"""Longest line of a recording or robot file [characters]."""
MAX_CELL_CHARS = 64
"""Longest cell of a recording [characters] (a float needs at most ~25)."""
MAX_ROBOT_FILE_BYTES = 1_000_000
"""Largest robot file [bytes]."""
MAX_ROBOT_FILE_DEPTH = 8
"""Deepest nesting of tables/arrays in a robot file."""
MAX_LIST_ITEMS = 10_000
"""Longest list in a robot file (radius tables, disks)."""
MAX_BAG_CHUNK_BYTES = 64 * 2**20
"""Largest decompressed MCAP chunk [bytes] (ROS 2 writes chunks of about 1 MiB)."""
MAX_BAG_BYTES = 512 * 2**20
"""Largest total decompressed size of an MCAP bag [bytes] (about 3e6 JointState messages):
checked chunk by chunk before the messages are read, so a small file that decompresses to
gigabytes is refused without allocating it."""
MAX_DATASET_VALUES = 50_000_000
"""Largest HDF5 dataset read [values] (400 MB as float64), checked on the declared shape
before reading."""
MAX_SWEEP_TASKS = 100_000
"""Largest sweep grid [tasks] unless ``tendoscope sweep --max-tasks`` raises it (the grid
size is the product of the axis lengths, computed before the grid is expanded)."""
MAX_SPEC_DEPTH = 16
"""Deepest nesting of tables/arrays in a sweep spec."""
MAX_MESSAGE_DEPTH = 4
"""Deepest nesting of arrays/objects in a live JSON message (a sample message needs 2)."""

RESOURCES: dict[str, tuple[int, str]] = {
    "n_gauss": (MAX_N_GAUSS, "Gauss points on the rod (--n-gauss)"),
    "shape stations": (MAX_SHAPE_STATIONS, "centre-line stations of a shape"),
    "substeps": (MAX_SUBSTEPS, "observer sub-steps per sample (--substeps)"),
    "output rows": (MAX_OUTPUT_ROWS, "simulation output samples (--duration / --dt-out)"),
    "rk4 steps": (MAX_FIXED_STEPS, "fixed steps of rk4 (--duration / --dt)"),
    "state": (int(MAX_STATE), "|q_i|, |qdot_i| of a simulation (larger: a blow-up, error)"),
    "line length": (MAX_LINE_CHARS, "characters per line of a recording or robot file"),
    "cell length": (MAX_CELL_CHARS, "characters per recording cell"),
    "robot file size": (MAX_ROBOT_FILE_BYTES, "bytes of a robot file"),
    "robot file depth": (MAX_ROBOT_FILE_DEPTH, "nesting levels of a robot file"),
    "list length": (MAX_LIST_ITEMS, "items of a robot-file list"),
    "bag chunk": (MAX_BAG_CHUNK_BYTES, "decompressed bytes of one MCAP chunk"),
    "bag size": (MAX_BAG_BYTES, "decompressed bytes of an MCAP bag"),
    "dataset size": (MAX_DATASET_VALUES, "values of one HDF5 dataset"),
    "sweep tasks": (MAX_SWEEP_TASKS, "tasks of a sweep grid (--max-tasks raises it)"),
    "sweep spec depth": (MAX_SPEC_DEPTH, "nesting levels of a sweep spec"),
    "message depth": (MAX_MESSAGE_DEPTH, "nesting levels of a live JSON message (longer messages: line length)"),
}
"""Resource limits, by name: ``(largest value, meaning)``."""


def _fmt(v: float) -> str:
    return f"{v:g}"


def describe(name: str) -> str:
    """``"a value in [lo, hi] unit"`` (or ``"|value| <= hi"``) for the range ``name``."""
    lim = LIMITS[name]
    if lim.absolute:
        return f"|value| <= {_fmt(lim.hi)} [{lim.unit}]"
    return f"a value in [{_fmt(lim.lo)}, {_fmt(lim.hi)}] [{lim.unit}]"


def check(field: str, value: float, name: str, scale: float = 1.0, unit: str | None = None) -> float:
    """``float(value)`` if it is finite and within the range ``name`` (the bounds times
    ``scale``, for ranges relative to ``L`` or given in other units; ``unit`` is then the
    unit of ``value``); :class:`InputError` naming ``field`` otherwise."""
    lim = LIMITS[name]
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field, value, f"a number [{lim.unit}]") from None
    lo, hi = lim.lo * scale, lim.hi * scale
    x = abs(v) if lim.absolute else v
    if not math.isfinite(v) or not lo <= x <= hi:
        rng = f"|value| <= {_fmt(hi)}" if lim.absolute else f"a value in [{_fmt(lo)}, {_fmt(hi)}]"
        unit = unit or (lim.unit if scale == 1.0 else _base_unit(lim.unit))
        raise InputError(field, v, f"{rng} [{unit}] ({lim.meaning}; tendoscope.limits)")
    return v


def _base_unit(unit: str) -> str:
    return {"L": "m", "radii": "m"}.get(unit, unit)


def check_count(field: str, value, name: str, lo: int = 1) -> int:
    """An integer ``lo <= value <= RESOURCES[name]`` (no bool, float or string);
    :class:`InputError` naming ``field`` otherwise."""
    hi, meaning = RESOURCES[name]
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not lo <= int(value) <= hi:
        raise InputError(field, value, f"an integer in [{lo}, {hi}] ({meaning}; tendoscope.limits)")
    return int(value)


def limits_table(markdown: bool = False) -> str:
    """The plausibility and resource limits as a plain-text table (``tendoscope --help``)
    or, with ``markdown``, the README's table (a test keeps the two in step)."""
    rows = [("input", "range", "unit", "meaning")]
    for k, lim in LIMITS.items():
        rng = f"|x| <= {_fmt(lim.hi)}" if lim.absolute else f"{_fmt(lim.lo)} .. {_fmt(lim.hi)}"
        rows.append((k, rng, lim.unit, lim.meaning))
    for k, (hi, meaning) in RESOURCES.items():
        rows.append((k, f"<= {hi}", "-", meaning))
    if markdown:
        out = ["| " + " | ".join(rows[0]) + " |", "| --- | --- | --- | --- |"]
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows[1:]]
        return "\n".join(out)
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    return "\n".join(f"  {a:<{w[0]}}  {b:<{w[1]}}  {c:<{w[2]}}  {d}" for a, b, c, d in rows)
