"""The paper's simulation set-up (Feliu-Talegon et al., Section IV and Table I): every
constant of the rod, the tendons, the observer weights and the studied scenarios, in one place.

The choices the paper leaves open are marked "our choice" and used by
:mod:`tendoscope.studies.paper`.
"""

from __future__ import annotations

from tendoscope.model.robot import RadialRouting, Robot, Rod, Taper, Tendon

PAPER_ROD = Rod(L=0.25, radius=Taper(0.0125, 0.003), E=2e6, nu=0.5, rho=1121.0, eta=5e3)
"""The rod of the paper's simulations (Section IV)."""

TABLE_I_ANGLES_DEG = (90.0, 210.0, 330.0)
"""Table I of the paper: tendon k at ``r(X) [0, cos a_k, sin a_k]``."""


def paper_robot(n: int) -> Robot:
    """The paper's rod with the first ``n`` tendons of Table I (``paper-1tendon``, ``paper-3tendon``)."""
    tendons = tuple(Tendon(RadialRouting(a, 1.0), name=f"tendon{k + 1}")
                    for k, a in enumerate(TABLE_I_ANGLES_DEG[:n]))
    return Robot(PAPER_ROD, tendons, name=f"paper-{n}tendon")



PAPER_LAW = "linear"
"""The paper's constitutive law (fixed section stiffness). The presets follow the library
default (:data:`tendoscope.model.robot.DEFAULT_LAW`); the speed benchmarks use this law so
that their figures compare with the paper's and with earlier versions."""


# --------------------------------------------------------------------------- observer (Section III)

PAPER_Q = 10.0
"""SDRE observer process weight ``Q = 10 I`` (paper Section IV)."""
PAPER_R = 0.1
"""SDRE observer measurement weight ``R = 0.1 I`` (paper Section IV)."""
PAPER_ALPHA = 1.0
"""Prescribed convergence rate ``alpha`` of eq. 21 [1/s] (paper Section IV)."""

# --------------------------------------------------------------------------- studies (Figs. 2-3, Table II)

GRAVITY = (0.0, 0.0, -9.81)
SAMPLE_RATE_HZ = 100.0
AMPLITUDE_N = 7.0
OMEGA = 5.0
CONVERGED_TIP_ERROR_M = 1e-3
PLANT_RTOL, PLANT_ATOL = 1e-7, 1e-9
FIG3_Q0_HAT = 0.8
FIG3_DISTURBANCE = (0.0, 0.1, 0.0)   # N, spatial frame, at the tip
FIG3_DISTURBANCE_WINDOW = (2.0, 2.25)
FIG3_POINT_FORCE = (0.0, 0.0, -1.5)  # N at mid-length (case 2)
ONE_TENDON_BASES = ("ky=0", "ky=1", "ky=1,ex=0", "ky=2,ex=0")
TABLE2_PLANT = "ky=4,ex=4"
FIG3_BASIS = "ky=2,kz=2,ex=0"
PAPER_TABLE2 = [  # ndof, time_s, t_r, mean tip error cm (MATLAB ode45, 100 Hz)
    (1, 1.02, 0.26, 5.16), (2, 3.65, 0.91, 1.89), (3, 17.30, 4.33, 1.58), (4, 21.21, 5.30, 1.07)]

# --------------------------------------------------------------------------- observability (Section IV)

PAPER_OBSERVED = ((1, 1), (1, 2), (1, 3), (1, 4), (3, 7))
"""``(tendons, DoF)`` observers the paper runs successfully (Fig. 2 and Fig. 3)."""
PAPER_MAX_DOF_ONE_TENDON = 4
"""Section IV: with one tendon, bases above 4 DoF fail (eq. 18 has no solution, (21) fails)."""
