"""Default noises and bench facts of the sensors beyond the tendon readings (``setups.sensors``).

Used by :mod:`tendoscope.estimation.sensors` (``--sensors tendons,base-wrench,imu``). Each
value is a choice where the sources are silent; the reasons are given with each.
"""

from __future__ import annotations

SENSOR_NAMES = ("tendons", "base-wrench", "imu")
"""The sensors an observer can read: the tendon length changes ``y1..yn`` [m], the base
force/torque sensor ``Fb_*`` [N], ``Mb_*`` [N m] and a tip IMU ``imu_g*`` [-], ``imu_w*``
[rad/s]."""

BASE_FORCE_STD_N = 0.05
"""[N] noise of a base force reading as the observer weights it: well above a six-axis
sensor's resolution (a few mN) because the model's own mismatch (unmodelled spacer-disk
masses, tendon routing) dominates; about 5 % of the CRL robot's weight."""

BASE_MOMENT_STD_NM = 0.003
"""[N m] noise of a base moment reading: the force figure times a tenth of a 0.5 m rod
(the moment arm of a lateral force error at mid-length)."""

BASE_WRENCH_INERTIA = False
"""Whether the observers' base-wrench prediction includes the inertial terms (the forward
dynamics at the estimate). Off by default: on the CRL runs, with the model's mismatch, the
forward dynamics at the estimate carry the model's force imbalance (residual of the axial
force 16 N RMS with, 0.25 N without, on ``plane_x_angle_150_speed_1``), while the motions
are slow enough that the true inertial terms are small. With the exact compiled ``H``
(0.2 ms) the inertial variant runs at 100 Hz but is still worse on a GVS plant recording
(EKF 0.21 -> 1.50 mm mean tip error) and better only on fast motions whose inertial wrench
stands above the noise (SDRE 6.1 -> 4.8 mm at 6 Hz; docs/fusion.md,
``benchmarks/fusion_inertia.py``)."""

BIAS_SAMPLES = 20
"""Readings averaged for the base sensor's offset at rest (0.2 s at 100 Hz; the robot is
assumed at rest, near the initial estimate, over them)."""

BASE_WRENCH_SIGN = 1
"""+1: the readings are the wrench the rod exerts on the base (the default of the
recording format); -1: the wrench the mount exerts on the rod. A recording overrides it
with ``# base_wrench_sign: -1``."""

TENSION_FEEDTHROUGH = 0.0
"""Fraction of each tendon's pull that reaches the base sensor (0: actuators carried by the
sensed base, tension internal; 1: actuators beyond the sensor, tendons leaving straight back
through the plate). A recording overrides it with ``# tension_feedthrough: PHI``."""

IMU_GRAVITY_STD = 0.01
"""[-] noise of each component of the IMU's gravity direction in the tip frame (unit
vector): 0.6 deg, a MEMS attitude filter at rest."""

IMU_RATE_STD_RAD_S = 0.02
"""[rad/s] noise of each gyroscope axis (MEMS gyro noise density ~0.01 deg/s/sqrt(Hz) at
100 Hz bandwidth is ~0.002 rad/s; ten times that for bias drift and mounting)."""

IMU_COLUMNS = ("imu_gx", "imu_gy", "imu_gz", "imu_wx", "imu_wy", "imu_wz")
"""The recording columns of a tip IMU (the same names as
:data:`tendoscope.model.measurement_imu.IMU_COLUMNS`, checked by the tests)."""
