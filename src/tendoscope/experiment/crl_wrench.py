"""The band of the CRL dataset's processed base wrench (``tendoscope convert crl``; docs/fusion.md).

The dataset's processing low-passes every stream with a zero-phase Butterworth filter
(order :data:`~tendoscope.setups.crl.CRL_PROCESSING_ORDER`, ``filtfilt``) designed for the
sampling rate ``1 / median(diff(t))`` of the stream's time stamps. The force/torque sensor's
stamps come in bursts, so that rate is 17-34 times the real one and the wrench is cut off at
0.6-1.2 Hz instead of the nominal 20 Hz, one cut-off per run. The tensions are not: the
processed wrench then lacks the fast part of the tension feed-through that the tensions
carry.

:func:`wrench_band` estimates the effective cut-off of a run from its own axial force, which
in the quasi-static balance is the robot's weight plus the tension feed-through whatever the
shape (no model of the shape enters): the cut-off whose zero-phase filter of the
feed-through predicted from the tensions best fits the axial reading.
:func:`restore_feedthrough` adds the feed-through's part above that cut-off back to the
wrench readings (a study option, ``benchmarks/crl_fusion_study.py`` key ``wft``; not done
by the importer: it did not help the observers, docs/fusion.md). :func:`delayed` is the
delay of a stream on its grid that the importer and :func:`shift_feedthrough` share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError
from tendoscope.setups import crl as C


@dataclass(frozen=True)
class WrenchBand:
    """Result of :func:`wrench_band`: the effective cut-off ``cutoff`` [Hz], the RMS residual
    [N] of the axial reading against the filtered feed-through (``rms``) and against the
    unfiltered one (``rms_unfiltered``), both with a fitted offset and gain, and the gain
    [-] at the cut-off (1 when the feed-through calibration holds)."""

    cutoff: float
    rms: float
    rms_unfiltered: float
    gain: float


def zero_phase_lowpass(x, cutoff: float, rate: float, order: int = C.CRL_PROCESSING_ORDER) -> np.ndarray:
    """``x`` (K, ...) sampled at ``rate`` [Hz] low-passed at ``cutoff`` [Hz] by a Butterworth
    filter of ``order`` run forward and backward (zero phase, as the dataset's processing)."""
    from scipy.signal import butter, filtfilt

    if not (np.isfinite(cutoff) and np.isfinite(rate) and 0.0 < cutoff < rate / 2):
        raise InputError("cutoff", cutoff, f"a cut-off in (0, {rate / 2:g}) Hz (half the rate {rate:g} Hz)")
    b, a = butter(order, cutoff / (rate / 2), "low")
    return filtfilt(b, a, np.asarray(x, dtype=float), axis=0)


def _rate(t) -> float:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 30 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("t", f"{t.shape} stamps", "at least 30 increasing finite time stamps [s]")
    return 1.0 / float(np.median(np.diff(t)))


def _axial_prediction(T, feedthrough, sign):
    T = np.asarray(T, dtype=float)
    G = np.asarray(feedthrough, dtype=float)
    if T.ndim != 2 or G.ndim != 2 or G.shape != (6, T.shape[1]):
        raise InputError("tensions", T.shape, f"(K, n) tensions with a (6, n) feed-through, got {G.shape}")
    return sign * (T @ G.T)


def wrench_band(t, tensions, wrench, *, feedthrough=C.CRL_TENSION_FEEDTHROUGH, sign: int = C.CRL_BASE_WRENCH_SIGN,
                band=C.CRL_WRENCH_BAND_RANGE, n_grid: int = 121) -> WrenchBand:
    """The effective cut-off [Hz] of the zero-phase low-pass in a run's base wrench. ``t``
    (K,) [s] a uniform grid, ``tensions`` (K, n) [N] >= 0, ``wrench`` (K, 6) [N, N m] the
    readings in the base frame with the sensor's ``sign`` (+1 rod on base, -1 mount on rod);
    ``feedthrough`` (6, n) [N/N, N m/N] the bench's calibration (rod-on-base sign). Only the
    axial force (row 0) is used: ``F_x = offset + gain * LPF_fc(sign * G_0 T)``, least squares
    for every cut-off of a log grid over ``band`` [Hz], refined by a parabola in log ``fc``."""
    rate = _rate(t)
    W = np.asarray(wrench, dtype=float)
    if W.ndim != 2 or W.shape != (len(t), 6) or not np.all(np.isfinite(W[:, 0])):
        raise InputError("wrench", W.shape, f"({len(t)}, 6) finite readings")
    lo, hi = float(band[0]), min(float(band[1]), 0.45 * rate)
    if not 0.0 < lo < hi:
        raise InputError("band", tuple(band), f"0 < low < high <= {0.45 * rate:g} Hz")
    p = _axial_prediction(tensions, feedthrough, sign)[:, 0]
    fx = W[:, 0]

    def fit(q):
        A = np.column_stack([np.ones(len(q)), q])
        c = np.linalg.lstsq(A, fx, rcond=None)[0]
        return float(np.sqrt(np.mean((fx - A @ c) ** 2))), float(c[1])

    grid = np.exp(np.linspace(np.log(lo), np.log(hi), n_grid))
    res = np.array([fit(zero_phase_lowpass(p, fc, rate))[0] for fc in grid])
    i = int(np.argmin(res))
    lf = float(np.log(grid[i]))
    if 0 < i < n_grid - 1:
        a, b, c = res[i - 1], res[i], res[i + 1]
        den = a - 2 * b + c
        if den > 0:
            lf += 0.5 * (a - c) / den * (np.log(grid[1]) - np.log(grid[0]))
    fc = float(np.exp(lf))
    rms, gain = fit(zero_phase_lowpass(p, fc, rate))
    return WrenchBand(fc, rms, fit(p)[0], gain)


def restore_feedthrough(t, tensions, wrench, cutoff: float, *, feedthrough=C.CRL_TENSION_FEEDTHROUGH,
                        sign: int = C.CRL_BASE_WRENCH_SIGN) -> np.ndarray:
    """The readings ``wrench`` (K, 6) [N, N m] with the tension feed-through's part above
    ``cutoff`` [Hz] added back: ``W + sign G (T - LPF(T))`` (arguments as :func:`wrench_band`)."""
    rate = _rate(t)
    T = np.asarray(tensions, dtype=float)
    W = np.asarray(wrench, dtype=float)
    if W.shape != (len(t), 6):
        raise InputError("wrench", W.shape, f"({len(t)}, 6) readings")
    return W + _axial_prediction(T - zero_phase_lowpass(T, cutoff, rate), feedthrough, sign)


def shift_feedthrough(t, tensions, wrench, delay: float, *, feedthrough=C.CRL_TENSION_FEEDTHROUGH,
                      sign: int = C.CRL_BASE_WRENCH_SIGN) -> np.ndarray:
    """Readings ``wrench`` (K, 6) [N, N m] taken ``delay`` [s] ago whose tension feed-through
    is moved to the current tensions: ``W + sign G (T(t) - T(t - delay))`` (``t`` (K,) [s],
    ``tensions`` (K, n) [N]; held at the first sample before the start). With ``W`` the
    wrench at ``t - delay`` the result is what the model ``h(x(t), T(t))`` predicts when the
    robot's own reaction is the one at ``t - delay``."""
    t = np.asarray(t, dtype=float)
    _rate(t)
    T = np.asarray(tensions, dtype=float)
    W = np.asarray(wrench, dtype=float)
    if W.shape != (len(t), 6) or T.ndim != 2 or len(T) != len(t):
        raise InputError("wrench", W.shape, f"({len(t)}, 6) readings with ({len(t)}, n) tensions")
    if not np.isfinite(delay):
        raise InputError("delay", delay, "a finite delay [s]")
    return W + _axial_prediction(T - delayed(t, T, delay), feedthrough, sign)


def delayed(t, x, delay: float) -> np.ndarray:
    """The stream ``x`` (K, ...) sampled on the grid ``t`` (K,) [s], delayed by ``delay`` [s]:
    its value at ``t - delay``, by linear interpolation, held at the first (last) sample
    before the start (after the end). The one delay of the CRL streams (``convert crl
    --tension-delay``, :func:`shift_feedthrough`)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or len(t) < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("t", f"{t.shape} stamps", "increasing finite time stamps [s] (one axis)")
    if x.ndim < 1 or x.shape[0] != len(t):
        raise InputError("x", f"shape {x.shape}", f"a stream of {len(t)} samples (one per time stamp)")
    if isinstance(delay, bool) or not isinstance(delay, int | float | np.integer | np.floating) \
            or not math.isfinite(delay):
        raise InputError("delay", delay, "a finite delay [s]")
    flat = x.reshape(len(t), -1)
    out = np.column_stack([np.interp(t - delay, t, flat[:, j]) for j in range(flat.shape[1])])
    return out.reshape(x.shape)
