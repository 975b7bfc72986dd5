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
    return np.array([-(2.0 + 1.5 * np.sin(2 * np.pi * 0.4 * t) + 0.8 * np.sin(2 * np.pi * 1.1 * t))])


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
    assert run0.load is None and run1.load_labels == ["offset0"]
    assert abs(run1.load[-1, 0] - d[-1]) < 0.3 * DRIFT          # measured: 8 %
    assert e1 < 0.5 * e0                                          # measured: 0.14 mm against 1.16 mm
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
