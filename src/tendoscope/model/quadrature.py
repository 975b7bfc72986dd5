"""Gauss-Legendre quadrature on a rod cut into sections (shared by the polynomial and the
fitted strain bases)."""

from __future__ import annotations

import numpy as np


def section_quadrature(breaks, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points [m] and weights [m], ``n`` per section between consecutive
    ``breaks`` [m] (so no quadrature interval straddles a section joint)."""
    xg, wg = np.polynomial.legendre.leggauss(int(n))
    b = np.asarray(breaks, dtype=float)
    a, h = b[:-1, None], np.diff(b)[:, None]
    return (a + 0.5 * h * (xg + 1.0)).ravel(), (0.5 * h * wg).ravel()
