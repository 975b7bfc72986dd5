"""Disk tendons for the tests of the compiled disk paths (a helper module, not a test)."""

from tendoscope.model.robot import DiskTendon
from tendoscope.setups.paper import PAPER_ROD

L = PAPER_ROD.L


def disk_tendon(n: int, y: float, z: float, mu: float) -> DiskTendon:
    """``n`` equally spaced disks up to the tip of the paper's rod, their holes at ``(y, z)``
    times the local radius in the cross-section [-], capstan friction ``mu``."""
    r = PAPER_ROD.r
    X = tuple(L * (i + 1) / n for i in range(n))
    return DiskTendon(X, tuple((y * float(r(x)), z * float(r(x))) for x in X), mu=mu,
                      base_offset=(y * float(r(0.0)), z * float(r(0.0))))
