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


# --------------------------------------------------------------------------- tendons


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
    """A tendon-driven soft manipulator: one rod, clamped at the origin along +x, and its
    tendons (continuous :class:`Tendon` or disk-guided :class:`DiskTendon`)."""

    rod: Rod
    tendons: tuple = field(default_factory=tuple)
    name: str = "robot"

    def __post_init__(self):
        object.__setattr__(self, "tendons", tuple(self.tendons))
        for k, t in enumerate(self.tendons):
            f = f"tendons[{k}]"
            kind_of(t, f).check(t, self.rod, f)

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
        """This robot with unit ``E``, ``rho``, ``eta`` and zero disk friction: two robots with
        the same key differ only in material (see :meth:`with_material`)."""
        return self.with_material(E=1.0, rho=1.0, eta=1.0, mu=0.0)
