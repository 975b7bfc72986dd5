"""The sensor options of the CLI (issue 21): ``--tendon-std`` (the tendon readings' noise
against the model, what a recording's ``# tendon_std:`` declares) and ``--wrench-inertia``
(the inertial base-wrench prediction) on ``estimate``, ``live`` and ``sweep``, checked in
one line, reaching the observers where the recording's header and ``BaseWrench(inertia=)``
do."""

import numpy as np
import pytest

from tendoscope.cli import build_parser, main
from tendoscope.cli.common import observer_settings
from tendoscope.errors import InputError
from tendoscope.estimation.setup import ObserverSettings, build_observer, observer_model
from tendoscope.live.engine import LiveEstimator
from tendoscope.model.measurement import TENDON_MODEL_ERROR_M
from tendoscope.model.measurement_wrench import BaseWrench
from tendoscope.setups import resolve_robot

BASIS = "ky=1,ex=0"
G = (0.0, 0.0, -9.81)


class _Rec:
    """A recording's metadata only (what the observers read from a header)."""

    def __init__(self, **meta):
        self.metadata = meta


def _live_observer(argv):
    """The observer ``tendoscope live ARGV`` builds (argument parsing, settings, engine)."""
    args = build_parser().parse_args(["live", "--robot", "prototype", "--basis", BASIS, *argv])
    robot = resolve_robot("prototype")
    settings = observer_settings(args, robot)
    live = LiveEstimator(observer_model(robot, settings, G), settings.estimator_only())
    live.warmup()
    return live.observer


def test_live_tendon_std_sets_the_filters_noise_as_the_header_does():
    """``live --tendon-std 2.5e-3`` gives the EKF/UKF the covariance (2.5 mm)^2 per tendon
    reading, the same as a recording declaring ``# tendon_std: 0.0025`` and as
    ``--measurement-noise 2.5e-3``; without it the filters' default (the encoder's 3e-4 m
    with the model's error TENDON_MODEL_ERROR_M in quadrature, issue 19) stays; the SDRE
    keeps the paper's weights."""
    robot = resolve_robot("prototype")
    for est in ("ekf", "ukf"):
        obs = _live_observer(["--estimator", est, "--tendon-std", "2.5e-3"])
        np.testing.assert_allclose(obs.R, np.diag([2.5e-3 ** 2] * robot.n_tendons), rtol=1e-15)
        np.testing.assert_allclose(_live_observer(["--estimator", est]).R,   # the filters' default (filter_std)
                                   np.diag([3e-4 ** 2 + TENDON_MODEL_ERROR_M ** 2] * robot.n_tendons))
        header = build_observer(robot, ObserverSettings(estimator=est, basis=BASIS), G,
                                recording=_Rec(tendon_std="0.0025")).estimator
        np.testing.assert_array_equal(header.R, obs.R)
        given = _live_observer(["--estimator", est, "--measurement-noise", "2.5e-3"])
        np.testing.assert_array_equal(given.R, obs.R)
    # the option overrides the header
    over = build_observer(robot, ObserverSettings(estimator="ekf", basis=BASIS, tendon_std=1e-3), G,
                          recording=_Rec(tendon_std="0.0025")).estimator
    np.testing.assert_allclose(over.R, np.diag([1e-6] * robot.n_tendons), rtol=1e-15)
    sdre = _live_observer(["--tendon-std", "2.5e-3"])
    np.testing.assert_array_equal(sdre.R, _live_observer([]).R)
    assert np.allclose(np.diag(sdre.R), 0.1)


@pytest.mark.parametrize("argv, field", [
    (["--tendon-std", "0"], "tendon-std"),
    (["--tendon-std", "nan"], "tendon-std[0]"),
    (["--tendon-std", "1e-3,2e-3"], "tendon-std"),
    (["--wrench-inertia"], "wrench-inertia"),
    (["--wrench-inertia", "--sensors", "tendons,imu"], "wrench-inertia"),
])
def test_bad_sensor_options_are_one_line_errors(argv, field, capsys):
    """Checked before any stream is read or any estimate runs: exit 2, one line naming the
    option, its value and what was expected."""
    for cmd in (["live", "--robot", "prototype"], ["estimate", "example"]):
        assert main(cmd + argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"tendoscope: error: {field}: got") and "\n" not in err, err


def test_settings_validate_tendon_std_and_wrench_inertia():
    for bad in (0.0, -1e-3, float("inf"), float("nan"), "x", (), True, ((1e-3,),)):
        with pytest.raises(InputError, match="^tendon_std"):
            ObserverSettings(tendon_std=bad)
    assert ObserverSettings(tendon_std=[1e-3, 2e-3]).tendon_std == (1e-3, 2e-3)
    with pytest.raises(InputError, match="^wrench_inertia.*base-wrench"):
        ObserverSettings(wrench_inertia=True)
    with pytest.raises(InputError, match="^wrench_inertia"):
        ObserverSettings(sensors=("tendons", "base-wrench"), wrench_inertia="yes")
    s = ObserverSettings(sensors=("tendons", "base-wrench"), wrench_inertia=True, tendon_std=2e-3)
    assert s.record()["wrench_inertia"] is True and s.record()["tendon_std_m"] == 2e-3
    assert "wrench_inertia" not in ObserverSettings().record()


def test_wrench_inertia_reaches_the_base_wrench_prediction():
    """``--wrench-inertia`` turns on the inertial terms of the observer's BaseWrench
    (default quasi-static, tendoscope.setups.sensors.BASE_WRENCH_INERTIA); its prediction
    then differs from the quasi-static one at a moving state by the rod's momentum rate."""
    def wrench_part(argv):
        obs = _live_observer(["--estimator", "ekf", "--sensors", "tendons,base-wrench", *argv])
        (bw,) = [p for p in obs.measurement.parts if isinstance(p, BaseWrench)]
        return bw

    quasi, inertial = wrench_part([]), wrench_part(["--wrench-inertia"])
    assert quasi.inertia is False and inertial.inertia is True
    n = quasi.model.n
    x = np.r_[np.full(n, 0.5), np.full(n, 3.0)]
    u = -np.ones(quasi.model.n_a)
    quasi.set_input(u)
    inertial.set_input(u)
    assert np.abs(inertial.h(x) - quasi.h(x)).max() > 1e-4


def test_sweep_takes_the_sensor_options(tmp_path, capsys):
    """``sweep --tendon-std`` / ``--wrench-inertia`` set estimator.tendon_std /
    estimator.wrench_inertia of every task, which reach the task's observer; at their
    defaults the task keys are those of sweeps run before the settings existed."""
    from tendoscope.sweep.spec import parse_spec, task_key
    from tendoscope.sweep.task import task_observer

    base = {"estimator": {"sensors": "tendons,base-wrench", "tendon_std": 2e-3, "wrench_inertia": True}}
    task = parse_spec(base).tasks()[0]
    s = task_observer(task["settings"])
    assert s.tendon_std == 2e-3 and s.wrench_inertia is True
    plain = parse_spec({}).tasks()[0]
    assert task_observer(plain["settings"]).tendon_std is None
    old = {k: v for k, v in plain["settings"].items()
           if k not in ("estimator.sensors", "estimator.tendon_std", "estimator.wrench_inertia")}
    assert plain["key"] == task_key(old)
    with pytest.raises(InputError, match="estimator.wrench_inertia.*base-wrench"):
        parse_spec({"estimator": {"wrench_inertia": True}})
    with pytest.raises(InputError, match="estimator.tendon_std"):
        parse_spec({"estimator": {"tendon_std": 0}})
    out = str(tmp_path / "r.csv")
    for argv, field in ((["--tendon-std", "-1"], "tendon-std"), (["--wrench-inertia"], "wrench_inertia")):
        assert main(["sweep", "example", "--out", out, *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert field in err and "\n" not in err, err


def test_one_noise_draw_for_synthetic_sensor_readings():
    """The base-wrench and IMU readings of plant recordings and sweeps get their noise in one
    place (experiment.sensors.noisy_sensor_columns): the default standard deviations of
    tendoscope.setups.sensors, in the order of the sensor names, the same draws for the same
    generator state."""
    from tendoscope.experiment.sensors import noisy_sensor_columns
    from tendoscope.setups import sensors as S
    from tendoscope.sweep.task import sensor_readings

    K = 4000
    truth = {"imu": np.ones((K, 6)), "base_wrench": np.zeros((K, 6))}
    cols = noisy_sensor_columns(truth, "tendons,imu,base-wrench", np.random.default_rng(3))
    assert list(cols)[:6] == ["imu_gx", "imu_gy", "imu_gz", "imu_wx", "imu_wy", "imu_wz"]
    want = {"imu_gx": S.IMU_GRAVITY_STD, "imu_wz": S.IMU_RATE_STD_RAD_S, "Fb_y": S.BASE_FORCE_STD_N,
            "Mb_z": S.BASE_MOMENT_STD_NM}
    for c, sd in want.items():
        assert np.std(cols[c]) == pytest.approx(sd, rel=0.05), c
    assert np.mean(cols["imu_gx"]) == pytest.approx(1.0, abs=5 * S.IMU_GRAVITY_STD / np.sqrt(K))
    again = sensor_readings(truth, "tendons,imu,base-wrench", np.random.default_rng(3))
    assert all(np.array_equal(again[c], cols[c]) for c in cols)
    assert noisy_sensor_columns(truth, "tendons", np.random.default_rng(0)) is None
    with pytest.raises(ValueError, match="no imu"):
        noisy_sensor_columns({"imu": None}, ("imu",), np.random.default_rng(0))


def test_one_statics_start_for_the_initial_estimate_and_the_rest_shape():
    """``x0 = "statics"`` and the base sensor's rest shape are one computation
    (simulation.statics.statics_state): equal under the same forces, the statics' own ``q``,
    and the rest shape falls back to the given state where the statics fail."""
    from tendoscope.errors import ConvergenceError
    from tendoscope.estimation.sensors import rest_state
    from tendoscope.estimation.setup import initial_state
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups import preset
    from tendoscope.simulation import statics
    from tendoscope.simulation.statics import solve_statics, statics_state

    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", Loads(gravity=(9.81, 0.0, 0.0)))
    u = [-0.5]
    x = initial_state(m, "statics", u)
    np.testing.assert_array_equal(x, rest_state(m, u))
    np.testing.assert_array_equal(x, statics_state(m, u))
    np.testing.assert_array_equal(x[:m.n], solve_statics(m, u).q)
    assert np.abs(x[:m.n]).max() > 0.1 and not np.any(x[m.n:])
    x0 = np.full(2 * m.n, 0.25)
    fail = statics.solve_statics(m, u)
    fail.converged = False
    import unittest.mock as mock

    with mock.patch.object(statics, "solve_statics", lambda *a, **k: fail):
        np.testing.assert_array_equal(rest_state(m, u, x0), x0)
        with pytest.raises(ConvergenceError, match="did not converge"):
            statics_state(m, u)            # no fallback: an error, never the last iterate silently


def test_report_names_stay_importable_from_evaluation():
    """experiment/evaluation.py split by responsibility (the run; the report and its metrics in
    experiment/report.py): every public name is still importable from evaluation, the same
    object, and both modules stay under the ~600-line guideline."""
    import inspect

    from tendoscope.experiment import evaluation, report

    for name in report.__all__:
        assert getattr(evaluation, name) is getattr(report, name), name
    for mod in (evaluation, report):
        assert len(inspect.getsource(mod).splitlines()) < 600, mod.__name__
