"""Tendon descriptions: plain, validated, immutable data (``model.tendons``; re-exported by
:mod:`tendoscope.model.robot`). Their behaviour -- validation against the rod, the model
transmission, guide holes, friction, robot-file form -- is their kind's
(:mod:`tendoscope.model.tendon_kinds`). Frames and units as in :mod:`tendoscope.model.robot`:
a routing ``d(X) = [0, y(X), z(X)]`` is the hole position in the local cross-section frame [m].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Protocol, runtime_checkable

import numpy as np

from tendoscope.errors import InputError, check_finite

if TYPE_CHECKING:
    from tendoscope.model.robot import Rod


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
    needs_span: ClassVar[bool] = True  # offset() takes the tendon's X_start, X_end (class attribute, not a field)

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


@runtime_checkable
class Routing(Protocol):
    """What a continuous tendon's routing provides: ``offset(X, rod) -> (y, z, dy/dX,
    dz/dX)`` [m, -] of the hole in the local frame (open: any object with this method;
    :class:`RadialRouting`, :class:`LinearRouting`, :class:`FunctionRouting` are built in).
    A routing with ``needs_span = True`` also takes the tendon's ``X_start``, ``X_end``."""

    def offset(self, X, rod: Rod):
        ...


@dataclass(frozen=True)
class Tendon:
    """A tendon embedded along the rod (continuous routing, frictionless), paper eqs. 11-13.

    It runs from ``X_start`` to ``X_end`` (metres; ``X_end=None`` means the tip) and is
    anchored at ``X_end``; it is pulled from the base side. ``compliance`` [m/N] >= 0: the
    tendon's own stretch per newton of tension (an elastic tendon, :func:`tendon_compliance`;
    default 0, inextensible); ``load_gain`` [-] > 0 and ``load_offset`` [N]: the calibration of
    its load cell (:func:`load_cell`; default 1 and 0, ideal).
    """

    routing: Routing
    X_start: float = 0.0
    X_end: float | None = None
    name: str = ""
    compliance: float = 0.0
    load_gain: float = 1.0
    load_offset: float = 0.0

    def __post_init__(self):
        _check_elastic_and_cell(self)

    def span(self, L: float) -> tuple[float, float]:
        return float(self.X_start), float(L if self.X_end is None else self.X_end)

    def offset(self, X, rod: Rod):
        """``(y, z, dy/dX, dz/dX)`` of the tendon hole at arc lengths ``X`` [m]."""
        if getattr(self.routing, "needs_span", False):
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
    ``compliance`` [m/N] >= 0: the tendon's stretch per newton (:func:`tendon_compliance`);
    ``load_gain`` [-] > 0, ``load_offset`` [N]: the load cell's calibration (:func:`load_cell`).
    """

    X: tuple[float, ...]
    offsets: tuple[tuple[float, float], ...]
    mu: float = 0.0
    base_offset: tuple[float, float] | None = None
    name: str = ""
    friction: str = "capstan"
    presliding: float = 0.0
    compliance: float = 0.0
    load_gain: float = 1.0
    load_offset: float = 0.0

    def __post_init__(self):
        _check_elastic_and_cell(self)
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


def check_compliance(c) -> float:
    """A tendon compliance [m/N] as a float (finite, >= 0), :class:`InputError` otherwise."""
    return check_finite("tendon.compliance", c, nonneg=True, unit="m/N")


def _check_elastic_and_cell(t) -> None:
    object.__setattr__(t, "compliance", check_compliance(t.compliance))
    object.__setattr__(t, "load_gain", check_finite("tendon.load_gain", t.load_gain, positive=True, unit="-"))
    object.__setattr__(t, "load_offset", check_finite("tendon.load_offset", t.load_offset, unit="N"))


def load_cell(tendons) -> tuple[np.ndarray, np.ndarray]:
    """``(gain [-], offset [N])`` (n_a,) of each tendon's load cell (1, 0 for a kind without
    the fields). The cell reads ``T_read = gain T + offset`` for the tension ``T`` [N]; in
    actuator forces (``u = -T``) ``u_read = gain u - offset``, so ``u = (u_read + offset) / gain``."""
    g = np.array([float(getattr(t, "load_gain", 1.0)) for t in tendons])
    o = np.array([float(getattr(t, "load_offset", 0.0)) for t in tendons])
    return g, o


def tendon_compliance(tendons) -> np.ndarray:
    """Compliance [m/N] (n_a,) of each tendon (0 for a kind without the field).

    An elastic tendon stretches by ``c T`` under tension ``T >= 0``; the encoder sits on the
    motor side, so for the same path through the robot the motor has reeled in ``c T`` more:
    the reading is ``y_motor = y_path(q) - c T`` (``y`` negative when reeled in). Under force
    control the stretch does not change the rod's equilibrium (the rod feels ``T`` either way);
    it only changes what the encoder reads."""
    return np.array([float(getattr(t, "compliance", 0.0)) for t in tendons])


AnyTendon = Tendon | DiskTendon
"""The built-in tendon kinds (any type registered in :mod:`tendoscope.model.tendon_kinds` is
accepted as a robot tendon)."""
