"""Known external loads of a GVS model (``model.loads``): gravity and point wrenches,
written as ``F(q) = Be(q) u_e`` (paper eq. 9). Units: SI; frames as in :mod:`tendoscope.model.gvs`."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, check_finite
from tendoscope.model.checks import check_vector


@dataclass(frozen=True)
class PointLoad:
    """A point wrench at arc length ``X`` [m]: ``force`` [N] and ``moment`` [N*m] (about the
    cross-section origin), expressed in the ``frame`` ``"spatial"`` (default) or ``"local"``
    (the cross-section frame, following the body)."""

    X: float
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    moment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str = "spatial"

    def __post_init__(self):
        check_finite("point_load.X", self.X, nonneg=True, unit="m")
        f = tuple(check_vector("point_load.force", self.force, 3, "force [N]", "force").tolist())
        m = tuple(check_vector("point_load.moment", self.moment, 3, "moment [N*m]", "moment").tolist())
        object.__setattr__(self, "force", f)
        object.__setattr__(self, "moment", m)
        if self.frame not in ("spatial", "local"):
            raise InputError("point_load.frame", self.frame, "'spatial' or 'local'")

    @property
    def wrench(self) -> np.ndarray:
        return np.array(self.moment + self.force)


@dataclass(frozen=True)
class Loads:
    """Known external loads, written as ``F(q) = Be(q) u_e`` (eq. 9): one column of ``Be``
    for gravity (if non-zero) and one per point load; ``u_e`` scales each (default 1)."""

    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    points: tuple[PointLoad, ...] = field(default_factory=tuple)

    def __post_init__(self):
        g = tuple(check_vector("gravity", self.gravity, 3, "gx, gy, gz [m/s^2]").tolist())
        limits.check("gravity", math.hypot(*g), "gravity")
        object.__setattr__(self, "gravity", g)
        object.__setattr__(self, "points", tuple(self.points))

    @functools.cached_property
    def has_gravity(self) -> bool:
        """Whether the gravity vector is non-zero (cached: read on every model call)."""
        return any(v != 0.0 for v in self.gravity)

    @property
    def n_inputs(self) -> int:
        return int(self.has_gravity) + len(self.points)

    def names(self) -> list[str]:
        out = ["gravity"] if self.has_gravity else []
        return out + [f"point@{p.X:g}m" for p in self.points]
