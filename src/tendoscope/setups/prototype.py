"""The paper's experimental prototype (Section V) and our synthetic version of its
experiment: every constant of the rod, the disk-guided tendon, the gravity, the model bases
and the identification tests, in one place. Values the paper does not give are marked
"our choice"."""

from __future__ import annotations

from tendoscope.errors import InputError, check_finite
from tendoscope.model.robot import DiskTendon, Robot, Rod, Taper

PROTOTYPE_ROD = Rod(L=0.25, radius=Taper(0.0125, 0.003), E=2e6, nu=0.5, rho=1121.0, eta=3.3e3)
"""The experimental prototype's rod (paper Section V.B): identified E = 2 MPa,
rho = 1121 kg/m^3, eta = 3.3 kPa*s; geometry as in Section IV."""

PROTOTYPE_MU = 0.1
"""Identified tendon-disk friction coefficient of the prototype (paper Section V.B) [-]."""

PROTOTYPE_PRESLIDING = 0.5e-3
"""Pre-sliding length [m] of the hysteretic disk friction of the prototype bench of issue 18
(our choice, the issue's figure; the paper has no sliding-direction friction)."""


def prototype_robot(n_disks: int = 10, hole_clearance: float = 0.002, mu: float = PROTOTYPE_MU,
                    rod: Rod = PROTOTYPE_ROD, friction: str = "capstan",
                    presliding: float = 0.0) -> Robot:
    """The paper's experimental prototype (Section V): one externally disk-guided tendon on
    the +z side (actuator 1 of Table I, 90 deg), with capstan friction ``mu`` at the disks.

    **Our choice, not the paper's** (the paper gives no disk geometry): ``n_disks`` rigid,
    massless guide disks evenly spaced, at ``X_i = i L / n_disks`` (i = 1..n_disks, the last
    one at the tip is the tendon anchor), each with its hole ``hole_clearance`` [m] outside the
    body surface, ``d_i = (0, r(X_i) + hole_clearance)``; the base-plate hole is at
    ``(0, r(0) + hole_clearance)``. Defaults: 10 disks (25 mm apart), 2 mm clearance.
    ``friction``, ``presliding`` [m]: the tendon's friction law
    (:class:`~tendoscope.model.robot.DiskTendon`; e.g. ``"hysteretic"`` with
    :data:`PROTOTYPE_PRESLIDING`).
    """
    if int(n_disks) < 1:
        raise InputError("n_disks", n_disks, "an integer >= 1")
    check_finite("hole_clearance", hole_clearance, nonneg=True, unit="m")
    L = rod.L
    X = tuple(L * (i + 1) / int(n_disks) for i in range(int(n_disks)))
    offs = tuple((0.0, float(rod.r(x)) + hole_clearance) for x in X)
    base = (0.0, float(rod.r(0.0)) + hole_clearance)
    tendon = DiskTendon(X, offs, mu=mu, base_offset=base, name="tendon1", friction=friction,
                        presliding=presliding)
    return Robot(rod, (tendon,), name="prototype")



PROTOTYPE_GRAVITY: tuple[float, float, float] = (0.0, 0.0, -9.81)
"""Gravity [m/s^2] in the base frame of the prototype set-up (our choice): the rod is
clamped horizontally along +x with tendon 1 (+z) on top, so gravity acts along -z and
pulling the tendon lifts the tip against it."""

IDENTIFIED_ROBOT_NAME = "prototype-identified"
"""Name of the robot in the shipped ``prototype-identified.toml``."""

EXAMPLE_PLANTS = ("elastica", "gvs")
"""Plants of ``tendoscope example generate``: the independent PyElastica rod (default) or
tendoscope's own GVS model at :data:`PLANT_BASIS`."""

EXAMPLE_PULL_RANGE_N = {"elastica": (0.0, 7.0), "gvs": (0.2, 2.5)}
"""Tension range [N] of the example's random pulls per plant: the prototype's full pulling
range 0-7 N on the independent plant; 0.2-2.5 N on the GVS plant (in that model a 2.5 N pull
already bends the tip through about 170 deg)."""

EXAMPLE_PLANT_ELEMENTS = 40
"""Elements of the elastica plant that makes the shipped example: 40, within the 0.5 mm
convergence bound (docs/plant.md); 35 s take about 20 min of one core (4 min at 20)."""

PLANT_BASIS = "ky=5,ex=2"
"""Strain basis of the plant that generates the example (9 DoF)."""

PAPER_OBSERVER_BASIS = "ky=1,ex=0"
"""The paper's experimental observer basis (linear curvature + constant elongation, 3 DoF)."""

OBSERVER_BASIS = "ky=3,ex=0"
"""The observer basis used before issue 8 (cubic curvature + constant elongation, 5 DoF),
kept for reference; ``tendoscope estimate`` now defaults to
:func:`tendoscope.setups.bases.default_observer_basis` (docs/bases.md)."""

IDENTIFY_BASIS = "ky=5,ex=1"
"""Default model basis of the static identification fits (E, rho, mu; 7 DoF). Statics are
cheap (milliseconds per equilibrium) and the tension tests bend the thin tip strongly: with
``ky=3,ex=0`` the fitted mu on the example is 50 % too high, with ``ky=4,ex=1`` 20 %, with
this basis 2 %."""

IDENTIFY_DYNAMIC_BASIS = "ky=3,ex=0"
"""Default model basis of the free-response (eta) fit (5 DoF: every evaluation is a
simulation; the released 10 g weight bends the rod moderately)."""

MARKER_FRACTIONS = (0.5, 0.75, 1.0)
"""Markers at these fractions of L (the last one is the tip), paper Section V.B."""

WEIGHT_MASSES_KG = (0.0, 0.005, 0.010, 0.020, 0.030)
TENSION_TESTS_N = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5)
RELEASE_MASS_KG = 0.010
FREE_RESPONSE_S = 3.0
