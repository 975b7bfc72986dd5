"""Tendon effects in every estimator (issue 18): friction states carried by the observers,
elastic-tendon readings, the robot-file keys (estimation/tendon_effects.py)."""

import os
from dataclasses import replace

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation.registry import make_estimator
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot

FIXTURE = os.path.join(os.path.dirname(__file__), "data", "plant", "prototype_hysteretic_3s.npz")
"""3 s of the independent PyElastica plant (12 elements, hysteretic friction mu 0.1, pre-sliding
0.5 mm, random pulls 0-6.6 N, seed 2): noise-free path changes ``y``, forces ``u``, plant tip
(``benchmarks/friction_estimation.py --record 2 3 10 OUT``)."""

BASIS = "ky=3,ex=1"   # small and fast; the study uses the default observer basis


def _robot(friction=True, c=0.0):
    rob = prototype_robot(friction="hysteretic" if friction else "capstan",
                          presliding=PROTOTYPE_PRESLIDING if friction else 0.0)
    return rob.replace(tendons=(replace(rob.tendons[0], compliance=c),))


def _model(rob):
    return GVSModel(rob, BASIS, Loads(gravity=PROTOTYPE_GRAVITY))


def test_robot_file_round_trip_of_compliance_and_friction():
    rob = _robot(True, 5e-4)
    txt = dump_robot(rob)
    assert "compliance = 0.0005" in txt and 'friction = "hysteretic"' in txt
    back = loads_robot(txt)
    assert back == rob and back.tendons[0].compliance == 5e-4
    assert "compliance" not in dump_robot(_robot(False, 0.0))      # old files unchanged
    with pytest.raises(InputError, match=r"tendon\[0\]\.compliance"):
        loads_robot(txt.replace("compliance = 0.0005", "compliance = -0.001"))
    from tendoscope.model.robot import RadialRouting, Tendon
    with pytest.raises(InputError, match="compliance"):
        Tendon(RadialRouting(90.0), compliance=float("nan"))


def test_compliance_reading_sign_and_output_matrix():
    """A pulled tendon (u = -T) stretches by c T: the motor has reeled in c T more than the
    path, y_motor = y_path - c T. Fed motor-side readings, the observer of the elastic robot
    must see exactly the path reading; its H is that of the path (c T does not depend on x),
    checked against finite differences of the motor reading at fixed input."""
    c, T = 5e-4, 3.0
    m = _model(_robot(False, c))
    obs = make_estimator("sdre", m)
    q = 0.3 * np.ones(m.n)
    y_path = m.tendons(q)[1]
    y_motor = y_path - c * T
    _, y_seen, _, _ = obs._check_sample(0.0, y_motor, np.array([-T]), None)
    assert np.allclose(y_seen, y_path, atol=1e-15)
    _, y_slack, _, _ = obs._check_sample(0.0, y_path, np.array([0.5]), None)   # no tension: no stretch
    assert np.allclose(y_slack, y_path, atol=1e-15)
    x = np.concatenate([q, np.zeros(m.n)])
    H = obs.measurement.H(x)
    eps = 1e-6
    fd = np.array([((m.tendons(q + eps * e)[1] - c * T) - (m.tendons(q - eps * e)[1] - c * T)) / (2 * eps)
                   for e in np.eye(m.n)]).T
    assert np.allclose(H[:, :m.n], fd, atol=1e-7) and not np.any(H[:, m.n:])
    # an observer of the rigid-tendon robot takes the readings as they are
    assert make_estimator("sdre", _model(_robot(False, 0.0))).compliance is None


@pytest.fixture(scope="module")
def plant():
    if not os.path.exists(FIXTURE):
        pytest.skip("plant fixture missing")
    return dict(np.load(FIXTURE))


def _run(name, rob, d, c_bench, samples=120):
    """Run ``name`` on the first ``samples`` of the plant fixture with the motor-side readings
    of a bench tendon of compliance ``c_bench``; returns (estimator, states over time, tips)."""
    m = _model(rob)
    obs = make_estimator(name, m)
    y = d["y"] - c_bench * np.maximum(-d["u"], 0.0)
    S, tips = [], []
    for k in range(samples):
        e = obs.update(d["t_act"][k], y[k], d["u"][k])
        S.append(obs.friction.states.get() if obs.friction is not None else np.ones(9))
        tips.append(m.tip(e.q)[0])
    return obs, np.array(S), np.array(tips)


@pytest.mark.parametrize("name", ["sdre", "ekf", "ukf"])
def test_estimators_carry_friction_states_on_plant_data(plant, name):
    """On data from the independent plant (not the model): the observer of the hysteretic
    robot carries states in [-1, 1] that turn negative while the plant's tendon is let out and
    positive while it is pulled in, resets them with the estimate, and its estimate differs
    from the capstan observer's (the states reach the model); the capstan observer has none."""
    d = plant
    obs, S, tips = _run(name, _robot(True, 5e-4), d, 5e-4)
    _, _, tips0 = _run(name, _robot(False, 5e-4), d, 5e-4)
    assert obs.friction is not None and obs.friction.states.n == 9
    assert np.all(np.abs(S) <= 1.0) and np.all(np.isfinite(tips))
    dy = np.diff(d["y"][:120, 0])                       # plant's path change: > 0 let out
    out, inn = np.flatnonzero(dy > 2e-4) + 1, np.flatnonzero(dy < -2e-4) + 1
    assert len(out) > 3 and len(inn) > 3
    assert np.mean(S[out, 0]) < 0 < np.mean(S[inn, 0])  # proximal disk follows the sliding
    # no chatter: the states turn about as often as the plant's tendon reverses (driven by the
    # estimate's own sliding they flipped 196 times in 3 s against the plant's 7)
    sg = np.sign(dy[np.abs(dy) > 1e-6])
    flips_plant = int(np.sum(sg[1:] != sg[:-1]))
    flips = int(np.sum(np.sign(S[1:, 0]) != np.sign(S[:-1, 0])))
    assert flips <= 2 * flips_plant + 2, (flips, flips_plant)
    assert np.max(np.linalg.norm(tips - tips0, axis=1)) > 1e-3
    obs.reset()
    assert np.all(obs.friction.states.get() == 1.0) and obs.friction.L is None
    assert make_estimator(name, _model(_robot(False))).friction is None


def test_load_cell_gain_offset_round_trip_and_correction():
    """A cell reading T_read = g T + o (g = 1.03, o = 0.06 N): the observer takes T back as
    (T_read - o) / g, before the compliance correction (which must use the true T)."""
    rob = _robot(False, 5e-4)
    rob = rob.replace(tendons=(replace(rob.tendons[0], load_gain=1.03, load_offset=0.06),))
    txt = dump_robot(rob)
    assert "load_gain = 1.03" in txt and loads_robot(txt) == rob
    with pytest.raises(InputError, match="load_gain"):
        loads_robot(txt.replace("load_gain = 1.03", "load_gain = 0"))
    m = _model(rob)
    obs = make_estimator("sdre", m)
    T = 3.0
    q = 0.3 * np.ones(m.n)
    y_path = m.tendons(q)[1]
    _, y, u, _ = obs._check_sample(0.0, y_path - 5e-4 * T, np.array([-(1.03 * T + 0.06)]), None)
    assert np.allclose(u, [-T], atol=1e-12) and np.allclose(y, y_path, atol=1e-15)
    assert make_estimator("sdre", _model(_robot(False))).load_cell is None


@pytest.mark.parametrize("driver", ["measured", "estimated"])
def test_compiled_friction_step_equals_the_reference(driver):
    """FrictionTracking.advance (one compiled step) gives the states of the NumPy reference
    step (advance_reference) on two hysteretic tendons of different disk counts (packing of
    several routings), over a path that goes near rest (the straight-rod split), bends both
    ways and reverses the readings (both signs of sliding)."""
    from tendoscope.estimation.tendon_effects import FrictionTracking
    from tendoscope.model.robot import DiskTendon

    base = _robot(True).tendons[0]
    X = tuple(base.X[1::2])                       # 5 disks on the other side: 4 states
    other = DiskTendon(X, tuple((0.0, -z) for _, z in base.offsets[1::2]), mu=0.15,
                       base_offset=(0.0, -base.base_offset[1]), friction="hysteretic", presliding=3e-4)
    rob = _robot(True).replace(tendons=(base, other))
    ma, mb = _model(rob), _model(rob)             # the states live on each model's routings
    a = FrictionTracking(ma, ma.system.measurement, driver)
    b = FrictionTracking(mb, mb.system.measurement, driver)
    assert a.states.n == 13 and a.driver == driver
    rng = np.random.default_rng(3)
    q = np.zeros(ma.n)
    lo, hi = 1.0, -1.0
    for k in range(300):
        q = q + 0.02 * rng.standard_normal(ma.n) if k % 100 > 20 else 0.95 * q    # near rest at times
        y = ma.tendons(q)[1] + 1e-4 * rng.standard_normal(2)
        a.advance(q, y)
        b.advance_reference(q, y)
        s = a.states.get()
        assert np.allclose(s, b.states.get(), rtol=0, atol=1e-12), k
        lo, hi = min(lo, s.min()), max(hi, s.max())
    assert lo < -0.5 and hi > 0.5                 # both sliding directions were exercised
    a.advance(np.full(ma.n, np.nan), y)           # a non-finite estimate: no step
    assert np.array_equal(a.states.get(), s)
