"""Strain-basis choices (issue 8): the converged reference bases used as "truth" for the
basis study and the POD snapshots, and the default observer bases chosen by the study in
``docs/bases.md`` (``benchmarks/bench_bases.py``)."""

from __future__ import annotations

from tendoscope.model.robot import Robot
from tendoscope.model.tendon_kinds import kind_of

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

DEFAULT_OBSERVER_BASIS_ONE = "pod:dof=3"
"""Default observer basis for one tendon (``tendoscope estimate`` without ``--basis``): 3
energy-weighted POD modes fitted at start-up to the given robot's own statics over 0-7 N
(:func:`tendoscope.simulation.basis_fit.resolve_basis`, under 1 s), the fewest DoF within
3 mm of the converged reference at 0-7 N with gravity on the prototype (docs/bases.md);
1.5 mm mean tip error on the plant recording. The previous default, the spec basis
``compliance:ky=5,ex=1`` (8 DoF), is 3.7 mm off statically and gives 2.2 mm on the recording
under the same law. The strict rule would give 2 modes (2.2 mm); docs/bases.md says why 3."""

DEFAULT_OBSERVER_BASIS_MULTI = "pod:dof=6"
"""Default observer basis for two or more tendons: 6 run-time POD modes, chosen by the worst
static tip error over the whole loading envelope (issue 19; every tendon subset and ratio,
0-7 N, gravity; ``benchmarks/bench_basis_envelope.py``, docs/bases.md): 0.51 mm on
paper-3tendon and 0.27 mm on crl-tdcr (four tendons), the fewest DoF within 3 mm on both
(``pod:dof=5``: 3.85 mm, ``pod:dof=4``: 7.2 mm on paper-3tendon; the previous default
``pod:dof=4`` had been chosen on one loading direction). ``compliance:ky=2,kz=2,ex=0``
(7 DoF, 1.48 / 0.37 mm) costs more per update."""


def default_observer_basis(robot: Robot) -> str:
    """The default observer basis spec for ``robot`` (by its number of tendons)."""
    return DEFAULT_OBSERVER_BASIS_ONE if robot.n_tendons <= 1 else DEFAULT_OBSERVER_BASIS_MULTI


def _planar(robot: Robot) -> bool:
    """All tendon holes on the local z axis (y = 0): bending about y only."""
    import numpy as np

    rod = robot.rod
    for t in robot.tendons:
        g = kind_of(t).guides(t, np.linspace(0.0, rod.L, 9), rod)
        if np.any(np.abs(g.offsets[:, 0]) > 1e-12) or (g.base is not None and abs(g.base[0]) > 1e-12):
            return False
    return True


def _kind(robot: Robot, gravity) -> tuple[bool, bool]:
    """``(planar, disks)``: bending about y only (tendons and gravity in the x-z plane), and
    whether any tendon is disk-guided."""
    return (_planar(robot) and abs(gravity[1]) == 0,
            any(kind_of(t).guides(t, (robot.rod.L,), robot.rod).chords for t in robot.tendons))


def reference_basis(robot: Robot, gravity=(0.0, 0.0, 0.0)) -> str:
    """The converged reference basis spec for ``robot`` (under ``gravity`` [m/s^2])."""
    planar, disks = _kind(robot, gravity)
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
"""Random loading directions added to the subset and pair rays for robots with more than one
tendon (seeded, reproducible)."""
POD_SAMPLINGS = ("envelope", "rays")
"""Loading-direction sets of a POD fit (:func:`tendoscope.simulation.basis_fit.loading_rays`):
``envelope`` every tendon subset and pair ratio (issue 19), ``rays`` each tendon and pair
(before)."""
POD_SAMPLING = "envelope"
"""The loading directions of every POD fit (stored and run-time)."""
POD_ALL_SUBSETS_MAX = 4
"""Most tendons for which a POD fit pulls every subset (2^n - 1 directions: 15 for four
tendons); more tendons get the subsets of 1, 2, n-1 and n tendons."""


# --------------------------------------------------------------------------- run-time POD

# Basis specs ``pod:dof=N[,T=TMAX]`` (tendoscope.model.basis.POD_SPEC_PREFIX) are fitted at run
# time (tendoscope.simulation.basis_fit.resolve_basis) over the robot's own statics, with the
# cheaper reference below, so the default observer basis follows whichever robot is given (a
# basis file from `tendoscope basis fit` is the careful, stored variant).
POD_RUNTIME_MAX_TENSION = 7.0
"""Default top of the tension envelope [N] of a run-time POD basis (``T=`` in the spec): the
pulling range of the prototype and of the paper's experiments (0-7 N). Statics beyond it are
extrapolated by the modes; give ``T=`` for robots pulled harder."""

POD_RUNTIME_LEVELS = 6
"""Tension levels per loading ray of a run-time POD fit of a one-tendon robot (15 for
``tendoscope basis fit``): the modes of 6 and 15 levels give the same observer error on the
plant recording to 0.1 mm."""

POD_RUNTIME_LEVELS_MULTI = 4
"""Tension levels per loading ray (0, 1/3, 2/3 and 1 of the top) of a run-time POD fit of a
robot with several tendons, whose envelope has many rays (19 for three tendons, 33 for four):
on paper-3tendon the 6-mode worst case over the envelope is 0.50 mm with 4 levels and 0.51 mm
with 6, and 4 levels keep the statics solves of the fit at about the count of the earlier
fewer-ray sampling (58 instead of 72 for three tendons, 100 instead of 96 for four)."""


def pod_runtime_levels(robot: Robot) -> int:
    """Tension levels per ray of a run-time POD fit for ``robot`` (by its tendon count)."""
    return POD_RUNTIME_LEVELS if robot.n_tendons <= 1 else POD_RUNTIME_LEVELS_MULTI

POD_RUNTIME_REFERENCE_PLANAR_DISKS = "sections=disks:ky=3,ex=1"
POD_RUNTIME_REFERENCE_DISKS = "sections=disks:ky=3,kz=3,ex=1"
POD_RUNTIME_REFERENCE_PLANAR_CONTINUOUS = "compliance:ky=5,ex=2"
POD_RUNTIME_REFERENCE_CONTINUOUS = "compliance:ky=5,kz=5,ex=2"
"""Snapshot models of a run-time POD fit: shear-rigid and of lower degree than
:func:`reference_basis` (a smaller Newton system per step). Disk-guided robots get one polynomial per disk interval while that has at
most :data:`POD_RUNTIME_MAX_REFERENCE_DOF` DoF, else the compliance-weighted polynomials.
Measured on the plant recordings (docs/bases.md): prototype, 3 modes, 1.5 mm mean tip error
from the per-disk reference and 2.2 mm from ``compliance:ky=5,ex=2``; paper-3tendon with 20
disks, 4 modes from ``compliance:ky=5,kz=5,ex=2``: 4.4 mm. Fit times (numba warm, exact
statics Jacobians, issue 19; ``benchmarks/bench_model_speed.py``): about 0.1 s for the
prototype, 0.2 s for paper-3tendon (5 s and 10 s with the earlier difference Jacobians)."""

POD_RUNTIME_GAUSS_PER_SECTION = 4
"""Gauss points per disk interval of a run-time POD basis fitted from a per-disk snapshot
model: its modes are cubic in bending per interval, and 4 points give the same observer
error on the plant recording as 12 (1.50 mm) at half the update cost. A single-section
(compliance-weighted) fit keeps the fitted-basis default of 12."""

POD_RUNTIME_MAX_REFERENCE_DOF = 60
"""Largest per-disk snapshot model of a run-time POD fit [DoF] (60: the prototype's 10 disk
intervals, planar)."""


def pod_runtime_reference(robot: Robot, gravity=(0.0, 0.0, 0.0)) -> str:
    """The snapshot model spec of a run-time POD fit for ``robot`` under ``gravity``."""
    from tendoscope.model.basis import StrainBasis

    planar, disks = _kind(robot, gravity)
    if disks:
        spec = POD_RUNTIME_REFERENCE_PLANAR_DISKS if planar else POD_RUNTIME_REFERENCE_DISKS
        if StrainBasis.parse(spec).bind(robot).ndof <= POD_RUNTIME_MAX_REFERENCE_DOF:
            return spec
    return POD_RUNTIME_REFERENCE_PLANAR_CONTINUOUS if planar else POD_RUNTIME_REFERENCE_CONTINUOUS
