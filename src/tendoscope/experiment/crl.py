"""Import of the CRL tendon-driven continuum robot dataset (``tendoscope convert crl``).

The dataset (Continuum Robotics Laboratory, University of Toronto; public repository
github.com/aGotelli/dataset_CR_dynamics, **no licence**: evaluation only) has one folder per
run; its ``processed/`` folder holds four CSV files on one 100 Hz grid (no header):

==========================  ===============================================================
file                        columns
==========================  ===============================================================
``angles.csv``              ``t, th1..th4``: motor angles [rad]
``cable_tensions.csv``      ``t, F1..F4``: tendon tensions [N], read **negative**
``vicon_frames.csv``        5 disks x ``[t, x, y, z, eulX, eulY, eulZ]`` [s, m, rad]: motion
                            capture of the disks at :data:`~tendoscope.setups.crl.CRL_TRACKED_X`
``base_wrench.csv``         ``t, Fx, Fy, Fz, Tx, Ty, Tz`` [N, N m] at the base
==========================  ===============================================================

Conventions of the recording written (see :func:`to_recording`):

- ``y_k = s_k r (theta_k - theta_k(0))`` [m] with the spool radius ``r`` =
  :data:`~tendoscope.setups.crl.CRL_SPOOL_RADIUS` and the motor signs ``s`` =
  :data:`~tendoscope.setups.crl.CRL_MOTOR_SIGNS`: negative when reeled in, zero at start-up.
  It is measured at the motor, so it includes tendon stretch.
- ``T_k = -F_k`` [N] >= 0; a positive ``F_k`` up to
  :data:`~tendoscope.setups.crl.CRL_TENSION_RINGING` (filter ringing near slack) becomes
  ``T_k = 0`` and is counted; a larger one is an error.
- The base frame is derived from the data, not from the processed rotation (wrong in some
  runs): origin at disk 0 (its mean position), +x along the rest axis (base to tip over the
  samples where every ``|y_k| <= CRL_REST_Y``), and the rotation about +x that puts the
  lateral tip direction of each pulled tendon at its hole angle (least squares over the
  pulled tendons; each must agree within ``CRL_AZIMUTH_TOLERANCE_DEG``). Gravity
  ``+9.81`` m/s^2 along +x (``# gravity:``).
- Disks 1..3 are markers ``m1..m3`` (``# markers:`` with their arc lengths), disk 4 the tip.
- The base wrench is rotated into the base frame by the bench's fixed sensor axes
  (``setups.crl.CRL_SENSOR_ROTATION``; ``Fb_*`` [N], ``Mb_*`` [N m], about the
  sensor origin); the Euler angles are not used (filtered across the +-pi wrap).
- ``# base_wrench_band_hz:`` the effective cut-off [Hz] of the zero-phase low-pass the
  dataset's processing left in the wrench (0.6-1.2 Hz where 20 Hz was meant;
  :func:`tendoscope.experiment.crl_wrench.wrench_band`), for information.
- ``# tendon_std:`` declares the tendon readings' noise against the model
  (:data:`~tendoscope.setups.crl.CRL_TENDON_STD`), the reference of the observers' sensor
  weights (docs/fusion.md).
- The motion-capture lead ``d`` [s] over the actuator stream is estimated by a lagged least
  squares fit of the lateral tip displacement on the tendon displacements (the lag that
  explains most variance, refined to a fraction of a sample): the tip at stamp ``t``
  matches the tendons at ``t + d``. ``mocap_delay`` shifts the motion-capture stamps by
  ``+mocap_delay`` (give the estimate to undo the lead); samples that leave the actuator
  time span are dropped.
- The lead ``d_T`` [s] of the tension stream over the encoders is estimated the same way
  (the tendon displacements on the tensions, :func:`estimate_tension_lead`; 0.08-0.15 s on
  the development runs, where a motor's reel-in cannot physically follow its tension);
  ``tension_delay`` shifts the tensions and the base wrench, which agree in time with each
  other (their axial feed-through within 0.02 s), by ``+tension_delay`` (give the estimate to
  put them on the encoders' time). Written as ``# tension_lead_s:`` and
  ``# tension_delay_applied_s:``; docs/fusion.md.
- Both leads are searched within ``+-CRL_MAX_LAG``. A best fit at the edge of that window
  is the window's bound, not a lead: asked to apply it (a delay ``"auto"``) the import stops
  with an :class:`InputError` naming the value and the window (give the delay in seconds);
  only reported, it comes with a :class:`LeadWarning`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.crl_wrench import delayed, wrench_band
from tendoscope.experiment.recording_types import Recording
from tendoscope.setups import crl as C

FILES = {"angles": ["t", "th1", "th2", "th3", "th4"],
         "cable_tensions": ["t", "F1", "F2", "F3", "F4"],
         "vicon_frames": [f"disk{i}_{c}" for i in range(5) for c in ("t", "x", "y", "z", "eulX", "eulY", "eulZ")],
         "base_wrench": ["t", "Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]}
"""Processed file stem -> its column names (the files have no header)."""

_VICON_STRIDE = 7
_LIMITS = {"angles": 1e3, "cable_tensions": 1e3, "vicon_frames": 10.0, "base_wrench": 1e3}
"""Largest plausible magnitude per file (rad, N, m / rad, N and N m)."""


@dataclass
class CrlRun:
    """The processed files of one run, validated: ``t`` (K,) [s]; ``theta`` (K, 4) [rad];
    ``F`` (K, 4) tension readings [N] (negative = pulling); ``disks`` (K, 5, 3) positions [m]
    in the processed motion-capture frame; ``wrench`` (K, 6) [N, N m] or ``None``."""

    path: str
    t: np.ndarray
    theta: np.ndarray
    F: np.ndarray
    disks: np.ndarray
    wrench: np.ndarray | None


@dataclass
class CrlFrame:
    """The base frame derived from a run: ``p_base = R (p - origin)``."""

    R: np.ndarray
    origin: np.ndarray
    azimuth_deg: dict = field(default_factory=dict)   # tendon (1-based) -> measured azimuth [deg]
    n_rest: int = 0


@dataclass
class CrlImport:
    """A converted run: the :class:`Recording`, its frame, the estimated motion-capture lead
    ``lead`` [s], the delay applied [s], the clipped tension count and the largest reading
    clipped [N], and the dropped mocap samples."""

    recording: Recording
    frame: CrlFrame
    lead: float
    delay: float
    clipped: int
    dropped_mocap: int
    clipped_max: float = 0.0
    tension_lead: float = 0.0
    tension_delay: float = 0.0


# --------------------------------------------------------------------------- reading


def _read_csv(path: str, names: list, limit: float) -> np.ndarray:
    ncol = len(names)
    if not os.path.isfile(path):
        raise InputError(path, "missing", "a processed file of the CRL dataset layout", full=True)
    rows = []
    with open(path, encoding="utf-8-sig") as fh:
        for i, line in enumerate(fh, 1):
            s = line.strip()
            if not s:
                continue
            cells = s.split(",")
            if len(cells) != ncol:
                raise InputError(f"{path}:{i}", f"{len(cells)} columns",
                                 f"{ncol} comma-separated numbers ({', '.join(names[:8])}{', ...' if ncol > 8 else ''})",
                                 full=True)
            try:
                v = [float(c) for c in cells]
            except ValueError:
                bad = next(j for j, c in enumerate(cells) if not _isnum(c))
                raise InputError(f"{path}:{i} column {bad + 1} ({names[bad]})", cells[bad], "a number",
                                 full=True) from None
            for j, x in enumerate(v):
                lim = 1e6 if names[j].endswith("t") else limit
                if not math.isfinite(x) or abs(x) > lim:
                    raise InputError(f"{path}:{i} column {j + 1} ({names[j]})", x,
                                     f"a finite number of magnitude <= {lim:g}", full=True)
            rows.append(v)
    if len(rows) < 2:
        raise InputError(path, f"{len(rows)} rows", "at least two samples", full=True)
    return np.asarray(rows)


def _isnum(c: str) -> bool:
    try:
        float(c)
    except ValueError:
        return False
    return True


def read_run(run_dir) -> CrlRun:
    """Read and validate ``RUN_DIR/processed/*.csv`` (or ``RUN_DIR`` itself if it holds the
    files). Every file must share the angles' time column (strictly increasing, seconds);
    ``base_wrench.csv`` is optional. :class:`InputError` names the file, line and column."""
    d = os.fspath(run_dir)
    if not os.path.isdir(d):
        raise InputError("RUN_DIR", d, "a run folder of the CRL dataset (with processed/)", full=True)
    proc = os.path.join(d, "processed")
    if not os.path.isdir(proc):
        proc = d
    arr = {}
    for stem, names in FILES.items():
        p = os.path.join(proc, stem + ".csv")
        if stem == "base_wrench" and not os.path.exists(p):
            arr[stem] = None
            continue
        arr[stem] = _read_csv(p, names, _LIMITS[stem])
    a = arr["angles"]
    t = a[:, 0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise InputError(f"{os.path.join(proc, 'angles.csv')}:{i + 1} column 1 (t)", t[i],
                         f"a time later than {t[i - 1]:.9g} s (strictly increasing)", full=True)
    for stem in ("cable_tensions", "vicon_frames", "base_wrench"):
        b = arr[stem]
        if b is None:
            continue
        p = os.path.join(proc, stem + ".csv")
        if len(b) != len(t):
            raise InputError(p, f"{len(b)} rows", f"as many rows as angles.csv ({len(t)}): one time grid", full=True)
        tcols = range(0, b.shape[1], _VICON_STRIDE) if stem == "vicon_frames" else (0,)
        for c in tcols:
            err = np.abs(b[:, c] - t)
            if err.max() > 1e-6:
                i = int(np.argmax(err))
                raise InputError(f"{p}:{i + 1} column {c + 1} ({FILES[stem][c]})", b[i, c],
                                 f"the time of angles.csv line {i + 1} ({t[i]:.9g} s)", full=True)
    v = arr["vicon_frames"]
    disks = np.stack([v[:, 1 + _VICON_STRIDE * i:4 + _VICON_STRIDE * i] for i in range(5)], axis=1)
    w = arr["base_wrench"]
    return CrlRun(d, t - t[0], a[:, 1:].copy(), arr["cable_tensions"][:, 1:].copy(), disks,
                  None if w is None else w[:, 1:].copy())


# --------------------------------------------------------------------------- conventions


def tendon_displacement(theta: np.ndarray) -> np.ndarray:
    """``y`` (K, 4) [m] from the motor angles ``theta`` (K, 4) [rad]: ``s_k r (theta_k - theta_k(0))``."""
    s = np.asarray(C.CRL_MOTOR_SIGNS, dtype=float)
    return s * C.CRL_SPOOL_RADIUS * (theta - theta[0])


def tensions(F: np.ndarray, path: str = "cable_tensions.csv") -> tuple[np.ndarray, int]:
    """``(T, clipped)``: tensions ``T = -F >= 0`` [N] from the negative readings ``F`` (K, 4);
    positive readings up to :data:`CRL_TENSION_RINGING` are set to 0 and counted."""
    bad = F > C.CRL_TENSION_RINGING
    if np.any(bad):
        i, k = np.argwhere(bad)[0]
        raise InputError(f"{path}:{i + 1} column {k + 2} (F{k + 1})", float(F[i, k]),
                         f"a tension reading <= {C.CRL_TENSION_RINGING:g} N (this dataset's tensions "
                         "read negative; setups.crl.CRL_TENSION_RINGING)", full=True)
    T = -F
    clip = T < 0
    return np.where(clip, 0.0, T), int(clip.sum())


def derive_frame(t, y, disks, hole_angles_deg=C.CRL_HOLE_ANGLES_DEG, path="vicon_frames.csv") -> CrlFrame:
    """The base frame (see the module docstring) from the tendon displacements ``y`` (K, n)
    [m] and the tracked disk positions ``disks`` (K, 5, 3) [m] (disk 0 the base, the last the
    tip); ``hole_angles_deg`` [deg] the robot's hole azimuth per tendon."""
    n = y.shape[1]
    if len(hole_angles_deg) != n:
        raise InputError("hole_angles_deg", tuple(hole_angles_deg), f"one hole azimuth per tendon ({n})")
    origin = disks[:, 0, :].mean(axis=0)
    rest = np.max(np.abs(y), axis=1) <= C.CRL_REST_Y
    if rest.sum() < 10:
        raise InputError(f"{path}", f"{int(rest.sum())} samples with every |y_k| <= {C.CRL_REST_Y:g} m",
                         "at least 10 samples at rest (they set the rest axis)", full=True)
    axis = (disks[rest, -1, :] - disks[rest, 0, :]).mean(axis=0)
    if np.linalg.norm(axis) < 0.1 * C.CRL_LENGTH:
        raise InputError(path, f"a rest tip {np.linalg.norm(axis):.4g} m from disk 0",
                         f"a tip about L = {C.CRL_LENGTH:g} m from the base at rest", full=True)
    ex = axis / np.linalg.norm(axis)
    tip = disks[:, -1, :] - origin
    rest_tip = tip[rest].mean(axis=0)
    lat = tip - rest_tip
    lat = lat - np.outer(lat @ ex, ex)
    # an arbitrary right-handed (u, v) pair spanning the cross-section
    a0 = np.eye(3)[int(np.argmin(np.abs(ex)))]
    u = np.cross(ex, a0)
    u /= np.linalg.norm(u)
    v = np.cross(ex, u)
    reel = np.maximum(-y, 0.0)
    most = np.argmax(reel, axis=1)
    meas, want, w = {}, [], []
    for k in range(n):
        m = reel[:, k].max()
        if m < C.CRL_MIN_PULL:
            continue
        sel = (most == k) & (reel[:, k] >= C.CRL_PULL_FRACTION * m)
        if sel.sum() < 5:
            continue
        d = lat[sel].mean(axis=0)
        meas[k + 1] = math.atan2(float(d @ v), float(d @ u))
        want.append(math.radians(hole_angles_deg[k]))
        w.append(float(np.linalg.norm(d)))
    if not meas:
        raise InputError("y", f"no tendon reeled in by {C.CRL_MIN_PULL:g} m or more",
                         "a run in which at least one tendon pulls (it sets the azimuth)")
    # rotation phi about ex: azimuth_base = azimuth_uv + phi
    diffs = np.array(want) - np.array(list(meas.values()))
    phi = math.atan2(float(np.sum(np.array(w) * np.sin(diffs))), float(np.sum(np.array(w) * np.cos(diffs))))
    az = {}
    for (k, a), h in zip(meas.items(), want, strict=True):
        b = (a + phi + math.pi) % (2 * math.pi) - math.pi
        az[k] = math.degrees(b)
        err = math.degrees((b - h + math.pi) % (2 * math.pi) - math.pi)
        if abs(err) > C.CRL_AZIMUTH_TOLERANCE_DEG:
            raise InputError(f"{path} (tendon {k})", f"the tip moving at azimuth {az[k]:.1f} deg when it pulls",
                             f"its hole angle {math.degrees(h):.1f} deg +- {C.CRL_AZIMUTH_TOLERANCE_DEG:g} "
                             "(a tendon order or mirrored frame that the robot's holes do not match)")
    # base axes: a direction at uv-azimuth alpha is at base azimuth alpha + phi
    ey = math.cos(phi) * u - math.sin(phi) * v
    ez = math.sin(phi) * u + math.cos(phi) * v
    return CrlFrame(np.vstack([ex, ey, ez]), origin, az, int(rest.sum()))


class LeadWarning(UserWarning):
    """A lead estimate is at the edge of its search window (``+-CRL_MAX_LAG``): the fit's
    best lag is the window's bound, so the lead is not determined (larger than the window, or
    the streams do not explain each other)."""


def _lag_fit(t, y, tip, max_lag: float) -> tuple[float, bool]:
    """:func:`estimate_lead`'s fit: ``(lead [s], at_edge)``, ``at_edge`` when the best whole-sample
    lag is an end of the window (no parabola through two neighbours: the bound itself)."""
    dt = float(np.median(np.diff(t)))
    K = len(t)
    nlag = int(round(max_lag / dt))
    if K < 4 * nlag + 10:
        raise InputError("t", f"{K} samples", f"at least {4 * nlag + 10} samples to estimate a lag of up to {max_lag:g} s")
    ok = np.all(np.isfinite(tip), axis=1)
    res = []
    lags = np.arange(-nlag, nlag + 1)
    sl = slice(nlag, K - nlag)
    P = tip[sl]
    m = ok[sl]
    for lag in lags:
        X = np.column_stack([y[nlag + lag:K - nlag + lag], np.ones(K - 2 * nlag)])[m]
        coef, *_ = np.linalg.lstsq(X, P[m], rcond=None)
        res.append(float(np.sum((X @ coef - P[m]) ** 2)))
    res = np.array(res)
    i = int(np.argmin(res))
    frac = 0.0
    if 0 < i < len(res) - 1:
        a, b, c = res[i - 1], res[i], res[i + 1]
        den = a - 2 * b + c
        if den > 0:
            frac = 0.5 * (a - c) / den
    return float((lags[i] + frac) * dt), not 0 < i < len(res) - 1


def _edge_text(what: str, lead: float, max_lag: float) -> str:
    return (f"the {what} estimate {lead:+.4f} s is at the edge of its search window "
            f"[{-max_lag:g}, {max_lag:g}] s: not determined (larger than the window, or the streams "
            "do not explain each other)")


def _applied(field_: str, what: str, lead: float, at_edge: bool, delay, max_lag: float) -> float:
    """The delay to apply for ``delay`` (``"auto"``: the estimate ``lead``). A lead at the edge
    of its window is an :class:`InputError` when it would be applied (``"auto"``), else a
    :class:`LeadWarning` (it is only reported)."""
    if at_edge:
        if isinstance(delay, str) and delay == "auto":
            raise InputError(field_, "auto", f"an estimated {what} inside its search window [{-max_lag:g}, "
                             f"{max_lag:g}] s (the best fit, {lead:+.4f} s, is at its edge: not determined); "
                             "give the delay in seconds")
        import warnings

        warnings.warn(_edge_text(what, lead, max_lag), LeadWarning, stacklevel=3)
    return lead if isinstance(delay, str) and delay == "auto" else float(delay)


def estimate_lead(t, y, tip, max_lag: float = C.CRL_MAX_LAG) -> float:
    """Motion-capture lead ``d`` [s]: the tip at stamp ``t`` best matches the tendons at
    ``t + d``. For each whole-sample lag the lateral tip displacement ``tip`` (K, 2 or 3) [m]
    is fitted by least squares as an affine function of ``y`` (K, n) [m]; the lag with the
    smallest residual wins, refined by a parabola through its neighbours. ``t`` is a uniform
    grid [s]. A best lag at the edge of the window ``+-max_lag`` is returned (the bound) with
    a :class:`LeadWarning`: the lead is then not determined."""
    lead, edge = _lag_fit(t, y, tip, max_lag)
    if edge:
        import warnings

        warnings.warn(_edge_text("lead", lead, max_lag), LeadWarning, stacklevel=2)
    return lead


def estimate_tension_lead(t, y, T, max_lag: float = C.CRL_MAX_LAG) -> float:
    """Lead [s] of the tension stream ``T`` (K, n) [N] over the encoder stream ``y`` (K, n)
    [m] on the uniform grid ``t``: the tendon displacements at stamp ``t`` best match (affine
    least squares, :func:`estimate_lead`) the tensions at ``t - lead``. A motor's reel-in
    cannot follow the tension it causes, so a positive lead is a time offset between the
    streams (or friction hysteresis that looks like one; docs/fusion.md). At the edge of the
    window ``+-max_lag``: the bound, with a :class:`LeadWarning`."""
    lead, edge = _lag_fit(t, T, y, max_lag)
    if edge:
        import warnings

        warnings.warn(_edge_text("tension lead", -lead, max_lag), LeadWarning, stacklevel=2)
    return -lead


# --------------------------------------------------------------------------- conversion


def to_recording(run: CrlRun, *, hole_angles_deg=C.CRL_HOLE_ANGLES_DEG, mocap_delay: float | str = 0.0,
                 robot_name: str | None = None, tension_delay: float | str = 0.0) -> CrlImport:
    """The run as a tendoscope :class:`Recording` in the derived base frame (module
    docstring); ``mocap_delay`` [s] is added to the motion-capture time stamps,
    ``tension_delay`` [s] to those of the tensions and the base wrench (one stream);
    ``"auto"``: the estimated lead (:func:`estimate_lead`, :func:`estimate_tension_lead`),
    an :class:`InputError` if that is at the edge of its search window (not determined; a
    lead at the edge that is only reported is a :class:`LeadWarning`)."""
    for name, v in (("mocap_delay", mocap_delay), ("tension_delay", tension_delay)):
        if isinstance(v, str) and v == "auto":
            continue
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) \
                or not math.isfinite(v) or abs(v) > C.CRL_MAX_LAG * 3:
            raise InputError(name, v, f"'auto' or a finite delay of magnitude <= {3 * C.CRL_MAX_LAG:g} s")
    proc = os.path.join(run.path, "processed")
    y = tendon_displacement(run.theta)
    T, clipped = tensions(run.F, os.path.join(proc, "cable_tensions.csv"))
    fr = derive_frame(run.t, y, run.disks, hole_angles_deg, os.path.join(proc, "vicon_frames.csv"))
    pos = (run.disks - fr.origin) @ fr.R.T          # (K, 5, 3) base frame
    lead, edge = _lag_fit(run.t, y, pos[:, -1, 1:], C.CRL_MAX_LAG)
    mocap_delay = _applied("mocap_delay", "motion-capture lead", lead, edge, mocap_delay, C.CRL_MAX_LAG)
    t_lead, edge = _lag_fit(run.t, T, y, C.CRL_MAX_LAG)
    t_lead = -t_lead
    tension_delay = _applied("tension_delay", "tension lead", t_lead, edge, tension_delay, C.CRL_MAX_LAG)
    if tension_delay != 0.0:
        T = delayed(run.t, T, tension_delay)
    tm = run.t + mocap_delay
    keep = (tm >= run.t[0] - 1e-9) & (tm <= run.t[-1] + 1e-9)
    dropped = int((~keep).sum())
    X = C.CRL_TRACKED_X
    meta = {"source": f"CRL dataset run {os.path.basename(os.path.normpath(run.path))} "
                      "(github aGotelli/dataset_CR_dynamics, no licence: evaluation only)",
            "gravity": ", ".join(f"{g:g}" for g in C.CRL_GRAVITY),
            "frame": "base at disk 0, +x rest axis (derived from the data)",
            "mocap_lead_s": f"{lead:.4f}", "mocap_delay_applied_s": f"{mocap_delay:g}",
            "tension_lead_s": f"{t_lead:.4f}", "tension_delay_applied_s": f"{tension_delay:g}",
            "tendon_std": f"{C.CRL_TENDON_STD:g}"}
    if run.wrench is not None:   # the bench's base-sensor conventions (measurement_wrench)
        meta["base_wrench_sign"] = f"{C.CRL_BASE_WRENCH_SIGN:d}"
        meta["tension_feedthrough"] = ", ".join(f"{v:g}" for r in C.CRL_TENSION_FEEDTHROUGH for v in r)
        meta["base_wrench_std"] = ", ".join(f"{v:g}" for v in C.CRL_BASE_WRENCH_STD)
    if robot_name:
        meta["robot"] = robot_name
    base = None
    if run.wrench is not None:
        Rs = np.asarray(C.CRL_SENSOR_ROTATION)     # a bench constant, not the mocap's frame
        base = np.hstack([run.wrench[:, :3] @ Rs.T, run.wrench[:, 3:] @ Rs.T])
        if tension_delay != 0.0:
            base = delayed(run.t, base, tension_delay)
        if np.all(np.isfinite(base[:, 0])):   # the processing's effective wrench cut-off (crl_wrench)
            meta["base_wrench_band_hz"] = f"{wrench_band(run.t, T, base).cutoff:.3g}"
    if mocap_delay == 0.0:
        mt, tip, mk, bw = run.t, pos[:, -1], pos[:, 1:-1], base
    else:   # mocap rows at their own (shifted) times, the wrench on the actuator rows
        mt = np.concatenate([run.t, tm[keep]])
        nan = np.full((len(run.t), 3), np.nan)
        tip = np.concatenate([nan, pos[keep, -1]])
        mk = np.concatenate([np.full((len(run.t), 3, 3), np.nan), pos[keep, 1:-1]])
        bw = None if base is None else np.concatenate([base, np.full((int(keep.sum()), 6), np.nan)])
        # one row per time stamp (a delay of whole samples puts mocap on actuator rows)
        key = np.round(mt * 1e6).astype(np.int64)
        uniq, inv = np.unique(key, return_inverse=True)
        mt_u = np.zeros(len(uniq))
        mt_u[inv] = mt
        merged = []
        for arr in (tip, mk, bw):
            if arr is None:
                merged.append(None)
                continue
            out = np.full((len(uniq),) + arr.shape[1:], np.nan)
            fin = ~np.all(np.isnan(arr.reshape(len(arr), -1)), axis=1)
            out[inv[fin]] = arr[fin]
            merged.append(out)
        mt, (tip, mk, bw) = mt_u, merged
    rec = Recording(run.t, y, -T, mt, tip, X[1:-1], mk, clipped_forces=clipped, metadata=meta,
                    force_columns="T", base_wrench=bw)
    return CrlImport(rec, fr, lead, mocap_delay, clipped, dropped, float(max(np.max(run.F), 0.0)),
                     t_lead, tension_delay)


def hole_angles(robot) -> tuple[float, ...]:
    """Hole azimuth [deg] of each tendon of a robot description at its anchor (the last disk
    of a disk-guided tendon, the span end of a continuous one), from +y toward +z."""
    from tendoscope.model.tendon_kinds import kind_of

    out = []
    for t in robot.tendons:
        _, (yv, zv) = kind_of(t).anchor(t, robot.rod)
        out.append(math.degrees(math.atan2(zv, yv)))
    return tuple(out)
