"""The Kalman filters' default tendon noise covers the model's error, not only the encoder
(issue 19, "Estimators that stay right": a user of ``--estimator ekf|ukf`` expects an
estimate comparable to the SDRE without hand-tuning).

Independent check: a PyElastica recording (``tests/data/plant/prototype_random``, one
tendon, no load; the plant is a discrete Cosserat rod, not the GVS model) against its own
motion-capture truth. With the encoder noise alone (3e-4 m) the EKF trusted the readings
against the reduced model some 40 times too much in variance (NIS 17 for one reading) and
its mean tip error was 7.3 mm against the SDRE's 1.6 mm on this run."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data" / "plant"


def test_filter_std_adds_the_model_error_only_where_the_noise_is_not_declared():
    from tendoscope.model.gvs import GVSModel
    from tendoscope.model.measurement import (
        TENDON_LENGTH_STD_M,
        TENDON_MODEL_ERROR_M,
        Stack,
        TendonLengths,
        filter_std,
    )
    from tendoscope.setups import resolve_robot
    from tendoscope.simulation.basis_fit import resolve_basis

    robot = resolve_robot("paper-3tendon")
    m = GVSModel(robot, resolve_basis("ky=1,kz=1,ex=0", robot, (0.0, 0.0, -9.81)))
    plain = TendonLengths(m)
    assert not plain.declared
    np.testing.assert_array_equal(plain.std, TENDON_LENGTH_STD_M)   # the sensor, as before (SDRE reference)
    np.testing.assert_allclose(filter_std(plain), np.hypot(TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M))
    for given in (2.5e-3, TENDON_LENGTH_STD_M):   # declared: taken as given, even at the default value
        d = TendonLengths(m, given)
        assert d.declared
        np.testing.assert_array_equal(filter_std(d), given)
    st = Stack([TendonLengths(m), TendonLengths(m, 1e-3)])
    np.testing.assert_allclose(filter_std(st)[:3], np.hypot(TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M))
    np.testing.assert_array_equal(filter_std(st)[3:], 1e-3)
    np.testing.assert_array_equal(st.std[:3], TENDON_LENGTH_STD_M)


def test_filters_default_R_and_a_declared_tendon_std():
    """Default: ``hypot(sensor, model error)`` per tendon; a recording's ``# tendon_std:`` (the
    CRL runs declare 2.5 mm) and ``measurement_noise`` are taken as given; the SDRE's
    weights stay the paper's."""
    from tendoscope.estimation.setup import ObserverSettings, build_observer
    from tendoscope.model.measurement import TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M
    from tendoscope.setups import resolve_robot

    class Rec:
        metadata = {"tendon_std": "0.0025"}

    robot = resolve_robot("prototype")
    g = (0.0, 0.0, -9.81)
    s = dict(basis="ky=1,ex=0")
    for est in ("ekf", "ukf"):
        f = build_observer(robot, ObserverSettings(estimator=est, **s), g).estimator
        np.testing.assert_allclose(np.diag(f.R), TENDON_LENGTH_STD_M ** 2 + TENDON_MODEL_ERROR_M ** 2, rtol=1e-12)
        f = build_observer(robot, ObserverSettings(estimator=est, **s), g, recording=Rec()).estimator
        np.testing.assert_allclose(np.diag(f.R), 2.5e-3 ** 2, rtol=1e-12)
        f = build_observer(robot, ObserverSettings(estimator=est, measurement_noise=3e-4, **s), g).estimator
        np.testing.assert_allclose(np.diag(f.R), 9e-8, rtol=1e-12)
    sdre = build_observer(robot, ObserverSettings(**s), g).estimator
    np.testing.assert_allclose(np.diag(sdre.R), 0.1)


@pytest.fixture(scope="module")
def prototype_random_slice():
    """The first 5 s of ``prototype_random`` (the pulls start at 1 s) and its default observer model."""
    from tendoscope.estimation.setup import ObserverSettings, observer_model
    from tendoscope.experiment.recording import RecordingWarning, load_recording
    from tendoscope.model.robotfile import load_robot

    robot = load_robot(DATA / "prototype_random_robot.toml")
    model = observer_model(robot, ObserverSettings(), (0.0, 0.0, -9.81))
    with warnings.catch_warnings():      # load-cell noise near 0 N: readings read as slack
        warnings.simplefilter("ignore", RecordingWarning)
        rec = load_recording(DATA / "prototype_random.csv", 1, robot_length=model.L)
    return _head(rec, 5.0), model


def _head(rec, T):
    """``rec`` up to ``T`` [s] (actuator and motion-capture rows)."""
    from dataclasses import replace

    k, j = rec.t <= T, rec.mocap_t <= T
    cut = {"t": rec.t[k], "y_a": rec.y_a[k], "u_a": rec.u_a[k], "mocap_t": rec.mocap_t[j], "tip": rec.tip[j]}
    if rec.lines is not None:
        cut["lines"] = rec.lines[k]
    for name in ("markers", "fext", "base_wrench"):
        if getattr(rec, name) is not None:
            cut[name] = getattr(rec, name)[j]
    return replace(rec, **cut)


@pytest.mark.parametrize("est", ["ekf", "ukf"])
def test_filters_with_default_noises_are_comparable_to_the_sdre_on_a_plant_recording(prototype_random_slice, est):
    """Mean tip error of the filter at its defaults within 2x the SDRE's on the same 5 s
    (independent PyElastica truth): SDRE 1.73 mm, EKF 2.57, UKF 2.55 mm (1.5x). The old
    default (3e-4 m) gave 7.91 / 7.90 mm (4.6x), so this fails on it."""
    from tendoscope.experiment.evaluation import estimate_recording

    rec, m = prototype_random_slice
    sdre = estimate_recording(rec, m)
    filt = estimate_recording(rec, m, estimator=est)
    assert filt.counts == {"ok": len(rec.t)}
    e_s, e_f = float(np.mean(sdre.tip_error)), float(np.mean(filt.tip_error))
    assert e_f <= 2.0 * e_s, (est, e_s, e_f)


def test_a_nested_stack_is_flattened_and_keeps_the_tendon_default():
    """A :class:`Stack` inside a :class:`Stack` is flattened, so the undeclared tendon readings
    in it still get the model's error in quadrature (review: they got the bare 3e-4 m)."""
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.model.measurement import (
        TENDON_LENGTH_STD_M,
        TENDON_MODEL_ERROR_M,
        Stack,
        TendonLengths,
        filter_std,
    )
    from tendoscope.model.measurement_imu import TipIMU
    from tendoscope.setups import preset

    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads((0.0, 0.0, -9.81)))
    inner = Stack([TendonLengths(m), TipIMU(m)])
    outer = Stack([inner])
    assert all(not isinstance(p, Stack) for p in outer.parts) and len(outer.parts) == 2
    assert filter_std(outer)[0] == pytest.approx(np.hypot(TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M))
    assert np.array_equal(filter_std(outer), filter_std(inner))
