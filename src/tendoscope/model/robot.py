"""Robot descriptions: plain, validated, immutable data.

Nothing here computes dynamics; :mod:`tendoscope.model.gvs` turns a :class:`Robot` and a
:class:`~tendoscope.model.basis.StrainBasis` into numerics.

Frames and units (SI throughout)
--------------------------------
- The rod is clamped at the spatial origin; its rest axis is the spatial +x axis.
- ``X`` is the arc length of the undeformed centre line, in metres, ``0 <= X <= L``.
- A tendon's routing ``d(X) = [0, y(X), z(X)]`` is the hole position in the local
  cross-section frame (metres); the local frame's x axis is the rod's tangent at rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, check_finite

# --------------------------------------------------------------------------- radius


@dataclass(frozen=True)
class Taper:
    """Linear taper of a circular cross-section: ``r(X) = r_base + (r_tip - r_base) X / L``.

    Radii in metres.
    """

    r_base: float
    r_tip: float

    def __post_init__(self):
        check_finite("rod.radius.r_base", self.r_base, positive=True, unit="m")
        check_finite("rod.radius.r_tip", self.r_tip, positive=True, unit="m")

    def radius(self, X, L):
        s = np.asarray(X, dtype=float) / L
        return self.r_base + (self.r_tip - self.r_base) * s

    def dradius(self, X, L):
        return np.full_like(np.asarray(X, dtype=float), (self.r_tip - self.r_base) / L)


@dataclass(frozen=True)
class RadiusTable:
    """Piecewise-linear radius through points ``(X_i, r_i)`` (metres), ``X`` increasing,
    covering ``[0, L]``."""

    X: tuple[float, ...]
    r: tuple[float, ...]

    def __post_init__(self):
        X = tuple(float(v) for v in self.X)
        r = tuple(float(v) for v in self.r)
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "r", r)
        if len(X) < 2 or len(X) != len(r):
            raise InputError("rod.radius", (X, r), "two equal-length lists X, r with >= 2 points")
        for i, v in enumerate(r):
            check_finite(f"rod.radius.r[{i}]", v, positive=True, unit="m")
        for i, v in enumerate(X):
            check_finite(f"rod.radius.X[{i}]", v, nonneg=True, unit="m")
        if any(b <= a for a, b in zip(X, X[1:], strict=False)):
            raise InputError("rod.radius.X", X, "strictly increasing arc lengths [m]")

    def radius(self, X, L):
        return np.interp(np.asarray(X, dtype=float), self.X, self.r)

    def dradius(self, X, L):
        Xa = np.asarray(X, dtype=float)
        slopes = np.diff(self.r) / np.diff(self.X)
        idx = np.clip(np.searchsorted(self.X, Xa, side="right") - 1, 0, len(slopes) - 1)
        return slopes[idx]


@dataclass(frozen=True)
class RadiusFunction:
    """Any radius profile given as Python callables ``r(X)`` and ``dr/dX(X)`` (metres).

    Not writable to a robot file.
    """

    fn: Callable
    dfn: Callable

    def radius(self, X, L):
        return np.asarray(self.fn(np.asarray(X, dtype=float)), dtype=float) * np.ones_like(X, dtype=float)

    def dradius(self, X, L):
        return np.asarray(self.dfn(np.asarray(X, dtype=float)), dtype=float) * np.ones_like(X, dtype=float)


# --------------------------------------------------------------------------- rod

LAWS = ("linear", "incompressible")
"""Constitutive laws of the rod (``Rod.law``; docs/constitutive-law.md):

- ``"linear"``: fixed section stiffness, internal wrench ``Ks (xi - xi*)``;
- ``"incompressible"``: the section follows the local stretch ``e = |v|`` of an
  incompressible material, couple ``Ks_ang (k - k*) / e^3`` and force
  ``Ks_lin (v - v*) / e``, the law of PyElastica's Cosserat rod."""

DEFAULT_LAW = "incompressible"
"""The constitutive law of a rod (preset or robot file) that names none. Soft-robot rods are
silicone-like (nu ~ 0.5) and their thin, tapered tips compress by 5-18 % under a few newtons
of tendon tension; the incompressible law models the widening of a compressed section and
matches the independent PyElastica plant, the linear law bends up to ~10 mm further at the tip
(docs/constitutive-law.md). It equals the linear law to first order in the strain. Use
``law = "linear"`` for the paper's model and for energy balances (``GVSModel.energy``)."""


@dataclass(frozen=True)
class Rod:
    """Material and geometry of the soft rod.

    Parameters
    ----------
    L : float
        Length [m].
    radius : Taper | RadiusTable | RadiusFunction
        Circular cross-section radius profile [m].
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson ratio [-], ``-1 < nu <= 0.5``; shear modulus ``G = E / (2 (1 + nu))``.
    rho : float
        Density [kg/m^3].
    eta : float
        Elastic (Kelvin-Voigt) damping coefficient [Pa*s]; damping cross-section matrix
        ``Ds = eta diag(I_x, 3 I_y, 3 I_z, 3 A, A, A)`` as in SoRoSim.
    law : str
        Constitutive law, one of :data:`LAWS` (default :data:`DEFAULT_LAW`,
        ``"incompressible"``).
    """

    L: float
    radius: Taper | RadiusTable | RadiusFunction
    E: float
    nu: float
    rho: float
    eta: float = 0.0
    law: str = DEFAULT_LAW

    def __post_init__(self):
        if self.law not in LAWS:
            raise InputError("rod.law", self.law, "one of " + ", ".join(f'"{x}"' for x in LAWS))
        check_finite("rod.L", self.L, positive=True, unit="m")
        limits.check("rod.L", self.L, "L")
        check_finite("rod.E", self.E, positive=True, unit="Pa")
        check_finite("rod.rho", self.rho, positive=True, unit="kg/m^3")
        check_finite("rod.eta", self.eta, nonneg=True, unit="Pa*s")
        nu = check_finite("rod.nu", self.nu, unit="-")
        if not (-1.0 < nu <= 0.5):
            raise InputError("rod.nu", self.nu, "a Poisson ratio in (-1, 0.5]")
        if isinstance(self.radius, RadiusTable):
            if abs(self.radius.X[0]) > 1e-12 or abs(self.radius.X[-1] - self.L) > 1e-9 * self.L:
                raise InputError("rod.radius.X", self.radius.X, f"points from 0 to L = {self.L} m")
        Xs = np.linspace(0.0, self.L, 41)
        r = np.asarray(self.radius.radius(Xs, self.L), dtype=float)
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            bad = int(np.argmax(~np.isfinite(r) | (r <= 0)))
            raise InputError("rod.radius", f"r({Xs[bad]:.4g} m) = {r[bad]!r}", "a radius > 0 [m] along the rod")
        rlim = limits.LIMITS["radius"]
        hi = min(rlim.hi, self.L)
        bad = (r < rlim.lo) | (r > hi)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError("rod.radius", f"r({Xs[i]:.4g} m) = {r[i]:.4g} m",
                             f"a radius in [{rlim.lo:g}, {hi:g}] m (at most 1 m and at most L; tendoscope.limits)")

    @property
    def G(self) -> float:
        """Shear modulus [Pa]."""
        return self.E / (2.0 * (1.0 + self.nu))

    def r(self, X):
        """Radius [m] at arc length ``X`` [m]."""
        return self.radius.radius(X, self.L)

    def dr(self, X):
        """Radius slope ``dr/dX`` [-] at arc length ``X`` [m]."""
        return self.radius.dradius(X, self.L)


# --------------------------------------------------------------------------- tendons


@dataclass(frozen=True)
class RadialRouting:
    """Tendon hole at a fixed angle and fraction of the local radius:
    ``d(X) = fraction * r(X) * [0, cos(angle), sin(angle)]``.

    ``angle_deg`` is measured in the local y-z plane from +y toward +z. Table I of the
    paper: tendon 1 at 90 deg, tendon 2 at 210 deg, tendon 3 at 330 deg, fraction 1.
    """

    angle_deg: float
    fraction: float = 1.0

    def __post_init__(self):
        check_finite("routing.angle_deg", self.angle_deg, unit="deg")
        f = check_finite("routing.fraction", self.fraction, nonneg=True, unit="-")
        if f > 1.0 + 1e-12:
            raise InputError("routing.fraction", self.fraction, "a fraction of the radius in [0, 1] (the tendon must lie inside the cross-section)")

    def offset(self, X, rod: Rod):
        a = math.radians(self.angle_deg)
        r = self.fraction * np.asarray(rod.r(X), dtype=float)
        dr = self.fraction * np.asarray(rod.dr(X), dtype=float)
        return r * math.cos(a), r * math.sin(a), dr * math.cos(a), dr * math.sin(a)


@dataclass(frozen=True)
class LinearRouting:
    """Tendon hole moving linearly from ``(y0, z0)`` at ``X_start`` to ``(y1, z1)`` at
    ``X_end`` (metres, local frame)."""

    y0: float
    z0: float
    y1: float
    z1: float

    def __post_init__(self):
        for n in ("y0", "z0", "y1", "z1"):
            check_finite(f"routing.{n}", getattr(self, n), unit="m")

    def offset(self, X, rod: Rod, X_start: float = 0.0, X_end: float | None = None):
        X = np.asarray(X, dtype=float)
        X_end = rod.L if X_end is None else X_end
        span = X_end - X_start
        s = (X - X_start) / span
        y = self.y0 + (self.y1 - self.y0) * s
        z = self.z0 + (self.z1 - self.z0) * s
        return y, z, np.full_like(X, (self.y1 - self.y0) / span), np.full_like(X, (self.z1 - self.z0) / span)


@dataclass(frozen=True)
class FunctionRouting:
    """Any routing given by a callable ``fn(X) -> (y, z, dy/dX, dz/dX)`` (metres).

    Not writable to a robot file.
    """

    fn: Callable

    def offset(self, X, rod: Rod):
        y, z, dy, dz = self.fn(np.asarray(X, dtype=float))
        one = np.ones_like(np.asarray(X, dtype=float))
        return (np.asarray(y) * one, np.asarray(z) * one, np.asarray(dy) * one, np.asarray(dz) * one)


Routing = RadialRouting | LinearRouting | FunctionRouting


@dataclass(frozen=True)
class Tendon:
    """A tendon embedded along the rod (continuous routing, frictionless), paper eqs. 11-13.

    It runs from ``X_start`` to ``X_end`` (metres; ``X_end=None`` means the tip) and is
    anchored at ``X_end``; it is pulled from the base side.
    """

    routing: Routing
    X_start: float = 0.0
    X_end: float | None = None
    name: str = ""

    def span(self, L: float) -> tuple[float, float]:
        return float(self.X_start), float(L if self.X_end is None else self.X_end)

    def offset(self, X, rod: Rod):
        """``(y, z, dy/dX, dz/dX)`` of the tendon hole at arc lengths ``X`` [m]."""
        if isinstance(self.routing, LinearRouting):
            a, b = self.span(rod.L)
            return self.routing.offset(X, rod, a, b)
        return self.routing.offset(X, rod)


@dataclass(frozen=True)
class DiskTendon:
    """A tendon routed externally through guide disks (paper Section V.A, eqs. 23-26).

    The tendon leaves the actuator at the base plate hole ``base_offset`` (X = 0) and
    runs in straight chords between the disk holes at ``X[i]`` with hole offsets
    ``offsets[i] = (y_i, z_i)`` (local frame, metres); it is anchored at the last disk.
    At each intermediate disk the tension falls by the capstan law ``exp(-mu phi)``.

    ``friction`` (one of :data:`tendoscope.model.friction.FRICTION_LAWS`): ``"capstan"``
    (default, the paper's one-directional law) or ``"hysteretic"``, where each intermediate
    disk carries a friction state ``s`` in [-1, 1] that follows the sliding direction, with
    the pre-sliding length ``presliding`` [m] (> 0; see :mod:`tendoscope.model.friction`).
    """

    X: tuple[float, ...]
    offsets: tuple[tuple[float, float], ...]
    mu: float = 0.0
    base_offset: tuple[float, float] | None = None
    name: str = ""
    friction: str = "capstan"
    presliding: float = 0.0

    def __post_init__(self):
        X = tuple(float(v) for v in self.X)
        offs = tuple((float(a), float(b)) for a, b in self.offsets)
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "offsets", offs)
        if len(X) < 1 or len(X) != len(offs):
            raise InputError("disk_tendon.X", X, "one or more disk positions, as many as offsets")
        for i, v in enumerate(X):
            check_finite(f"disk_tendon.X[{i}]", v, positive=True, unit="m")
        if any(b <= a for a, b in zip(X, X[1:], strict=False)):
            raise InputError("disk_tendon.X", X, "strictly increasing disk arc lengths [m]")
        check_finite("disk_tendon.mu", self.mu, nonneg=True, unit="-")
        from tendoscope.model.friction import check_friction

        object.__setattr__(self, "presliding", check_friction(self.friction, self.presliding))
        if self.base_offset is None:
            object.__setattr__(self, "base_offset", offs[0])
        else:
            object.__setattr__(self, "base_offset", (float(self.base_offset[0]), float(self.base_offset[1])))


AnyTendon = Tendon | DiskTendon


# --------------------------------------------------------------------------- robot


def check_plausible(robot: Robot) -> Robot:
    """``robot`` if its material parameters are within :data:`tendoscope.limits.LIMITS`
    (``E``, ``rho``, ``eta``, disk friction ``mu``); :class:`InputError` otherwise. Robot
    files and the command line check this; the geometry is always checked by
    :class:`Rod` and :class:`Robot` themselves (fits may pass through scaled parameters)."""
    rod = robot.rod
    for name in ("E", "rho", "eta"):
        limits.check(f"rod.{name}", getattr(rod, name), name)
    for k, t in enumerate(robot.tendons):
        if isinstance(t, DiskTendon):
            limits.check(f"tendons[{k}].mu", t.mu, "mu")
    return robot



@dataclass(frozen=True)
class Robot:
    """A tendon-driven soft manipulator: one rod, clamped at the origin along +x, and its
    tendons (continuous :class:`Tendon` or disk-guided :class:`DiskTendon`)."""

    rod: Rod
    tendons: tuple[AnyTendon, ...] = field(default_factory=tuple)
    name: str = "robot"

    def __post_init__(self):
        object.__setattr__(self, "tendons", tuple(self.tendons))
        L = self.rod.L
        for k, t in enumerate(self.tendons):
            f = f"tendons[{k}]"
            if isinstance(t, Tendon):
                a, b = t.span(L)
                check_finite(f + ".X_start", a, nonneg=True, unit="m")
                check_finite(f + ".X_end", b, positive=True, unit="m")
                if not (0 <= a < b <= L * (1 + 1e-12)):
                    raise InputError(f + ".X_end", (a, b), f"a span 0 <= X_start < X_end <= L = {L} m")
                Xs = np.linspace(a, b, 41)
                y, z, dy, dz = t.offset(Xs, self.rod)
                rad = np.asarray(self.rod.r(Xs))
                dist = np.hypot(y, z)
                if not np.all(np.isfinite(dist)) or not np.all(np.isfinite(dy)) or not np.all(np.isfinite(dz)):
                    raise InputError(f + ".routing", t.routing, "finite offsets and slopes along the span")
                bad = dist > rad * (1 + 1e-9)
                if np.any(bad):
                    i = int(np.argmax(bad))
                    raise InputError(f + ".routing", f"|d({Xs[i]:.4g} m)| = {dist[i]:.4g} m",
                                     f"a tendon inside the cross-section (|d| <= r = {rad[i]:.4g} m)")
            elif isinstance(t, DiskTendon):
                if t.X[-1] > L * (1 + 1e-12):
                    raise InputError(f + ".X", t.X, f"disk positions in (0, L = {L} m]")
                holes = [(f + f".offsets[{i}]", x, o) for i, (x, o) in enumerate(zip(t.X, t.offsets, strict=True))]
                for name, X, (y, z) in holes + [(f + ".base_offset", 0.0, t.base_offset)]:
                    check_finite(name + ".y", y, unit="m")
                    check_finite(name + ".z", z, unit="m")
                    d = math.hypot(y, z)
                    if d <= 0:
                        raise InputError(name, (y, z), "a hole away from the centre line")
                    r = float(self.rod.r(X))
                    lim = limits.LIMITS["hole_offset"].hi
                    if d > lim * r:
                        raise InputError(name, (y, z), f"a hole within {lim:g} local radii of the centre "
                                         f"line (|d| <= {lim * r:.4g} m at X = {X:g} m; tendoscope.limits)")
            else:
                raise InputError(f, t, "a Tendon or DiskTendon")

    @property
    def n_tendons(self) -> int:
        return len(self.tendons)

    def replace(self, **changes) -> Robot:
        """A copy with some fields changed (the object itself is immutable)."""
        import dataclasses

        return dataclasses.replace(self, **changes)

    def with_material(self, E=None, rho=None, eta=None, mu=None) -> Robot:
        """A copy with some material parameters changed: Young's modulus ``E`` [Pa] (the shear
        modulus follows at fixed ``nu``), density ``rho`` [kg/m^3], Kelvin-Voigt viscosity
        ``eta`` [Pa*s] and the capstan friction ``mu`` [-] of every disk-guided tendon
        (``None`` keeps a value). Validated like the constructors."""
        import dataclasses

        ch = {k: v for k, v in (("E", E), ("rho", rho), ("eta", eta)) if v is not None}
        rod = dataclasses.replace(self.rod, **ch) if ch else self.rod
        tendons = self.tendons
        if mu is not None:
            tendons = tuple(dataclasses.replace(t, mu=float(mu)) if isinstance(t, DiskTendon) else t
                            for t in tendons)
        return dataclasses.replace(self, rod=rod, tendons=tendons)

    def with_law(self, law: str) -> Robot:
        """A copy whose rod follows the constitutive law ``law`` (one of :data:`LAWS`)."""
        import dataclasses

        return dataclasses.replace(self, rod=dataclasses.replace(self.rod, law=law))

    def geometry_key(self) -> Robot:
        """This robot with unit ``E``, ``rho``, ``eta`` and zero disk friction: two robots with
        the same key differ only in material (see :meth:`with_material`)."""
        return self.with_material(E=1.0, rho=1.0, eta=1.0, mu=0.0)
