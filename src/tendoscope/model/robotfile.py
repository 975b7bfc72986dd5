"""Robot description files (TOML): read, write and resolve robots by name or path.

A robot file says everything a built-in preset (:data:`tendoscope.setups.PRESETS`) can
say. Units are SI (m, Pa, kg/m^3, Pa*s), angles in degrees. Frames: the rod is clamped
at the spatial origin with its rest axis along +x; tendon hole positions ``(y, z)`` are
in the local cross-section frame (x = rod tangent at rest). Example::

    [robot]
    name = "paper-3tendon"      # optional, default: the file name without .toml

    [rod]
    L = 0.25                    # length [m]                          (required)
    E = 2.0e6                   # Young's modulus [Pa]                 (required)
    nu = 0.5                    # Poisson ratio [-], -1 < nu <= 0.5   (required)
    rho = 1121.0                # density [kg/m^3]                     (required)
    eta = 5.0e3                 # Kelvin-Voigt damping [Pa*s]          (optional, 0)
    law = "incompressible"      # constitutive law            (optional, "incompressible")

    [rod.radius]                # circular cross-section radius        (required)
    kind = "taper"              # r(X) = r_base + (r_tip - r_base) X / L
    r_base = 0.0125             # [m]
    r_tip = 0.003               # [m]

    [[tendon]]                  # one table per tendon, in actuator order (optional)
    kind = "radial"
    angle_deg = 90.0            # [deg] in the local y-z plane, from +y toward +z

Keys
----
``[robot]`` (optional table)
    ``name`` (string, optional): the robot's name; default the file stem.
``[rod]`` (required table)
    ``L`` [m] > 0, ``E`` [Pa] > 0, ``nu`` [-] in (-1, 0.5], ``rho`` [kg/m^3] > 0,
    ``eta`` [Pa*s] >= 0 (optional, default 0), ``law`` (optional, ``"incompressible"`` (default:
    section stiffness follows the local stretch, PyElastica's law; docs/constitutive-law.md)
    or ``"linear"`` (fixed section stiffness, the paper's model)), and the table ``radius``.
``[rod.radius]`` (required table), by ``kind``:
    ``kind = "taper"``: ``r_base``, ``r_tip`` [m] > 0, linear in X.
    ``kind = "table"``: ``X = [...]`` [m] strictly increasing from 0 to L and
    ``r = [...]`` [m] > 0, same length (>= 2), piecewise linear.
``[[tendon]]`` (array of tables, optional; zero tendons is allowed), by ``kind``:
    Common optional key ``name`` (string, default "").

    ``kind = "radial"`` (continuous routing, a hole at a fixed angle and fraction of the
    local radius, ``d(X) = fraction r(X) [0, cos a, sin a]``): ``angle_deg`` [deg]
    (required), ``fraction`` [-] in [0, 1] (optional, default 1), ``X_start`` [m]
    (optional, default 0), ``X_end`` [m] (optional, default L = tip; the anchor).

    ``kind = "linear"`` (continuous routing moving linearly from ``(y0, z0)`` at X_start
    to ``(y1, z1)`` at X_end): ``y0, z0, y1, z1`` [m] (required), ``X_start``, ``X_end``
    [m] as for radial.

    ``kind = "disks"`` (external routing through guide disks, anchored at the last
    disk): ``X = [...]`` [m] disk arc lengths, strictly increasing in (0, L] (required);
    ``offsets = [[y, z], ...]`` [m] hole positions per disk, local frame, one per disk
    (required); ``mu`` [-] >= 0 capstan friction coefficient (optional, default 0);
    ``base_offset = [y, z]`` [m] hole in the base plate at X = 0 (optional, default the
    first disk's offset); ``friction`` (optional, default ``"capstan"``, the one-directional
    law of eq. 23) or ``"hysteretic"`` (friction that follows the sliding direction,
    :mod:`tendoscope.model.friction`) with ``presliding`` [m] > 0, its pre-sliding length
    (required with ``"hysteretic"``, 0 otherwise).

``[disks]`` (optional table): rigid spacer disks fixed to the rod
    (:class:`~tendoscope.model.robot.SpacerDisks`): ``X = [...]`` [m] arc lengths, strictly
    increasing in [0, L] (required); ``mass`` [kg] >= 0, ``inertia_axial`` and
    ``inertia_diametral`` [kg m^2] >= 0 (about the rod tangent and about a diameter, through
    the disk's centre on the centre line; ``inertia_axial <= 2 inertia_diametral``), each a
    number for every disk or a list with one per disk (optional, default 0); ``radius`` [m]
    (required, a number or a list, at least the rod radius). A disk-guided tendon's holes at a
    disk's arc length must lie within that disk's radius; elsewhere within 5 local rod radii.

Continuous tendons must lie inside the cross-section (``|d(X)| <= r(X)``) over their span.

Errors
------
Unknown keys, missing required keys, wrong types, non-finite or out-of-range values
raise :class:`~tendoscope.errors.InputError` whose field names the file and the key
path, e.g. ``robot.toml: tendon[2].angle_deg``; ``[[tendon]]`` entries are counted from
0 in the order they appear.

Robots using Python callables (:class:`~tendoscope.model.robot.RadiusFunction`,
:class:`~tendoscope.model.robot.FunctionRouting`) cannot be written to a file;
:func:`dump_robot` raises :class:`InputError` for them.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path

from tendoscope.errors import InputError
from tendoscope.limits import (
    MAX_LIST_ITEMS,
    MAX_ROBOT_FILE_BYTES,
    MAX_ROBOT_FILE_DEPTH,
    escape_control,
)
from tendoscope.model.robot import (
    DEFAULT_LAW,
    RadiusTable,
    Robot,
    Rod,
    SpacerDisks,
    Taper,
    check_plausible,
)
from tendoscope.model.tendon_kinds import file_kind, file_kind_names, kind_of
from tendoscope.model.toml_text import toml_list, toml_num, toml_pair, toml_str

__all__ = ["load_robot", "loads_robot", "dump_robot", "save_robot"]

_TOP_KEYS = ("robot", "rod", "tendon", "disks")
_DISK_KEYS = ("X", "mass", "inertia_axial", "inertia_diametral", "radius")
_ROBOT_KEYS = ("name",)
_ROD_KEYS = ("L", "E", "nu", "rho", "eta", "law", "radius")
_RADIUS_KEYS = {"taper": ("kind", "r_base", "r_tip"), "table": ("kind", "X", "r")}


# --------------------------------------------------------------------------- reading


class _Reader:
    """Typed access to the parsed TOML with key paths in every error."""

    def __init__(self, source: str):
        self.source = source

    def error(self, key: str, value, expected: str) -> InputError:
        return InputError(f"{self.source}: {key}", value, expected)

    def table(self, parent: dict, key: str, path: str, required: bool = True) -> dict | None:
        if key not in parent:
            if required:
                raise self.error(path, "nothing", "a table [" + path + "]")
            return None
        v = parent[key]
        if not isinstance(v, dict):
            raise self.error(path, v, "a table [" + path + "]")
        return v

    def check_keys(self, d: dict, allowed, path: str):
        for k in d:
            if k not in allowed:
                where = f"{path}.{k}" if path else k
                raise self.error(where, d[k], "no such key (allowed here: " + ", ".join(allowed) + ")")

    def number(self, d: dict, key: str, path: str, unit: str, required: bool = True,
               default: float | None = None) -> float | None:
        if key not in d:
            if required:
                raise self.error(f"{path}.{key}", "nothing", f"a number [{unit}] (required key)")
            return default
        return self.as_number(d[key], f"{path}.{key}", unit)

    def as_number(self, v, path: str, unit: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(path, v, f"a number [{unit}]")
        if isinstance(v, int) and abs(v) > _MAX_INT:   # 10**400: no float, no OverflowError
            raise self.error(path, f"an integer of {len(str(abs(v)))} digits", f"a finite number [{unit}]")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(path, v, f"a finite number [{unit}]")
        return v

    def numbers(self, d: dict, key: str, path: str, unit: str) -> tuple[float, ...]:
        if key not in d:
            raise self.error(f"{path}.{key}", "nothing", f"a list of numbers [{unit}] (required key)")
        v = d[key]
        if not isinstance(v, list):
            raise self.error(f"{path}.{key}", v, f"a list of numbers [{unit}]")
        _check_list(self, v, f"{path}.{key}")
        return tuple(self.as_number(x, f"{path}.{key}[{i}]", unit) for i, x in enumerate(v))

    def pair(self, v, path: str, unit: str) -> tuple[float, float]:
        if not isinstance(v, list) or len(v) != 2:
            raise self.error(path, v, f"a pair [y, z] [{unit}]")
        return (self.as_number(v[0], path + "[0]", unit), self.as_number(v[1], path + "[1]", unit))

    def string(self, d: dict, key: str, path: str, default: str | None = None) -> str:
        if key not in d:
            if default is None:
                raise self.error(f"{path}.{key}", "nothing", "a string (required key)")
            return default
        v = d[key]
        if not isinstance(v, str):
            raise self.error(f"{path}.{key}", v, "a string")
        return v

    def kind(self, d: dict, path: str, kinds) -> str:
        k = self.string(d, "kind", path)
        if k not in kinds:
            raise self.error(f"{path}.kind", k, "one of " + ", ".join(f'"{x}"' for x in kinds))
        return k

    def construct(self, fn, renames: tuple[tuple[str, str], ...]):
        """Call ``fn()``; an :class:`InputError` from the library gets the file's key path."""
        try:
            return fn()
        except InputError as e:
            field = e.field
            for old, new in renames:
                if field.startswith(old):
                    field = new + field[len(old):]
                    break
            raise self.error(field, e.value, e.expected) from None


def _read_radius(rd: _Reader, rod: dict):
    t = rd.table(rod, "radius", "rod.radius")
    kind = rd.kind(t, "rod.radius", tuple(_RADIUS_KEYS))
    rd.check_keys(t, _RADIUS_KEYS[kind], "rod.radius")
    if kind == "taper":
        rb = rd.number(t, "r_base", "rod.radius", "m")
        rt = rd.number(t, "r_tip", "rod.radius", "m")
        return rd.construct(lambda: Taper(rb, rt), ())
    X = rd.numbers(t, "X", "rod.radius", "m")
    r = rd.numbers(t, "r", "rod.radius", "m")
    return rd.construct(lambda: RadiusTable(X, r), ())


def _read_tendon(rd: _Reader, t, k: int):
    """One ``[[tendon]]`` table, read by the tendon kind that its ``kind`` names
    (:func:`tendoscope.model.tendon_kinds.file_kind`)."""
    path = f"tendon[{k}]"
    if not isinstance(t, dict):
        raise rd.error(path, t, "a [[tendon]] table")
    kind = rd.kind(t, path, file_kind_names())
    tk = file_kind(kind)
    rd.check_keys(t, tk.file_keys[kind], path)
    name = escape_control(rd.string(t, "name", path, default=""))
    return tk.read(rd, t, path, kind, name)


def _read_disks(rd: _Reader, data: dict) -> SpacerDisks | None:
    t = rd.table(data, "disks", "disks", required=False)
    if t is None:
        return None
    rd.check_keys(t, _DISK_KEYS, "disks")
    X = rd.numbers(t, "X", "disks", "m")
    vals = {}
    for key, unit in (("mass", "kg"), ("inertia_axial", "kg m^2"), ("inertia_diametral", "kg m^2"),
                      ("radius", "m")):
        if key not in t:
            if key == "radius":
                raise rd.error("disks.radius", "nothing", "a number or a list of numbers [m] (required key)")
            continue
        v = t[key]
        vals[key] = rd.numbers(t, key, "disks", unit) if isinstance(v, list) else rd.as_number(v, f"disks.{key}", unit)
    return rd.construct(lambda: SpacerDisks(X, **vals), ())


def _robot_from_dict(data: dict, source: str, default_name: str) -> Robot:
    rd = _Reader(source)
    rd.check_keys(data, _TOP_KEYS, "")
    rob = rd.table(data, "robot", "robot", required=False) or {}
    rd.check_keys(rob, _ROBOT_KEYS, "robot")
    name = escape_control(rd.string(rob, "name", "robot", default=default_name))
    rod_t = rd.table(data, "rod", "rod")
    rd.check_keys(rod_t, _ROD_KEYS, "rod")
    L, E, nu, rho = (rd.number(rod_t, k, "rod", u) for k, u in
                     (("L", "m"), ("E", "Pa"), ("nu", "-"), ("rho", "kg/m^3")))
    eta = rd.number(rod_t, "eta", "rod", "Pa*s", required=False, default=0.0)
    law = rd.string(rod_t, "law", "rod", default=DEFAULT_LAW)
    radius = _read_radius(rd, rod_t)
    rod = rd.construct(lambda: Rod(L, radius, E, nu, rho, eta, law), ())
    tl = data.get("tendon", [])
    if not isinstance(tl, list):
        raise rd.error("tendon", tl, "an array of tables [[tendon]]")
    _check_list(rd, tl, "tendon")
    tendons = tuple(_read_tendon(rd, t, k) for k, t in enumerate(tl))
    disks = _read_disks(rd, data)
    # Robot-level checks (span, tendon inside the cross-section) name ``tendons[k].<...>``.
    renames = tuple((f"tendons[{k}].routing", f"tendon[{k}]") for k in range(len(tendons)))
    renames += (("tendons[", "tendon["),)
    return rd.construct(lambda: check_plausible(Robot(rod, tendons, name, disks)), renames)


_MAX_INT = 10**308
"""Integers beyond this have no float value: reported, never converted."""


def _check_list(rd: _Reader, v: list, path: str) -> None:
    if len(v) > MAX_LIST_ITEMS:
        raise rd.error(path, f"a list of {len(v)} items", f"at most {MAX_LIST_ITEMS} items (tendoscope.limits)")


def _depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` brackets in TOML ``text`` outside strings and comments
    (an upper bound of the parsed depth, computed without recursion)."""
    depth = deepest = 0
    quote = None
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 2
                continue
            if c == quote:
                quote = None
        elif c in "\"'":
            quote = c
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return deepest


def loads_robot(text: str, source: str = "<string>", default_name: str = "robot") -> Robot:
    """Parse robot-file TOML ``text``; ``source`` names it in error messages. A UTF-8 BOM
    is skipped and CRLF line ends are accepted; the size, nesting depth and list lengths
    are bounded (:mod:`tendoscope.limits`) and every failure is an :class:`InputError`."""
    if len(text) > MAX_ROBOT_FILE_BYTES:
        raise InputError(source, f"{len(text)} characters", f"a robot file of at most {MAX_ROBOT_FILE_BYTES} "
                         "bytes (tendoscope.limits)")
    text = text.removeprefix("\ufeff")
    d = _depth(text)
    if d > MAX_ROBOT_FILE_DEPTH:
        raise InputError(source, f"brackets nested {d} deep", f"at most {MAX_ROBOT_FILE_DEPTH} levels of "
                         "nested arrays/tables (tendoscope.limits)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(source, str(e), "a valid TOML robot file") from None
    except (RecursionError, MemoryError, OverflowError, ValueError) as e:
        raise InputError(source, type(e).__name__, "a valid TOML robot file of reasonable size") from None
    d = _data_depth(data)
    if d > MAX_ROBOT_FILE_DEPTH:   # dotted headers ([a.a.a...]) nest without brackets
        raise InputError(source, f"tables and arrays nested more than {MAX_ROBOT_FILE_DEPTH} deep", f"at most {MAX_ROBOT_FILE_DEPTH} "
                         "levels of nested tables/arrays, dotted keys included (tendoscope.limits)")
    return _robot_from_dict(data, source, default_name)


def _data_depth(data) -> int:
    """Deepest nesting of dicts and lists in parsed TOML ``data`` (iterative: no recursion)."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict | list):
            deepest = max(deepest, d)
            if d <= MAX_ROBOT_FILE_DEPTH:   # deeper than the limit: no need to look further
                stack.extend((x, d + 1) for x in (v.values() if isinstance(v, dict) else v))
    return deepest


def load_robot(path: str | os.PathLike) -> Robot:
    """Read a robot description file (TOML, keys in this module's docstring)."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_ROBOT_FILE_BYTES + 1)
        if len(raw) > MAX_ROBOT_FILE_BYTES:
            raise InputError("robot", str(path), f"a robot file of at most {MAX_ROBOT_FILE_BYTES} bytes "
                             "(tendoscope.limits)", full=True)
        text = raw.decode("utf-8")
    except (FileNotFoundError, ValueError):   # ValueError: a NUL in the path
        raise InputError("robot", str(path), "an existing robot .toml file", full=True) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError("robot", str(path), f"a readable UTF-8 robot .toml file ({e})", full=True) from None
    return loads_robot(text, source=str(path), default_name=p.stem)


# --------------------------------------------------------------------------- writing

_str, _num, _list, _pair = toml_str, toml_num, toml_list, toml_pair


def dump_robot(robot: Robot) -> str:
    """The robot file (TOML text) describing ``robot``; :func:`loads_robot` of it gives an
    equal :class:`Robot`. Raises :class:`InputError` for radius functions or routing
    functions (Python callables), which a file cannot hold."""
    rod = robot.rod
    lines = [
        "# tendoscope robot file. Units: SI (m, Pa, kg/m^3, Pa*s), angles in degrees.",
        "# Frames: base at the spatial origin, rest axis +x; tendon holes (y, z) in the local",
        "# cross-section frame. Keys: see the README or `tendoscope.model.robotfile`.",
        "",
        "[robot]",
        f"name = {_str(robot.name)}",
        "",
        "[rod]",
        f"L = {_num(rod.L)}  # length [m]",
        f"E = {_num(rod.E)}  # Young's modulus [Pa]",
        f"nu = {_num(rod.nu)}  # Poisson ratio [-]",
        f"rho = {_num(rod.rho)}  # density [kg/m^3]",
        f"eta = {_num(rod.eta)}  # Kelvin-Voigt damping [Pa*s]",
        f"law = {_str(rod.law)}  # constitutive law: linear | incompressible",
        "",
        "[rod.radius]",
    ]
    rad = rod.radius
    if isinstance(rad, Taper):
        lines += ['kind = "taper"  # r(X) = r_base + (r_tip - r_base) X / L',
                  f"r_base = {_num(rad.r_base)}  # [m]",
                  f"r_tip = {_num(rad.r_tip)}  # [m]"]
    elif isinstance(rad, RadiusTable):
        lines += ['kind = "table"  # piecewise linear through (X, r)',
                  f"X = {_list(rad.X)}  # [m]",
                  f"r = {_list(rad.r)}  # [m]"]
    else:
        raise InputError("rod.radius", type(rad).__name__,
                         "a taper or a radius table (a Python radius function cannot be written to a robot file)")
    dk = robot.disks
    if dk is not None:
        def one(v):
            return _num(v[0]) if len(set(v)) == 1 else _list(v)
        lines += ["", "[disks]  # rigid spacer disks",
                  f"X = {_list(dk.X)}  # arc lengths [m]",
                  f"mass = {one(dk.mass)}  # [kg]",
                  f"inertia_axial = {one(dk.inertia_axial)}  # about the rod tangent [kg m^2]",
                  f"inertia_diametral = {one(dk.inertia_diametral)}  # about a diameter [kg m^2]",
                  f"radius = {one(dk.radius)}  # outer radius [m]"]
    for k, t in enumerate(robot.tendons):
        lines += ["", "[[tendon]]", *kind_of(t, f"tendons[{k}]").write(t, k)]
    return "\n".join(lines) + "\n"


def save_robot(robot: Robot, path: str | os.PathLike) -> None:
    """Write :func:`dump_robot` of ``robot`` to ``path`` (UTF-8), atomically."""
    from tendoscope.fileio import atomic_write_text

    atomic_write_text(path, dump_robot(robot))
