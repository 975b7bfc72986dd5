"""A drifting load-cell offset estimated by the SDRE observer (issue 18, item 3;
estimation/offset.py).

An algorithm check only, not a physics check: the run is simulated with tendoscope's own GVS
model on the observer's own basis (an inverse crime by design), so that the one thing that
differs between the plant and the observer is the drifting offset."""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation.setup import ObserverSettings, build_observer
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot
from tendoscope.simulation.simulate import simulate

DRIFT = 0.04   # [N] linear drift of the load cell's offset over the run


def _tension(t):
    """Actuator force [N]: a tension between 0.7 and 4.3 N."""
    return np.array([-(2.5 + 1.2 * np.sin(2 * np.pi * 0.4 * t) + 0.6 * np.sin(2 * np.pi * 1.1 * t))])


@pytest.fixture(scope="module")
def case():
    rob = prototype_robot()
    m = GVSModel(rob, "ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    sim = simulate(m, 6.0, u_a=_tension, dt_out=0.01)
    u = np.array([_tension(t) for t in sim.t])
    y = np.array([m.tendons(q)[1] for q in sim.q])
    d = DRIFT * sim.t / sim.t[-1]
    u_read = u - d[:, None]            # the cell reads T + d: u_read = -(T + d)
    tip = np.array([m.tip(q)[0] for q in sim.q])
    return rob, m, sim.t, y, u_read, d, tip


def _run(case, offset_drift):
    rob, m, t, y, u_read, d, tip = case
    obs = build_observer(rob, ObserverSettings(offset_drift=offset_drift, x0="statics"), model=m, u_a0=u_read[0])
    run = obs.estimator.run(t, y, u_read)
    half = t > t[-1] / 2
    return run, float(np.linalg.norm(run.tip() - tip, axis=1)[half].mean())


def test_offset_state_tracks_a_linear_drift_and_lowers_the_tip_error(case):
    d = case[5]
    run0, e0 = _run(case, None)
    run1, e1 = _run(case, 1.0)
    print(f"tip error, second half: {e0 * 1e3:.3f} mm without, {e1 * 1e3:.3f} mm with the offset state; "
          f"final offset {run1.load[-1, 0]:.4f} N (true {d[-1]:.4f} N)")
    assert run0.load is None and run1.load_labels == ["offset1"]
    assert abs(run1.load[-1, 0] - d[-1]) < 0.3 * DRIFT          # measured: 8 %
    assert e1 < 0.5 * e0                                          # measured: 0.13 mm against 1.04 mm
    assert run1.status[-1] == "ok"


def test_offset_drift_settings_are_validated():
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(InputError, match="offset_drift"):
            ObserverSettings(offset_drift=bad)
    with pytest.raises(InputError, match="sdre"):
        ObserverSettings(estimator="ekf", offset_drift=1.0)
    with pytest.raises(InputError, match="load_points"):
        ObserverSettings(offset_drift=1.0, load_points=(0.25,))
    assert "offset_drift" not in ObserverSettings().record()


def test_offset_augmentation_pbh_and_static_map(case):
    """The augmented pair is detectable on the one-tendon prototype; the static offset-to-output
    map is the tendon-space compliance, checked against a finite difference of the statics."""
    from tendoscope.estimation.offset import OffsetAugmentation
    from tendoscope.simulation.statics import solve_statics

    m = case[1]
    aug = OffsetAugmentation(m, 1.0)
    assert aug.pbh.detectable and aug.nx == 2 * m.n + 1
    O = aug.output_map()
    dT = 0.05   # [N]: the offset d adds d / g to u_a
    y1 = m.tendons(solve_statics(m, np.array([dT])).q)[1]
    y0 = m.tendons(solve_statics(m, np.array([0.0])).q)[1]
    assert O[0, 0] == pytest.approx((y1[0] - y0[0]) / dT, rel=0.05)


def test_cli_estimate_offset_drift_columns_and_errors(case, tmp_path, capsys):
    import json

    from tendoscope.cli import main
    from tendoscope.model.robotfile import dump_robot

    rob, _m, t, y, u_read, d, _tip = case
    robot = tmp_path / "proto.toml"
    robot.write_text(dump_robot(rob))
    rec = tmp_path / "rec.csv"
    rec.write_text("t,y1,u1\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(t, y[:, 0], u_read[:, 0],
                                                                                  strict=True)))
    base = ["estimate", str(rec), "--robot", str(robot), "--basis", "ky=3,ex=1", "--no-progress",
            "--gravity", ",".join(map(str, PROTOTYPE_GRAVITY)), "--x0", "statics"]
    out = tmp_path / "est.csv"
    assert main(base + ["--offset-drift", "1", "--out", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["load_labels"] == ["offset1"] and abs(rep["final_load"][0] - d[-1]) < 0.3 * DRIFT
    head = next(line for line in out.read_text().splitlines() if not line.startswith("#")).split(",")
    assert head[-1] == "offset1"
    for argv, field in ((["--offset-drift", "0"], "offset-drift"), (["--offset-drift", "x"], "offset-drift"),
                        (["--offset-drift", "1", "--estimator", "ukf"], "offset_drift")):
        assert main(base + argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"tendoscope: error: {field}"), err


def test_offset_drift_refused_where_not_detectable(case):
    """Two tendons on the same path: only the sum of their offsets changes the readings, so
    the augmented pair is not detectable (PBH) and the observer is refused with one line."""
    rob = case[0]
    twin = rob.replace(tendons=(rob.tendons[0], rob.tendons[0]))
    m = GVSModel(twin, "ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    with pytest.raises(InputError, match="offset_drift.*detectable") as e:
        build_observer(twin, ObserverSettings(offset_drift=1.0), model=m)
    assert "\n" not in str(e.value)
    build_observer(twin, ObserverSettings(), model=m)    # without the offset state: fine
