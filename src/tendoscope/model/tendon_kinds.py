"""Tendon kinds: everything that depends on how a tendon is routed, in one object per kind.

A robot's tendons are plain data (:class:`~tendoscope.model.robot.Tendon`,
:class:`~tendoscope.model.robot.DiskTendon`, or any frozen dataclass registered here). The
*kind* of a tendon -- found by :func:`kind_of` from the tendon's type -- answers every
kind-specific question, so that no layer outside the model switches on tendon types:

- validation against the rod (:meth:`TendonKind.check`);
- the model grid points it needs and its :class:`~tendoscope.model.transmission.Transmission`
  part (``Ba``, ``y_a``, their Jacobians) on that grid (:meth:`TendonKind.model_nodes`,
  :meth:`TendonKind.transmission`);
- its guide holes on a grid, for the view and the independent plant (:meth:`TendonKind.guides`,
  :class:`Guides`) and the arc lengths that must be plant nodes (:meth:`TendonKind.breaks`);
- its friction parameter for identification and material changes
  (:meth:`TendonKind.friction`, :meth:`TendonKind.with_friction`);
- its robot-file keys, reader and writer (``kind = "..."`` in a ``[[tendon]]`` table
  dispatches through :func:`file_kind`), and a one-line description.

A new kind (an elastic tendon, a hysteretic friction law) is a dataclass plus a
:class:`TendonKind` subclass passed to :func:`register_tendon_kind`, from any package::

    @dataclass(frozen=True)
    class TipChord:                  # one straight chord from a base hole to a tip anchor
        y: float
        z: float
        name: str = ""

    class TipChordKind(TendonKind):
        name = "tip-chord"
        tendon_type = TipChord
        def model_nodes(self, tendon, L, quad):
            return [(L, None)]
        def transmission(self, columns, tendons, grid):
            return MyChordTransmission(columns, tendons, grid)   # a Transmission

    register_tendon_kind(TipChordKind())
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, check_finite
from tendoscope.model.tendons import DiskTendon, LinearRouting, RadialRouting, Tendon
from tendoscope.model.toml_text import toml_list, toml_num, toml_pair, toml_str


@dataclass(frozen=True)
class Guides:
    """Where a tendon touches the rod on a grid: the holes at arc lengths ``X`` (m,) [m] with
    local offsets ``offsets`` (m, 2) ``(y, z)`` [m], the base-plate hole ``base`` ``(y, z)``
    [m] at ``X = 0`` (``None`` if the tendon does not start at the base), the capstan
    friction ``mu`` [-] at each intermediate hole, and whether the tendon runs in straight
    ``chords`` between the holes (guide disks) or lies along the rod between them;
    ``presliding`` [m] > 0 for friction that follows the sliding direction (0: capstan,
    :mod:`tendoscope.model.friction`)."""

    X: np.ndarray
    offsets: np.ndarray
    base: tuple[float, float] | None
    mu: float
    chords: bool
    presliding: float = 0.0


@dataclass(frozen=True)
class ModelGrid:
    """What a kind's transmission sees of a model discretisation: node arc lengths ``X``
    (N,) [m], the tendon quadrature weights ``W_t`` (N, k) [m] of its columns (zero where a
    node is not a tendon Gauss point), the rod, the basis values ``Phi`` (N, 6, n) and the
    reference strain ``xi_star`` (N, 6) at the nodes."""

    X: np.ndarray
    W_t: np.ndarray
    rod: Any
    Phi: np.ndarray
    xi_star: np.ndarray


class TendonKind:
    """Base of a tendon kind (see the module docstring). ``name`` is the registry key,
    ``tendon_type`` the dataclass it handles, ``file_keys`` the robot-file ``kind`` strings
    it reads, each with its allowed keys."""

    name: str = ""
    tendon_type: type = object
    file_keys: dict[str, tuple[str, ...]] = {}

    # --- robot
    def check(self, tendon, rod, field: str, disks=None) -> None:
        """Validate ``tendon`` on ``rod`` with the robot's spacer ``disks``
        (:class:`~tendoscope.model.robot.SpacerDisks` or ``None``; :class:`InputError`
        naming ``field``)."""

    def friction(self, tendon) -> float | None:
        """The friction coefficient [-] of ``tendon`` (``None``: the kind has none)."""
        return None

    def with_friction(self, tendon, mu: float):
        """``tendon`` with friction ``mu`` [-] (unchanged when the kind has none)."""
        return tendon

    def disk_positions(self, tendon) -> tuple[float, ...]:
        """Arc lengths [m] of rigid guide disks (basis ``sections=disks``)."""
        return ()

    def describe(self, tendon, rod, mm) -> str:
        """One line for ``robot show`` (``mm(x)`` formats a length)."""
        return self.name

    # --- model
    def model_nodes(self, tendon, L: float, quad) -> list[tuple[float, float | None]]:
        """Grid points ``(X [m], tendon quadrature weight [m] or None)`` the model needs for
        ``tendon``; ``quad = (Xg, Wg, xg, wg)`` are the rod's Gauss points and weights on
        ``[0, L]`` and the reference Gauss-Legendre points/weights on ``[-1, 1]``."""
        return []

    def transmission(self, columns: Sequence[int], tendons: Sequence, grid: ModelGrid):
        """The :class:`~tendoscope.model.transmission.Transmission` part of the ``tendons``
        (robot columns ``columns``) of this kind on ``grid``."""
        raise NotImplementedError(f"tendon kind '{self.name}' has no model transmission")

    # --- view and plant
    def guides(self, tendon, X: np.ndarray, rod) -> Guides:
        """The guide holes of ``tendon`` among the grid arc lengths ``X`` [m]."""
        raise InputError("tendon", type(tendon).__name__, f"a tendon kind with guide holes ('{self.name}' has none)")

    def breaks(self, tendon, L: float, field: str) -> list[float]:
        """Arc lengths [m] that must be nodes of a plant grid for ``tendon``."""
        return []

    def anchor(self, tendon, rod) -> tuple[float, tuple[float, float]]:
        """``(X [m], (y, z) [m])``: where ``tendon`` is anchored and its local hole offset there."""
        raise InputError("tendon", type(tendon).__name__, f"a tendon kind with an anchor ('{self.name}' has none)")

    # --- robot file
    def read(self, rd, table: dict, path: str, kind: str, name: str):
        """The tendon of a ``[[tendon]]`` table with ``kind = kind`` (``rd``: the robot-file
        reader with typed, key-path-naming accessors)."""
        raise InputError(f"{path}.kind", kind, f"a kind that '{self.name}' can read")

    def write(self, tendon, k: int) -> list[str]:
        """TOML lines (after ``[[tendon]]``) that :meth:`read` reads back into ``tendon``."""
        raise InputError(f"tendons[{k}]", type(tendon).__name__, f"a tendon kind with a robot-file form ('{self.name}' has none)")


_KINDS: dict[type, TendonKind] = {}
_FILE_KINDS: dict[str, TendonKind] = {}


def register_tendon_kind(kind: TendonKind, replace_existing: bool = False) -> TendonKind:
    """Register ``kind`` for tendons of type ``kind.tendon_type`` and its robot-file kinds."""
    if not isinstance(kind, TendonKind) or not isinstance(kind.tendon_type, type):
        raise InputError("kind", type(kind).__name__, "a TendonKind with a tendon_type class")
    clash = [k for k in kind.file_keys if k in _FILE_KINDS and _FILE_KINDS[k] is not kind]
    if (kind.tendon_type in _KINDS or clash) and not replace_existing:
        raise InputError("kind", kind.name, "a tendon type and robot-file kinds not yet registered "
                         f"(taken: {clash or kind.tendon_type.__name__})")
    _KINDS[kind.tendon_type] = kind
    for k in kind.file_keys:
        _FILE_KINDS[k] = kind
    return kind


def kind_of(tendon, field: str = "tendon") -> TendonKind:
    """The registered kind of ``tendon`` (:class:`InputError` for an unregistered type)."""
    k = _KINDS.get(type(tendon))
    if k is None:
        raise InputError(field, type(tendon).__name__,
                         "a tendon of a registered kind (" + ", ".join(sorted(v.name for v in _KINDS.values())) + ")")
    return k


def file_kind(name: str) -> TendonKind | None:
    """The kind that reads robot-file tendons with ``kind = name`` (``None``: none)."""
    return _FILE_KINDS.get(name)


def file_kind_names() -> tuple[str, ...]:
    return tuple(_FILE_KINDS)


def group_by_kind(tendons: Sequence) -> list[tuple[TendonKind, list[int]]]:
    """``[(kind, columns)]`` in order of first appearance (columns index ``tendons``)."""
    out: dict[int, tuple[TendonKind, list[int]]] = {}
    for k, t in enumerate(tendons):
        kd = kind_of(t, f"tendons[{k}]")
        out.setdefault(id(kd), (kd, []))[1].append(k)
    return list(out.values())


def has_friction(tendons: Sequence) -> bool:
    """Whether any tendon's kind has a friction parameter (identification of ``mu``)."""
    return any(kind_of(t).friction(t) is not None for t in tendons)


# --------------------------------------------------------------------------- built-in kinds


class ContinuousKind(TendonKind):
    """:class:`~tendoscope.model.robot.Tendon`: glued along the rod (paper eqs. 11-13), fused
    into the compiled kernels (:class:`~tendoscope.model.transmission.ContinuousTendons`)."""

    name = "continuous"
    _SPAN = ("X_start", "X_end")
    _CELL = ("compliance", "load_gain", "load_offset")
    file_keys = {"radial": ("kind", "name", "angle_deg", "fraction") + _SPAN + _CELL,
                 "linear": ("kind", "name", "y0", "z0", "y1", "z1") + _SPAN + _CELL}

    tendon_type = Tendon

    def check(self, t, rod, f, disks=None):
        L = rod.L
        a, b = t.span(L)
        check_finite(f + ".X_start", a, nonneg=True, unit="m")
        check_finite(f + ".X_end", b, positive=True, unit="m")
        if not (0 <= a < b <= L * (1 + 1e-12)):
            raise InputError(f + ".X_end", (a, b), f"a span 0 <= X_start < X_end <= L = {L} m")
        Xs = np.linspace(a, b, 41)
        y, z, dy, dz = t.offset(Xs, rod)
        rad = np.asarray(rod.r(Xs))
        dist = np.hypot(y, z)
        if not np.all(np.isfinite(dist)) or not np.all(np.isfinite(dy)) or not np.all(np.isfinite(dz)):
            raise InputError(f + ".routing", t.routing, "finite offsets and slopes along the span")
        bad = dist > rad * (1 + 1e-9)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(f + ".routing", f"|d({Xs[i]:.4g} m)| = {dist[i]:.4g} m",
                             f"a tendon inside the cross-section (|d| <= r = {rad[i]:.4g} m)")

    def describe(self, t, rod, mm):
        a, b = t.span(rod.L)
        rt = t.routing
        if isinstance(rt, RadialRouting):
            how = f"radial, angle {rt.angle_deg:g} deg, fraction {rt.fraction:g} of r(X)"
        elif isinstance(rt, LinearRouting):
            how = f"linear, (y, z) = ({mm(rt.y0)}, {mm(rt.z0)}) -> ({mm(rt.y1)}, {mm(rt.z1)})"
        else:
            how = "Python function"
        return f"{how}, X = {mm(a)} .. {mm(b)}{_compliance_text(t)}"

    def model_nodes(self, t, L, quad):
        Xg, Wg, xg, wg = quad
        a, b = t.span(L)
        if a <= 1e-12 * L and b >= L * (1 - 1e-12):
            return list(zip(Xg, Wg, strict=True))
        xt = a + (b - a) * 0.5 * (xg + 1.0)
        wt = 0.5 * (b - a) * wg
        return list(zip(xt, wt, strict=True)) + [(a, None), (b, None)]

    def transmission(self, columns, tendons, grid):
        from tendoscope.model.transmission import ContinuousTendons

        N, nc = len(grid.X), len(columns)
        td = np.zeros((N, nc, 3))
        tdd = np.zeros((N, nc, 3))
        for c, t in enumerate(tendons):
            y, z, dy, dz = t.offset(grid.X, grid.rod)
            td[:, c, 1], td[:, c, 2] = y, z
            tdd[:, c, 1], tdd[:, c, 2] = dy, dz
        mask = grid.W_t != 0
        td *= mask[:, :, None]
        tdd *= mask[:, :, None]
        return ContinuousTendons(columns, grid.W_t, td, tdd, grid.Phi, grid.xi_star)

    def guides(self, t, X, rod):
        X = np.asarray(X, dtype=float)
        a, b = t.span(rod.L)
        keep = X[(X > 1e-12 * rod.L) & (X >= a - 1e-12) & (X <= b * (1 + 1e-12))]
        y, z, _, _ = t.offset(keep, rod)
        offs = np.stack([np.asarray(y) * np.ones(len(keep)), np.asarray(z) * np.ones(len(keep))], axis=1)
        base = None
        if a <= 1e-12 * rod.L:
            y0, z0, _, _ = t.offset(np.array([0.0]), rod)
            base = (float(np.atleast_1d(y0)[0]), float(np.atleast_1d(z0)[0]))
        return Guides(keep, offs, base, 0.0, False)

    def anchor(self, t, rod):
        b = t.span(rod.L)[1]
        y, z, _, _ = t.offset(np.array([b]), rod)
        return b, (float(np.ravel(y)[0]), float(np.ravel(z)[0]))

    def breaks(self, t, L, field):
        a, b = t.span(L)
        if a > 0.0:
            raise InputError(f"{field}.X_start", a,
                             "a continuous tendon starting at the base (X_start = 0) in the plant")
        return [b]

    def read(self, rd, t, path, kind, name):
        if kind == "radial":
            a = rd.number(t, "angle_deg", path, "deg")
            f = rd.number(t, "fraction", path, "-", required=False, default=1.0)
            routing = rd.construct(lambda: RadialRouting(a, f), (("routing", path),))
        else:
            y0, z0, y1, z1 = (rd.number(t, n, path, "m") for n in ("y0", "z0", "y1", "z1"))
            routing = rd.construct(lambda: LinearRouting(y0, z0, y1, z1), (("routing", path),))
        xs = rd.number(t, "X_start", path, "m", required=False, default=0.0)
        xe = rd.number(t, "X_end", path, "m", required=False, default=None)
        c, g, o = _read_cell(rd, t, path)
        return rd.construct(lambda: Tendon(routing, xs, xe, name, c, g, o), (("tendon", path),))

    def write(self, t, k):
        _num, _str = toml_num, toml_str
        rt = t.routing
        name = [f"name = {_str(t.name)}"] if t.name else []
        if isinstance(rt, RadialRouting):
            lines = ['kind = "radial"', *name,
                     f"angle_deg = {_num(rt.angle_deg)}  # [deg], from local +y toward +z",
                     f"fraction = {_num(rt.fraction)}  # of the local radius [-]"]
        elif isinstance(rt, LinearRouting):
            lines = ['kind = "linear"', *name,
                     f"y0 = {_num(rt.y0)}  # [m] at X_start", f"z0 = {_num(rt.z0)}  # [m] at X_start",
                     f"y1 = {_num(rt.y1)}  # [m] at X_end", f"z1 = {_num(rt.z1)}  # [m] at X_end"]
        else:
            raise InputError(f"tendons[{k}].routing", type(rt).__name__,
                             "radial or linear routing (a Python routing function cannot be written to a robot file)")
        lines.append(f"X_start = {_num(t.X_start)}  # [m]")
        if t.X_end is None:
            lines.append("# X_end omitted: anchored at the tip (X = L)")
        else:
            lines.append(f"X_end = {_num(t.X_end)}  # anchor [m]")
        return lines + _compliance_lines(t)


class DiskKind(TendonKind):
    """:class:`~tendoscope.model.robot.DiskTendon`: straight chords between guide disks with
    capstan friction (:mod:`tendoscope.model.disks`)."""

    name = "disks"
    file_keys = {"disks": ("kind", "name", "X", "offsets", "mu", "base_offset", "friction", "presliding",
                           "compliance", "load_gain", "load_offset")}

    tendon_type = DiskTendon

    def check(self, t, rod, f, disks=None):
        L = rod.L
        if t.X[-1] > L * (1 + 1e-12):
            raise InputError(f + ".X", t.X, f"disk positions in (0, L = {L} m]")
        holes = [(f + f".offsets[{i}]", x, o) for i, (x, o) in enumerate(zip(t.X, t.offsets, strict=True))]
        for name, X, (y, z) in holes + [(f + ".base_offset", 0.0, t.base_offset)]:
            check_finite(name + ".y", y, unit="m")
            check_finite(name + ".z", z, unit="m")
            d = math.hypot(y, z)
            if d <= 0:
                raise InputError(name, (y, z), "a hole away from the centre line")
            i = None if disks is None else disks.index_at(X, L)
            if i is not None:   # a described spacer disk: the hole must be on it
                R = disks.radius[i]
                if d > R * (1 + 1e-9):
                    raise InputError(name, (y, z), f"a hole within the disk radius (|d| = {d:.4g} m "
                                     f"<= disks.radius[{i}] = {R:.4g} m at X = {X:g} m)")
                continue
            r = float(rod.r(X))
            lim = limits.LIMITS["hole_offset"].hi
            if d > lim * r:
                raise InputError(name, (y, z), f"a hole within {lim:g} local radii of the centre "
                                 f"line (|d| <= {lim * r:.4g} m at X = {X:g} m; tendoscope.limits)")

    def friction(self, t):
        return t.mu

    def with_friction(self, t, mu):
        return replace(t, mu=float(mu))

    def disk_positions(self, t):
        return t.X

    def describe(self, t, rod, mm):
        holes = ", ".join(f"X = {mm(x)}: ({mm(o[0])}, {mm(o[1])})" for x, o in zip(t.X, t.offsets, strict=True))
        fr = f", {t.friction} friction, pre-sliding {mm(t.presliding)}" if t.friction != "capstan" else ""
        return f"disks, base hole ({mm(t.base_offset[0])}, {mm(t.base_offset[1])}), {holes}; mu = {t.mu:g}{fr}{_compliance_text(t)}"

    def model_nodes(self, t, L, quad):
        return [(X, None) for X in t.X]

    def transmission(self, columns, tendons, grid):
        from tendoscope.model.disks import DiskRouting
        from tendoscope.model.transmission import DiskTendons

        return DiskTendons(columns, [DiskRouting(t, grid.X, grid.rod) for t in tendons])

    def guides(self, t, X, rod):
        return Guides(np.asarray(t.X, dtype=float), np.asarray(t.offsets, dtype=float).reshape(-1, 2),
                      t.base_offset, float(t.mu), True,
                      float(t.presliding) if t.friction == "hysteretic" else 0.0)

    def breaks(self, t, L, field):
        return list(t.X)

    def anchor(self, t, rod):
        return t.X[-1], t.offsets[-1]

    def read(self, rd, t, path, kind, name):
        X = rd.numbers(t, "X", path, "m")
        if "offsets" not in t:
            raise rd.error(f"{path}.offsets", "nothing", "a list of [y, z] pairs [m] (required key)")
        offs = t["offsets"]
        if not isinstance(offs, list):
            raise rd.error(f"{path}.offsets", offs, "a list of [y, z] pairs [m], one per disk")
        if len(offs) > limits.MAX_LIST_ITEMS:
            raise rd.error(f"{path}.offsets", f"a list of {len(offs)} items",
                           f"at most {limits.MAX_LIST_ITEMS} items (tendoscope.limits)")
        offsets = tuple(rd.pair(o, f"{path}.offsets[{i}]", "m") for i, o in enumerate(offs))
        if len(offsets) != len(X):
            raise rd.error(f"{path}.offsets", len(offsets), f"one [y, z] pair per disk ({len(X)} disks in X)")
        mu = rd.number(t, "mu", path, "-", required=False, default=0.0)
        base = t.get("base_offset")
        base = None if base is None else rd.pair(base, f"{path}.base_offset", "m")
        friction = rd.string(t, "friction", path, default="capstan")
        pre = rd.number(t, "presliding", path, "m", required=False, default=0.0)
        c, g, o = _read_cell(rd, t, path)
        return rd.construct(lambda: DiskTendon(X, offsets, mu, base, name, friction, pre, c, g, o),
                            (("disk_tendon", path), ("tendon", path)))

    def write(self, t, k):
        _list, _num, _pair, _str = toml_list, toml_num, toml_pair, toml_str
        return ['kind = "disks"', *([f"name = {_str(t.name)}"] if t.name else []),
                f"X = {_list(t.X)}  # disk arc lengths [m]",
                "offsets = [" + ", ".join(_pair(o) for o in t.offsets) + "]  # [y, z] per disk [m]",
                f"mu = {_num(t.mu)}  # capstan friction [-]",
                f"base_offset = {_pair(t.base_offset)}  # base-plate hole [y, z] [m]",
                *([f"friction = {_str(t.friction)}  # follows the sliding direction",
                   f"presliding = {_num(t.presliding)}  # pre-sliding length [m]"]
                  if t.friction != "capstan" else []), *_compliance_lines(t)]


def _read_cell(rd, t, path):
    """``(compliance [m/N], load_gain [-], load_offset [N])`` of a ``[[tendon]]`` table."""
    return (rd.number(t, "compliance", path, "m/N", required=False, default=0.0),
            rd.number(t, "load_gain", path, "-", required=False, default=1.0),
            rd.number(t, "load_offset", path, "N", required=False, default=0.0))


def _compliance_text(t) -> str:
    """``robot show`` text of an elastic tendon's compliance and its load cell's calibration
    (empty when ideal)."""
    c = float(getattr(t, "compliance", 0.0))
    g, o = float(getattr(t, "load_gain", 1.0)), float(getattr(t, "load_offset", 0.0))
    return ((f", compliance {c * 1e3:g} mm/N" if c else "")
            + (f", load cell gain {g:g}, offset {o:g} N" if (g != 1.0 or o != 0.0) else ""))


def _compliance_lines(t) -> list[str]:
    """Robot-file lines of an elastic tendon's compliance and its load cell's calibration
    (none when ideal, so files of ideal tendons are unchanged)."""
    c = float(getattr(t, "compliance", 0.0))
    g, o = float(getattr(t, "load_gain", 1.0)), float(getattr(t, "load_offset", 0.0))
    out = [f"compliance = {toml_num(c)}  # tendon stretch per tension [m/N]"] if c else []
    if g != 1.0 or o != 0.0:
        out += [f"load_gain = {toml_num(g)}  # load cell: T_read = load_gain T + load_offset [-]",
                f"load_offset = {toml_num(o)}  # [N]"]
    return out


CONTINUOUS = register_tendon_kind(ContinuousKind())
DISKS = register_tendon_kind(DiskKind())
