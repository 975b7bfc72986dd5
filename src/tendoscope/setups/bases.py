"""Strain-basis choices (issue 8): the converged reference bases used as "truth" for the
basis study and the POD snapshots, and the default observer bases chosen by the study in
``docs/bases.md`` (``benchmarks/bench_bases.py``)."""

from __future__ import annotations

from tendoscope.model.robot import DiskTendon, Robot

REFERENCE_BASIS_DISKS = "sections=disks:ky=4,kz=4,ex=2,sy=2,sz=2"
"""Converged reference for disk-guided robots: one polynomial per disk interval (the
curvature jumps at every disk), degree 4 in bending, 2 in elongation and shear. Without the
shear modes it matches an independent shooting solution of the shear-rigid statics to
0.05 mm at the tip at 1-7 N (tests/test_bases.py); the shear modes move the prototype's tip
by 1.5 mm at 3 N, toward the PyElastica plant (which has shear)."""

REFERENCE_BASIS_PLANAR_DISKS = "sections=disks:ky=4,ex=2,sz=2"
"""As :data:`REFERENCE_BASIS_DISKS` for robots whose tendons all lie in the x-z plane
(bending about y, shear along z only), e.g. the prototype."""

REFERENCE_BASIS_CONTINUOUS = "compliance:ky=6,kz=6,ex=3,sy=2,sz=2"
"""Converged reference for continuous tendons: compliance-weighted polynomials of high
degree (the strain is smooth between the ends), with shear."""

REFERENCE_BASIS_PLANAR_CONTINUOUS = "compliance:ky=6,ex=3,sz=2"

DEFAULT_OBSERVER_BASIS_ONE = "compliance:ky=5,ex=1"
"""Default observer basis for one tendon (``tendoscope estimate`` without ``--basis``): the
fewest DoF (8) of the robot-independent families within 3 mm of the converged reference at
0-7 N with gravity on the prototype (docs/bases.md); 4.9 mm mean tip error on the plant
recording. A fitted basis (``tendoscope basis fit --dof 3``) is within 3 mm with 3 DoF for
the robot it was fitted to."""

DEFAULT_OBSERVER_BASIS_MULTI = "compliance:ky=2,kz=2,ex=0"
"""Default observer basis for two or more tendons: the fewest DoF (7) within 3 mm on
paper-3tendon (docs/bases.md)."""


def default_observer_basis(robot: Robot) -> str:
    """The default observer basis spec for ``robot`` (by its number of tendons)."""
    return DEFAULT_OBSERVER_BASIS_ONE if robot.n_tendons <= 1 else DEFAULT_OBSERVER_BASIS_MULTI


def _planar(robot: Robot) -> bool:
    """All tendon holes on the local z axis (y = 0): bending about y only."""
    from tendoscope.model.robot import Tendon

    for t in robot.tendons:
        if isinstance(t, DiskTendon):
            if any(abs(y) > 0 for y, _ in t.offsets) or abs(t.base_offset[0]) > 0:
                return False
        elif isinstance(t, Tendon):
            import numpy as np

            y = t.offset(np.linspace(*t.span(robot.rod.L), 9), robot.rod)[0]
            if np.any(np.abs(y) > 1e-12):
                return False
    return True


def reference_basis(robot: Robot, gravity=(0.0, 0.0, 0.0)) -> str:
    """The converged reference basis spec for ``robot`` (under ``gravity`` [m/s^2])."""
    planar = _planar(robot) and abs(gravity[1]) == 0
    disks = any(isinstance(t, DiskTendon) for t in robot.tendons)
    if disks:
        return REFERENCE_BASIS_PLANAR_DISKS if planar else REFERENCE_BASIS_DISKS
    return REFERENCE_BASIS_PLANAR_CONTINUOUS if planar else REFERENCE_BASIS_CONTINUOUS


POD_GRID_PER_SECTION = 41
"""Grid points per section of a fitted basis file (a single-section basis gets
``POD_GRID_SINGLE``)."""
POD_GRID_SINGLE = 401
POD_LEVELS = 15
"""Tension levels per loading ray in the POD snapshot envelope (from 0 to the maximum)."""
POD_RANDOM_RAYS = 6
"""Random loading directions added to the single-tendon and pairwise rays for robots with
more than one tendon (seeded, reproducible)."""
