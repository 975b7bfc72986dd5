"""Strain bases ``xi(X) = Phi(X) q + xi_star`` (paper eq. 6).

Strain order (angular first): ``[k_x (torsion), k_y, k_z (bending), e_x (elongation),
g_y, g_z (shear)]``; mode names ``tx, ky, kz, ex, sy, sz``.

Units of ``q``: the angular rows of ``Phi`` are scaled by ``1/L`` (as SoRoSim does), so the
constant-curvature coordinate of a bending mode is the bending angle in radians
(``q = kappa L``) and linear coordinates are dimensionless strains. The observer weights
``Q``, ``R`` refer to these units.

Columns are ordered by strain mode (tx, ky, kz, ex, sy, sz), then by degree; a mode of
degree ``d`` adds ``d + 1`` DoF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError

MODES = ("tx", "ky", "kz", "ex", "sy", "sz")
MODE_TITLES = {
    "tx": "torsion", "ky": "bending about y", "kz": "bending about z",
    "ex": "elongation", "sy": "shear y", "sz": "shear z",
}
ANGULAR = (True, True, True, False, False, False)
XI_STAR = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
"""Rest strain of a straight rod along its local x axis [1/m, -]."""


def _three_term(s: np.ndarray, d: int, step) -> np.ndarray:
    """Polynomials ``p_0 = 1``, ``p_1 = x``, ``p_(n+1) = step(n, x, p_n, p_(n-1))`` of
    ``x = 2 s - 1`` (the abscissa shifted to [-1, 1]), n = 0..d, at ``s``."""
    x = 2.0 * s - 1.0
    out = np.empty((d + 1,) + s.shape)
    out[0] = 1.0
    if d >= 1:
        out[1] = x
    for n in range(1, d):
        out[n + 1] = step(n, x, out[n], out[n - 1])
    return out


def _legendre(s: np.ndarray, d: int) -> np.ndarray:
    """Shifted (unnormalised) Legendre polynomials ``P_n(2 s - 1)``, n = 0..d, at ``s``."""
    return _three_term(s, d, lambda n, x, p, pm: ((2 * n + 1) * x * p - n * pm) / (n + 1))


def _chebyshev(s: np.ndarray, d: int) -> np.ndarray:
    """Shifted Chebyshev polynomials of the first kind ``T_n(2 s - 1)``, n = 0..d."""
    return _three_term(s, d, lambda n, x, p, pm: 2.0 * x * p - pm)


def _monomial(s: np.ndarray, d: int) -> np.ndarray:
    """Monomials ``s^n``, n = 0..d."""
    return np.stack([s**n for n in range(d + 1)])


FAMILIES = {"legendre": _legendre, "chebyshev": _chebyshev, "monomial": _monomial}


@dataclass(frozen=True)
class StrainBasis:
    """A polynomial strain basis with an independent degree per strain mode.

    Parameters
    ----------
    degrees : tuple of 6 ints
        Degree per mode in the order ``tx, ky, kz, ex, sy, sz``; ``-1`` switches a mode
        off (its strain stays at rest).
    family : str
        ``"legendre"`` (default, as in the paper), ``"chebyshev"`` or ``"monomial"``,
        all on the normalised abscissa ``s = X / L``.
    """

    degrees: tuple[int, int, int, int, int, int]
    family: str = "legendre"

    def __post_init__(self):
        degs = tuple(int(d) for d in self.degrees)
        object.__setattr__(self, "degrees", degs)
        if len(degs) != 6:
            raise InputError("basis", self.degrees, "six degrees (tx, ky, kz, ex, sy, sz)")
        for m, d in zip(MODES, degs, strict=True):
            if d < -1 or d > 30:
                raise InputError(f"basis.{m}", d, "a degree in 0..30 (or -1 for off)")
        if self.family not in FAMILIES:
            raise InputError("basis.family", self.family, "one of " + ", ".join(FAMILIES))
        if self.ndof == 0:
            raise InputError("basis", self.spec, "at least one strain mode switched on (zero DoF)")

    @classmethod
    def parse(cls, spec: str) -> StrainBasis:
        """Parse ``"[family:]mode=degree,..."``, e.g. ``"ky=4,ex=4"`` or ``"chebyshev:ky=2"``.

        Modes: ``tx`` torsion, ``ky``/``kz`` bending about y/z, ``ex`` elongation,
        ``sy``/``sz`` shear. Modes not named are off.
        """
        if not isinstance(spec, str) or not spec.strip():
            raise InputError("basis", spec, "a list like 'ky=4,ex=4' (modes tx, ky, kz, ex, sy, sz)")
        family = "legendre"
        body = spec.strip()
        if ":" in body:
            family, body = (p.strip() for p in body.split(":", 1))
            if family not in FAMILIES:
                raise InputError("basis family", family, "one of " + ", ".join(FAMILIES))
        degs = [-1] * 6
        for item in body.split(","):
            item = item.strip()
            if not item:
                continue
            if "=" not in item:
                raise InputError("basis", item, "mode=degree, e.g. ky=2")
            m, d = (p.strip() for p in item.split("=", 1))
            if m not in MODES:
                raise InputError("basis mode", m, "one of tx, ky, kz, ex, sy, sz")
            try:
                di = int(d)
            except ValueError:
                raise InputError(f"basis.{m}", d, "an integer polynomial degree >= 0") from None
            if di < 0:
                raise InputError(f"basis.{m}", di, "an integer polynomial degree >= 0")
            if degs[MODES.index(m)] != -1:
                raise InputError("basis", m, "each mode named once")
            degs[MODES.index(m)] = di
        return cls(tuple(degs), family)

    @property
    def ndof(self) -> int:
        return sum(d + 1 for d in self.degrees)

    @property
    def spec(self) -> str:
        body = ",".join(f"{m}={d}" for m, d in zip(MODES, self.degrees, strict=True) if d >= 0)
        return body if self.family == "legendre" else f"{self.family}:{body}"

    @property
    def max_degree(self) -> int:
        return max(self.degrees)

    def labels(self) -> list[str]:
        """Names of the generalised coordinates, e.g. ``["ky0", "ky1", "ex0"]``."""
        return [f"{m}{j}" for m, d in zip(MODES, self.degrees, strict=True) for j in range(d + 1)]

    def units(self) -> list[str]:
        """Unit of each coordinate: ``rad`` for angular modes, ``-`` for linear ones."""
        return [("rad" if ANGULAR[i] else "-") for i, d in enumerate(self.degrees) for _ in range(d + 1)]

    def evaluate(self, X, L: float) -> np.ndarray:
        """``Phi(X)`` at arc lengths ``X`` [m]: array of shape ``(len(X), 6, ndof)``."""
        X = np.atleast_1d(np.asarray(X, dtype=float))
        s = X / L
        fam = FAMILIES[self.family]
        out = np.zeros((X.size, 6, self.ndof))
        col = 0
        for i, d in enumerate(self.degrees):
            if d < 0:
                continue
            vals = fam(s, d)  # (d+1, N)
            scale = 1.0 / L if ANGULAR[i] else 1.0
            out[:, i, col:col + d + 1] = vals.T * scale
            col += d + 1
        return out
