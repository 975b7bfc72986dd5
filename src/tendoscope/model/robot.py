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

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, check_finite
from tendoscope.model.tendon_kinds import kind_of
from tendoscope.model.tendons import (  # noqa: F401  (re-exported: the tendon data live there)
    AnyTendon,
    DiskTendon,
    FunctionRouting,
    LinearRouting,
    RadialRouting,
    Routing,
    Tendon,
)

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


# --------------------------------------------------------------------------- spacer disks


def _per_disk(field: str, v, n: int) -> tuple[float, ...]:
    """``v`` as ``n`` floats: a number is repeated, a sequence must have ``n`` items."""
    if isinstance(v, int | float | np.floating | np.integer):
        return (float(v),) * n
    try:
        out = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise InputError(field, v, f"a number or a list of {n} numbers (one per disk)") from None
    if len(out) != n:
        raise InputError(field, v, f"a number or a list of {n} numbers (one per disk)")
    return out


@dataclass(frozen=True)
class SpacerDisks:
    """Rigid spacer disks fixed to the rod: rigid bodies whose centre of mass is on the centre
    line at arc length ``X_i`` [m], with mass ``mass_i`` [kg], rotary inertia about the rod
    tangent ``inertia_axial_i`` and about a diameter ``inertia_diametral_i`` [kg m^2] (in the
    cross-section frame at ``X_i``) and outer radius ``radius_i`` [m]. A number for ``mass``,
    the inertias or ``radius`` applies to every disk.

    The GVS model adds each disk's inertia ``diag(J_ax, J_d, J_d, m, m, m)`` at its
    cross-section frame to the mass matrix, the Coriolis terms and the gravity load
    (:mod:`tendoscope.model.gvs`); the plant lumps it on its nearest node and elements. Tendon
    holes at a disk's arc length must lie within its radius (instead of the 5 local rod radii
    of a bare rod, :data:`tendoscope.limits.LIMITS` ``hole_offset``). A disk at ``X = 0`` (the
    base plate) only sets the base holes' radius: the clamped base does not move."""

    X: tuple[float, ...]
    mass: tuple[float, ...] | float = 0.0
    inertia_axial: tuple[float, ...] | float = 0.0
    inertia_diametral: tuple[float, ...] | float = 0.0
    radius: tuple[float, ...] | float = 0.0

    def __post_init__(self):
        try:
            X = tuple(float(v) for v in self.X)
        except (TypeError, ValueError):
            raise InputError("disks.X", self.X, "a list of disk arc lengths [m]") from None
        n = len(X)
        if n == 0:
            raise InputError("disks.X", self.X, "at least one disk arc length [m]")
        if n > limits.MAX_LIST_ITEMS:
            raise InputError("disks.X", f"{n} disks", f"at most {limits.MAX_LIST_ITEMS} disks (tendoscope.limits)")
        for i, v in enumerate(X):
            check_finite(f"disks.X[{i}]", v, nonneg=True, unit="m")
        if any(b <= a for a, b in zip(X, X[1:], strict=False)):
            raise InputError("disks.X", X, "strictly increasing disk arc lengths [m]")
        object.__setattr__(self, "X", X)
        for name, unit, positive in (("mass", "kg", False), ("inertia_axial", "kg m^2", False),
                                     ("inertia_diametral", "kg m^2", False), ("radius", "m", True)):
            vals = _per_disk(f"disks.{name}", getattr(self, name), n)
            for i, v in enumerate(vals):
                check_finite(f"disks.{name}[{i}]", v, positive=positive, nonneg=not positive, unit=unit)
            object.__setattr__(self, name, vals)
        for i, (ja, jd) in enumerate(zip(self.inertia_axial, self.inertia_diametral, strict=True)):
            if ja > 2.0 * jd * (1 + 1e-9):
                raise InputError(f"disks.inertia_axial[{i}]", ja, f"at most 2 x inertia_diametral = "
                                 f"{2 * jd:.4g} kg m^2 (a rigid body's inertias obey J_ax <= 2 J_d)")

    @property
    def n(self) -> int:
        return len(self.X)

    @property
    def total_mass(self) -> float:
        """Sum of the disk masses [kg]."""
        return float(sum(self.mass))

    def index_at(self, X: float, L: float) -> int | None:
        """Index of the disk at arc length ``X`` [m] (within ``1e-9 L``), ``None`` if none."""
        for i, x in enumerate(self.X):
            if abs(x - X) <= 1e-9 * L:
                return i
        return None

    def inertia(self) -> np.ndarray:
        """``(n, 6)`` diagonals ``[J_ax, J_d, J_d, m, m, m]`` of the disks' spatial inertia in
        their cross-section frames (angular part first, as the GVS twist) [kg m^2, kg]."""
        return np.array([[a, d, d, m, m, m] for a, d, m in
                         zip(self.inertia_axial, self.inertia_diametral, self.mass, strict=True)], dtype=float)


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
        mu = kind_of(t).friction(t)
        if mu is not None:
            limits.check(f"tendons[{k}].mu", mu, "mu")
    return robot



@dataclass(frozen=True)
class Robot:
    """A tendon-driven soft manipulator: one rod, clamped at the origin along +x, its
    tendons (continuous :class:`Tendon` or disk-guided :class:`DiskTendon`) and, optionally,
    rigid spacer disks (:class:`SpacerDisks`, ``None``: a bare rod)."""

    rod: Rod
    tendons: tuple = field(default_factory=tuple)
    name: str = "robot"
    disks: SpacerDisks | None = None

    def __post_init__(self):
        object.__setattr__(self, "tendons", tuple(self.tendons))
        if self.disks is not None:
            if not isinstance(self.disks, SpacerDisks):
                raise InputError("disks", type(self.disks).__name__, "a SpacerDisks or None")
            L = self.rod.L
            if self.disks.X[-1] > L * (1 + 1e-12):
                raise InputError("disks.X", self.disks.X, f"disk arc lengths in [0, L = {L} m]")
            r = np.asarray(self.rod.r(np.asarray(self.disks.X)), dtype=float)
            for i, (R, rr) in enumerate(zip(self.disks.radius, r, strict=True)):
                if R < rr:
                    raise InputError(f"disks.radius[{i}]", R, f"a disk radius >= the rod radius "
                                     f"{rr:.4g} m at X = {self.disks.X[i]:g} m")
        for k, t in enumerate(self.tendons):
            f = f"tendons[{k}]"
            kind_of(t, f).check(t, self.rod, f, self.disks)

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
            tendons = tuple(kind_of(t).with_friction(t, float(mu)) for t in tendons)
        return dataclasses.replace(self, rod=rod, tendons=tendons)

    def with_law(self, law: str) -> Robot:
        """A copy whose rod follows the constitutive law ``law`` (one of :data:`LAWS`)."""
        import dataclasses

        return dataclasses.replace(self, rod=dataclasses.replace(self.rod, law=law))

    def geometry_key(self) -> Robot:
        """This robot with unit ``E``, ``rho``, ``eta``, zero disk friction, a unit pre-sliding
        length (hysteretic tendons) and ideal readings (no compliance, unit load-cell gain, no
        offset): two robots with the same key differ only in material, friction parameters
        and reading calibration, none of which changes a model's discretisation (see
        :meth:`with_material`, :meth:`GVSModel.with_robot
        <tendoscope.model.gvs.GVSModel.with_robot>`)."""
        import dataclasses

        r = self.with_material(E=1.0, rho=1.0, eta=1.0, mu=0.0)
        tendons = []
        for t in r.tendons:
            ch = {k: v for k, v in (("compliance", 0.0), ("load_gain", 1.0), ("load_offset", 0.0))
                  if hasattr(t, k)}
            if getattr(t, "friction", "capstan") == "hysteretic":
                ch["presliding"] = 1.0
            tendons.append(dataclasses.replace(t, **ch) if ch else t)
        return dataclasses.replace(r, tendons=tuple(tendons))
