"""The band of the CRL dataset's processed base wrench (``experiment.crl_wrench``, docs/fusion.md).

Synthetic checks need no data; the development runs' cut-offs are checked against the ones the
dataset's own processing code predicts (skipped where ../shared/data/crl-tdcr is absent; no
licence, nothing of it is copied here)."""

from __future__ import annotations

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.experiment.crl_wrench import (
    delayed,
    restore_feedthrough,
    shift_feedthrough,
    wrench_band,
    zero_phase_lowpass,
)
from tendoscope.setups import crl as C

RATE = 100.0
from crl_data import DATA, RUNS, needs_data  # noqa: E402,F401 (tests/crl_data.py)


def _tensions(K=3000, seed=3):
    """Smooth tensions [N] with content from 0.05 to 6 Hz (a pull and a fast ripple)."""
    t = np.arange(K) / RATE
    rng = np.random.default_rng(seed)
    T = np.zeros((K, C.CRL_N_TENDONS))
    for k in range(C.CRL_N_TENDONS):
        for f in (0.05, 0.3, 1.5, 3.0, 6.0):
            T[:, k] += rng.uniform(0.2, 1.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return t, 5.0 + T


def test_zero_phase_lowpass_is_the_squared_butterworth():
    """filtfilt of an order-n Butterworth has gain 1 / (1 + (f / fc)^(2n)) and no phase: a sine
    at the cut-off comes out at half its amplitude, in phase; one a decade below, unchanged."""
    t = np.arange(6000) / RATE
    fc = 1.2
    for f, want in ((fc, 0.5), (0.1 * fc, 1.0 / (1.0 + 0.1 ** (2 * C.CRL_PROCESSING_ORDER)))):
        x = np.sin(2 * np.pi * f * t)
        y = zero_phase_lowpass(x, fc, RATE)
        mid = slice(1500, 4500)                  # away from the ends' transients
        A = np.column_stack([np.sin(2 * np.pi * f * t[mid]), np.cos(2 * np.pi * f * t[mid])])
        a, b = np.linalg.lstsq(A, y[mid], rcond=None)[0]
        assert a == pytest.approx(want, abs=2e-3)
        assert abs(b) < 2e-3                     # zero phase
    with pytest.raises(InputError, match="cutoff"):
        zero_phase_lowpass(np.zeros(100), 60.0, RATE)


@pytest.mark.parametrize("fc", [0.6, 1.15, 4.0])
def test_wrench_band_recovers_the_cutoff(fc):
    """An axial reading made by the processing's filter at a known cut-off (plus the weight and
    0.01 N of noise) gives back that cut-off; the unfiltered feed-through fits it worse."""
    t, T = _tensions()
    G = np.asarray(C.CRL_TENSION_FEEDTHROUGH)
    W = C.CRL_BASE_WRENCH_SIGN * (T @ G.T)
    W[:, 0] -= 1.0                                  # the weight (mount on rod)
    W = zero_phase_lowpass(W, fc, RATE) + np.random.default_rng(1).normal(0.0, 0.01, W.shape)
    b = wrench_band(t, T, W)
    assert b.cutoff == pytest.approx(fc, rel=0.03)
    assert b.gain == pytest.approx(1.0, abs=0.02)
    assert b.rms < 0.012 < b.rms_unfiltered


def test_restore_feedthrough_undoes_the_filter_on_the_feedthrough():
    """The filter is linear, so adding back the feed-through's fast part restores a reading made
    of the feed-through alone exactly, on every row."""
    t, T = _tensions()
    G = np.asarray(C.CRL_TENSION_FEEDTHROUGH)
    true = C.CRL_BASE_WRENCH_SIGN * (T @ G.T)
    filt = zero_phase_lowpass(true, 0.7, RATE)
    assert np.abs(filt - true).max() > 0.1
    np.testing.assert_allclose(restore_feedthrough(t, T, filt, 0.7), true, atol=1e-9)
    with pytest.raises(InputError, match="wrench"):
        restore_feedthrough(t, T, filt[:, :5], 0.7)


def test_delay_and_feedthrough_shift_on_a_ramp():
    """On a ramp linear interpolation is exact: the stream delayed by d is the ramp at t - d
    (held at its first sample before the start), for any trailing shape; and the shifted
    feed-through of a ramp of tensions is the closed form W + sign G (slope d)."""
    t = np.arange(200) / RATE
    d = 0.037
    slope = np.array([3.0, -1.0, 0.5, 2.0])            # [N/s]
    T = 2.0 + np.outer(t, slope)
    want = 2.0 + np.outer(np.maximum(t - d, 0.0), slope)
    np.testing.assert_allclose(delayed(t, T, d), want, atol=1e-12)
    X = np.stack([T, 2 * T, -T], axis=2)               # (K, 4, 3): shape kept
    np.testing.assert_allclose(delayed(t, X, d), np.stack([want, 2 * want, -want], axis=2), atol=1e-12)
    G = np.asarray(C.CRL_TENSION_FEEDTHROUGH)
    W = np.ones((len(t), 6))
    got = shift_feedthrough(t, T, W, d)
    late = t >= d
    want_w = np.broadcast_to(1.0 + C.CRL_BASE_WRENCH_SIGN * (G @ (slope * d)), got[late].shape)
    np.testing.assert_allclose(got[late], want_w, atol=1e-12)


# The cut-off the dataset's processing (process_data.m: butter(4, 20 / (Fs / 2)), filtfilt, with
# Fs = 1 / median(diff(t))) gives each development run, computed from the raw sensor file's time
# stamps (github aGotelli/dataset_CR_dynamics, dataATIFT.csv; not in the subset): 20 Hz x mean
# rate 200 Hz x median stamp spacing (0.286, 0.149, 0.164 ms).
PROCESSING_CUTOFF = {"plane_x_angle_150_speed_1": 1.144, "plane_y_angle_150_speed_1": 0.596,
                     "circle_angle_150_speed_1": 0.656}


@needs_data
def test_development_runs_cutoff_matches_the_processing_code():
    from tendoscope.experiment import crl

    for run, want in PROCESSING_CUTOFF.items():
        rec = crl.to_recording(crl.read_run(RUNS / run)).recording
        got = float(rec.metadata["base_wrench_band_hz"])
        assert got == pytest.approx(want, rel=0.08), run


def test_delayed_checks_its_inputs():
    """A NaN delay, a stream of another length or unordered stamps: one InputError, never
    NaN or a silent misalignment; a finite delay interpolates (x = t: t - delay)."""
    t = np.arange(10) / RATE
    np.testing.assert_allclose(delayed(t, t, 0.02)[2:], t[2:] - 0.02, atol=1e-15)
    for args, field in (((t, t, float("nan")), "delay"), ((t, t, "0.1"), "delay"), ((t, t, True), "delay"),
                        ((t, t[:-1], 0.01), "x"), ((t[::-1], t, 0.01), "t"), ((t[:, None], t, 0.01), "t")):
        with pytest.raises(InputError, match=field):
            delayed(*args)
