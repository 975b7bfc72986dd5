"""The observer's defaults, set here once and referenced everywhere else: the CLI
(``tendoscope estimate``, ``live``, ``view``), sweeps (:mod:`tendoscope.sweep.spec`),
:class:`tendoscope.estimation.setup.ObserverSettings` and the SDRE observer's own signature.

- the estimator (``--estimator``): :data:`DEFAULT_ESTIMATOR`;
- the SDRE observer's weights and decay shift: the paper's (:mod:`tendoscope.setups.paper`,
  Section IV), :data:`SDRE_Q`, :data:`SDRE_R`, :data:`SDRE_ALPHA`, and
  :data:`SDRE_SUBSTEPS`;
- the initial estimate :data:`DEFAULT_X0` (the straight rod at rest, as in the paper);
- the sensors the observer reads (:data:`SENSORS`, :data:`DEFAULT_SENSORS`): today the
  tendon length readings;
- the observer's strain basis by tendon count: :func:`default_observer_basis`
  (:mod:`tendoscope.setups.bases`, chosen in ``docs/bases.md``);
- the gravity an observer assumes when neither the user nor the recording says
  (:data:`DEFAULT_GRAVITY`, the prototype set-up's);
- per-robot settings of shipped robots identified on real data, where the paper's differ
  from what that robot's data support (:data:`ROBOT_OBSERVER_DEFAULTS`).

The Kalman filters' noise defaults are physical and belong to the filters
(:mod:`tendoscope.estimation.filtering`); the load noise defaults to
:mod:`tendoscope.estimation.load`.
"""

from __future__ import annotations

from tendoscope.setups.bases import (
    DEFAULT_OBSERVER_BASIS_MULTI,
    DEFAULT_OBSERVER_BASIS_ONE,
    default_observer_basis,
)
from tendoscope.setups.paper import PAPER_ALPHA, PAPER_Q, PAPER_R
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY
from tendoscope.setups.sensors import SENSOR_NAMES

__all__ = ["DEFAULT_ESTIMATOR", "SDRE_Q", "SDRE_R", "SDRE_ALPHA", "SDRE_LOAD_ALPHA", "SDRE_LOAD_WEAK_DECAY", "SDRE_SUBSTEPS", "DEFAULT_X0",
           "SENSORS", "DEFAULT_SENSORS", "DEFAULT_GRAVITY", "DEFAULT_OBSERVER_BASIS_ONE",
           "DEFAULT_OBSERVER_BASIS_MULTI", "default_observer_basis", "ROBOT_OBSERVER_DEFAULTS",
           "robot_observer_defaults", "observer_basis"]

DEFAULT_ESTIMATOR = "sdre"
"""The estimator of :mod:`tendoscope.estimation.registry` used unless one is named: the
paper's SDRE observer."""

SDRE_Q = PAPER_Q
"""SDRE process weight (``Q = 10 I``, the paper's)."""

SDRE_R = PAPER_R
"""SDRE measurement weight (``R = 0.1 I``, the paper's) [m^2 per tendon reading]."""

SDRE_ALPHA = PAPER_ALPHA
"""SDRE decay-rate shift ``alpha`` [1/s] (the paper's 1)."""

SDRE_LOAD_ALPHA = 10.0
"""[1/s] the SDRE's decay shift along the well-observed directions of an estimated load
(``--load``), in place of :data:`SDRE_ALPHA`, where the readings outnumber the estimated
load components (so that a load is not the only explanation of every reading: three
tendons, a tip force of two observable components; with one tendon and one component the
load gets no shift at all and a smaller weight,
:data:`~tendoscope.estimation.load.SDRE_LOAD_NOISE_FEW_READINGS`). A load state has no dynamics of its own: the shift is the only thing
that sets how fast the estimate takes up a load step, and at the paper's 1/s the load's
closed-loop rate is about 3/s, so the shape lags a load step by about a second (the
structure itself settles at its first mode's decay, 2.4/s on paper-3tendon, and oscillates
at 25 rad/s). 10/s is four times that settling rate and below the first mode's frequency, so
the load is not the bottleneck and does not chase the structure's own oscillation. Measured
(docs/estimators.md): mean tip error on the PyElastica load-step run 9.9 -> 5.1 mm, on the
unloaded disk-guided circle run with ``--load tip`` 6.6 -> 5.4 mm; with one tendon a faster
shift makes it worse (shipped example 3.3 mm at 1/s, 4.4 mm at 5/s, 6.8 mm at 20/s; 2.3 mm
with no shift and that weight, as without ``--load``), hence the rule
(``SDREObserver.load_alpha``)."""

SDRE_LOAD_WEAK_DECAY = 1.0
"""[1/s] extra decay of the SDRE's estimated load along the directions the readings see only
weakly at the current estimate (``LoadAugmentation.weak_projector``: static gain below
about ``LOAD_SHIFT_GAIN`` x ``weak_gain``, 20 % of the rest gain), on top of the load model's
own ``1 / tau`` (issue 19 item 5, ``SDREObserver._load_decay``). There a tendon-length error
of 1 mm takes a large load to explain and moves the tip 5-10 mm (the shipped example's bent
states: the one-tendon ``Fz`` gain falls from 56 mm/N at rest to 1-20 mm/N and changes sign),
whereas the SDRE without a load does not follow a constant tendon-length error at all (its
static response to one is zero). With only ``1 / tau`` = 0.03-0.1/s there, the load integrated
the model's own persistent tendon-length error (about -2 mm on the default basis, -4.5 mm on
``ky=3,ex=0``, whose model cannot shorten) into a phantom load of up to 0.1 N: 8.09 -> 11.44 mm
with ``--load tip`` on ``ky=3,ex=0``, 3.48 -> 6.1 mm on ``ky=4,ex=4``. At 1/s the load there
follows the readings for about a second only: 8.26 / 3.61 mm, the default basis 2.38 mm (2.32
without), while a load seen well is still taken up (docs/estimators.md, "SDRE load estimation
on other bases"). 1/s is the paper's decay shift ``alpha``, the rate the SDRE asks of every
state. 3/s slows the one-tendon load step (13.9 -> 14.1 mm); a decay of 0.2/s in every
direction instead of weak ones helps the unloaded runs as much but slows it more (14.2 mm).
It also keeps the weak directions stable modes of the Riccati design where part of the
three-tendon load shift ``SDRE_LOAD_ALPHA`` reaches them (``SDREObserver._design``)."""

SDRE_SUBSTEPS = 1
"""Frozen-coefficient parts per sample interval of the SDRE observer."""

DEFAULT_X0 = "straight"
"""Initial estimate: the straight rod at rest (as in the paper); ``"statics"`` is the
model's equilibrium under the first force sample."""

SENSORS = SENSOR_NAMES
"""The sensors an observer can read (:data:`tendoscope.setups.sensors.SENSOR_NAMES`):
``"tendons"`` (the tendon length changes ``y_a`` [m]), ``"base-wrench"`` and ``"imu"``
(docs/fusion.md)."""

DEFAULT_SENSORS = ("tendons",)
"""The sensors an observer reads unless told otherwise."""

DEFAULT_GRAVITY = PROTOTYPE_GRAVITY
"""[m/s^2] gravity in the base frame when neither the user nor the recording gives it."""

ROBOT_OBSERVER_DEFAULTS: dict[str, dict[str, object]] = {
    "crl-tdcr": {"alpha": 10.0,
                 "basis": {"sdre": "pod:dof=5", "ekf": "pod:dof=4", "ukf": "pod:dof=4"}},
}
"""Observer settings a robot (by its ``[robot] name``) uses where the user gives none: the
SDRE's ``Q``, ``R``, ``alpha`` instead of :data:`SDRE_Q`, :data:`SDRE_R`, :data:`SDRE_ALPHA`,
and the observer ``basis`` per estimator name instead of the one by tendon count
(:func:`observer_basis`). ``crl-tdcr``: ``pod:dof=5`` for the SDRE (9.5 mm average
over the development runs against 10.1 mm for ``pod:dof=4``, ``pod:dof=6`` the same as 5;
CPU-time real-time ratio 0.025-0.040 against 0.022-0.039); ``pod:dof=4`` for the EKF and
UKF (11.6 mm against 13.0 mm with ``pod:dof=5`` on the same runs, and cheaper per update
than the ``pod:dof=6`` chosen for other multi-tendon robots by the worst static error over
the loading envelope, whose 0.27 mm against 7.7 mm static gain does not show on the real
runs; still so with the tendons' noise against the model that ``convert crl`` declares,
``# tendon_std:`` 2.5 mm: EKF 10.29 mm with ``pod:dof=4`` against 10.86 mm, docs/fusion.md);
the decay shift
``alpha = 10`` 1/s (the paper's 1 lets the estimate follow the tension-driven model, which
lags behind nothing but leads the real robot through its friction hysteresis; on the CRL
development runs the mean tip error is 11.5 / 11.3 / 11.8 mm over the three runs for
alpha = 7 / 10 / 15 against 20.8 mm for alpha = 1, and R between 1e-3 and 0.1 changes it by
under 0.1 mm at alpha = 10: docs/real-robot.md)."""


def robot_observer_defaults(robot) -> dict[str, object]:
    """The :data:`ROBOT_OBSERVER_DEFAULTS` of ``robot`` (a copy; empty for other robots)."""
    return dict(ROBOT_OBSERVER_DEFAULTS.get(getattr(robot, "name", None), {}))


def observer_basis(robot, estimator: str | None = None) -> str:
    """The observer basis spec for ``robot`` and ``estimator`` (default
    :data:`DEFAULT_ESTIMATOR`) when none is given: the robot's own for that estimator
    (:data:`ROBOT_OBSERVER_DEFAULTS` ``"basis"``), else :func:`default_observer_basis` (by
    tendon count)."""
    own = robot_observer_defaults(robot).get("basis", {}).get(estimator or DEFAULT_ESTIMATOR)
    return str(own) if own is not None else default_observer_basis(robot)
