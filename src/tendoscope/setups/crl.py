"""Constants of the CRL tendon-driven continuum robot (Continuum Robotics Laboratory,
University of Toronto; public dataset github.com/aGotelli/dataset_CR_dynamics, no licence:
evaluation only). Figures from the dataset's paper draft, acquisition code and README, in
one place; :mod:`tendoscope.experiment.crl` (the importer) and the bench-fact script use them.

Frames: tendoscope's base frame has its origin at the clamped base centre (disk 0) and the
rest axis +x; the robot hangs tip-down, so gravity is ``+9.81`` along +x. Tendon ``k``'s hole
lies at azimuth :data:`CRL_HOLE_ANGLES_DEG` ``[k-1]`` in the cross-section (y, z) plane,
measured from +y toward +z (the robot-file convention).
"""

from __future__ import annotations

CRL_SPOOL_RADIUS = 0.02
"""[m] motor spool radius: tendon displacement = radius x spool angle."""

CRL_MOTOR_SIGNS: tuple[int, ...] = (+1, -1, +1, -1)
"""[-] ``s_k``: ``y_k = s_k CRL_SPOOL_RADIUS (theta_k - theta_k(0))`` is negative when tendon
``k`` is reeled in (motors 1 and 3 reel in with a negative angle, 2 and 4 with a positive one)."""

CRL_N_TENDONS = 4

CRL_LENGTH = 0.48
"""[m] backbone length (nitinol rod, radius :data:`CRL_ROD_RADIUS`)."""

CRL_ROD_RADIUS = 0.002
"""[m] backbone radius."""

CRL_HOLE_RADIUS = 0.0375
"""[m] distance of the tendon holes from the centre line (spacer disks)."""

CRL_DISK_X: tuple[float, ...] = tuple(0.06 * i for i in range(1, 9))
"""[m] arc lengths of the 8 spacer disks (one every 6 cm; the base plate at 0)."""

CRL_TRACKED_X: tuple[float, ...] = (0.0, 0.1189, 0.2388, 0.3577, 0.48)
"""[m] arc lengths of the 5 motion-capture-tracked disks (disk 0 is the base, the last the tip)."""

CRL_HOLE_ANGLES_DEG: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
"""[deg] hole azimuth of tendons 1..4 in tendoscope's base frame (from +y toward +z). The
pairs 1 & 3 and 2 & 4 are antagonistic; the order (counter-clockwise about +x, the rest
axis pointing to the tip) is the one the development runs show (pulling tendon 2 moves the
tip +90 deg from where pulling tendon 1 does)."""

CRL_GRAVITY: tuple[float, float, float] = (9.81, 0.0, 0.0)
"""[m/s^2] gravity in the base frame: the robot hangs tip-down along +x."""

CRL_MASS = 0.102
"""[kg] whole robot (backbone plus spacer disks), from the dataset's paper."""

CRL_AUTHORS_EI = 0.092
"""[N m^2] bending stiffness the dataset authors fitted from their static holds (for comparison only)."""

CRL_TENSION_RINGING = 0.2
"""[N] the processed tensions read negative; a positive reading up to this is filter ringing
near slack (clipped to T = 0 and counted); anything larger is refused as a sign error."""

CRL_REST_Y = 0.002
"""[m] samples with every tendon within this of its start-up length are 'at rest' (they set
the rest axis)."""

CRL_PULL_FRACTION = 0.5
"""[-] a sample shows where tendon k pulls when k is the most reeled-in tendon and reeled in
by at least this fraction of its largest reel-in in the run."""

CRL_AZIMUTH_TOLERANCE_DEG = 30.0
"""[deg] largest disagreement between a tendon's measured pulling azimuth and its hole angle."""

CRL_MAX_LAG = 0.3
"""[s] largest mocap/actuator time offset the cross-correlation searches."""

CRL_MIN_PULL = 0.005
"""[m] a tendon reeled in by less than this in a run does not set an azimuth."""

CRL_ROD_DENSITY = 6450.0
"""[kg/m^3] density of the nitinol backbone (literature value; the dataset gives none): with
:data:`CRL_ROD_RADIUS` the rod weighs 38.9 g of the robot's :data:`CRL_MASS`."""

CRL_ROD_NU = 0.33
"""[-] Poisson ratio of nitinol (literature; bending and hanging data cannot give it)."""

CRL_DISK_RADIUS = 0.045
"""[m] outer radius of the spacer disks (assumed: the dataset gives none; the holes at
:data:`CRL_HOLE_RADIUS` need a rim). It sets the disks' rotary inertia as thin disks, less
than 1 % of the first mode's inertia, and the hole check."""

CRL_BASE_WRENCH_SIGN = -1
"""The CRL base sensor reports the wrench the mount exerts on the rod: at rest its axial
force reads -1.46 N along +x (gravity +x) in the derived base frame, the opposite of the
weight the rod puts on the base (:mod:`tendoscope.model.measurement_wrench`)."""

CRL_SENSOR_ROTATION = ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0))
"""The CRL base sensor's axes in the base frame, ``w_base = R w_sensor`` (rows: base x, y, z):
the sensor's z along the rest axis pointing to the base (base -x), its x toward tendon 2 (+y),
its y toward -z. The sensor is fixed to the base plate, so this is one bench constant, not
the per-run frame derived from the motion capture: that one carries the processing's 180 deg
turn of ``circle_angle_150_speed_1`` (the motion capture's, not the sensor's). Checked on the
data: the raw axial force falls by 0.49 N per newton of tension along the sensor's z in all
three development runs, and the derived frames of the two plane runs are this permutation
within 2 deg (``tests/test_crl.py``)."""

CRL_TENSION_FEEDTHROUGH = (
    (-0.492, -0.4762, -0.486, -0.4784),
    (-0.0076, -0.0042, 0.0006, -0.0023),
    (0.0087, 0.009, 0.0049, 0.0057),
    (0.0002, -0.0001, -0.0001, 0.0),
    (0.0003, -0.0052, 0.0, 0.0063),
    (0.0262, -0.0002, -0.026, 0.0002))
"""[N/N, N m/N] the base wrench (rod-on-base sign, base frame; rows F_x, F_y, F_z, M_x,
M_y, M_z) per newton of tension of each tendon (columns 1-4) that reaches the CRL base
sensor besides the robot's own reaction: ``benchmarks/crl_wrench_calibration.py`` (least
squares on the development plane runs against the quasi-static base wrench of the rod and
its spacer disks at the tendons-only EKF shape of the robot ``crl-tdcr`` with its default
basis; runs converted without a mocap delay, the wrench on the sensor's fixed axes). About
half of each pull reaches the axial force (0.48-0.49; the robot's own axial reaction is its
weight whatever the shape), and each pair's pull also gives 0.005-0.006 N m/N (y pair,
about y) and 0.026 N m/N (x pair, about z): the actuators sit partly beyond the sensor, and
not symmetrically. Refitted when the disks joined the balance (issue 21): the fit without
them had 0.0061 / -0.0056 (about y) and 0.0148 / -0.0145 (about z), which absorbed part of
the disks' weight moment; the bending residual rose (plane runs 0.0045 / 0.0037 ->
0.0080 / 0.0091 N m, docs/fusion.md)."""

CRL_BASE_WRENCH_STD = (0.35, 0.05, 0.05, 0.006, 0.010, 0.010)
"""[N, N, N, N m, N m, N m] the noise of the CRL base readings against the model, per
component (F_x axial, F_y, F_z, M_x torsion, M_y, M_z; written by ``convert crl`` as
``# base_wrench_std:``): the RMS residual of the calibrated wrench at the tendons-only EKF
shape (``benchmarks/crl_wrench_calibration.py``: axial 0.27-0.42 N and torsion 0.001-0.008
N m on the plane runs; bending pooled over the three development runs, M_y 0.0098, M_z
0.0102 N m), not below the sensor defaults of :mod:`tendoscope.setups.sensors` (0.05 N).
Model error, not sensor noise, sets it: with the defaults (0.05 N, 0.003 N m) the filters
trust the axial force 50 times too much. The bending rows were 0.004 N m (plane runs only)
while the balance left out the spacer disks; with them (issue 21) the residual rose to
0.008-0.009 N m on the plane runs and 0.014-0.016 N m on the circle, and 0.010 is their
pooled RMS (docs/fusion.md). Only those two rows see the shape in the quasi-static balance;
the observers weight them against :data:`CRL_TENDON_STD`."""

CRL_TENDON_STD = 2.5e-3
"""[m] the noise of the CRL tendon readings against the model (written by ``convert crl`` as
``# tendon_std:``): the RMS residual of the compliance-corrected motor readings against the
tendon paths of the motion-capture shape (the ``crl-tdcr`` observer basis ``pod:dof=5``
fitted by least squares to the three tracked disks and the tip, every 10th motion-capture
sample) over the four tendons and the three development runs (per run 2.4 / 1.7 / 3.0 mm;
``benchmarks/crl_fusion_study.py --truth``). The encoders resolve far finer (14 bits on a
20 mm spool); model error sets it: friction hysteresis, the per-run offsets of the start-up
pose and the play between motor and path (docs/real-robot.md). It is the reference against
which the observers weight the other sensors: :data:`CRL_BASE_WRENCH_STD` is the same kind
of residual, so both sensors are trusted by their error against the same model
(docs/fusion.md)."""

CRL_PROCESSING_ORDER = 4
"""[-] order of the Butterworth low-pass the dataset's processing (``process_data.m``,
``butter_filtfilt``) applies forward and backward (``filtfilt``: zero phase) to every stream."""

CRL_WRENCH_BAND_RANGE = (0.2, 20.0)
"""[Hz] the range searched for the effective cut-off of the processed base wrench
(:func:`tendoscope.experiment.crl_wrench.wrench_band`). The processing designs its filter for
the sampling rate ``1 / median(diff(t))`` of the time stamps; the force/torque sensor's
stamps come in bursts (median spacing 0.15-0.29 ms, mean rate 200 Hz in the development
runs' raw files), so its nominal 20 Hz cut-off becomes 0.6-1.2 Hz in time, a different one
per run (docs/fusion.md, "The processed wrench's bandwidth")."""
