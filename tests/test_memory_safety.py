"""Every argument is checked before it reaches compiled code (issue 9, item 2).

The second half (``test_every_kernel_*``) calls every numba kernel through the public API
with valid arguments; CI runs this file once more with ``NUMBA_BOUNDSCHECK=1`` (in a fresh
``NUMBA_CACHE_DIR``), so an out-of-bounds index in any kernel fails there instead of
corrupting memory.
"""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.estimation.riccati import solve_filter_are
from tendoscope.estimation.sdc import sdc_form
from tendoscope.estimation.sdre import SDREObserver
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import preset
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import residual_jacobian, solve_statics


@pytest.fixture(scope="module")
def m3():
    return GVSModel(preset("paper-3tendon"), "ky=2", Loads(gravity=(0, 0, -9.81)))


@pytest.mark.parametrize("call", [
    lambda m: m.shape(np.zeros(3), 0),            # the memory corruption
    lambda m: m.shape(np.zeros(3), 1),
    lambda m: m.shape(np.zeros(3), 2.5),
    lambda m: m.shape(np.zeros(3), 10**9),
    lambda m: m.pose(np.zeros(2)),
    lambda m: m.pose(np.zeros((3, 1))),
    lambda m: m.pose([0.0, np.nan, 0.0]),
    lambda m: m.pose(["0", "0", "0"]),
    lambda m: m.pose(np.zeros(3, dtype=complex)),
    lambda m: m.pose(np.array([True, False, True])),
    lambda m: m.pose(None),
    lambda m: m.jacobian(np.zeros(3), np.zeros(4)),
    lambda m: m.tendons(np.full(3, np.inf)),
    lambda m: m.evaluate(np.zeros(3), np.zeros(3), u_e=np.zeros(2)),
    lambda m: m.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(2)),
    lambda m: m.forward_dynamics(np.zeros(3), np.zeros(3), np.full(3, 1e308)),
    lambda m: m.forward_dynamics(np.zeros(3), np.zeros(3), np.full(3, -1e308)),
    lambda m: m.strain(np.zeros(3), [0.0, 1e9]),
    lambda m: m.node_index(float("nan")),
    lambda m: sdc_form(m, np.zeros(5)),
    lambda m: sdc_form(m, np.zeros(6), np.zeros(4)),
    lambda m: solve_statics(m, np.full(3, -1e308)),
    lambda m: solve_statics(m, np.zeros(3), q0=np.zeros(2)),
    lambda m: residual_jacobian(m, np.zeros(3), np.zeros(1)),
    lambda m: SDREObserver(m, substeps="2"),
    lambda m: SDREObserver(m, substeps=2.5),
    lambda m: SDREObserver(m, substeps=10**9),
    lambda m: SDREObserver(m).update(0.0, np.zeros(3), np.full(3, 1e308)),
    lambda m: SDREObserver(m).update(0.0, np.zeros(2), np.zeros(3)),
    lambda m: SDREObserver(m).run(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))),
    lambda m: SDREObserver(m).run(np.zeros(3), np.zeros((2, 3)), np.zeros((3, 3))),
    lambda m: simulate(m, 1.0, x0=np.zeros(5)),
    lambda m: simulate(m, 1.0, u_a=np.full(3, 1e308)),
    lambda m: simulate(m, 1e9, dt_out=0.01),
    lambda m: simulate(m, 1.0, dt_out=1e-9),
], ids=lambda c: None)
def test_bad_arguments_raise_input_error(m3, call):
    with pytest.raises(InputError):
        call(m3)


@pytest.mark.parametrize("call", [
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", n_gauss=2.5),
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", n_gauss="2"),
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", n_gauss=True),
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", n_gauss=100_000),
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", n_gauss=0),
    lambda: GVSModel(None, "ky=2"),
    lambda: GVSModel(preset("paper-3tendon"), 3),
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", loads=(0, 0, -9.81)),
    lambda: GVSModel(preset("paper-3tendon"), "ky=2", extra_points=[1.0]),
    lambda: SDREObserver(None),
    lambda: sdc_form(None, np.zeros(6)),
    lambda: solve_statics(None, np.zeros(3)),
    lambda: simulate(None, 1.0),
    lambda: Loads(gravity=(0, 0, -1e300)),
    lambda: Loads(gravity=(0, 0, -9810)),       # mm/s^2
    lambda: PointLoad(0.1, (0, 0, 1e308)),
    lambda: PointLoad(0.1, (0, 0)),
])
def test_bad_construction_raises_input_error(call):
    with pytest.raises(InputError):
        call()


def test_valid_integer_types_accepted():
    m = GVSModel(preset("paper-1tendon"), "ky=1", n_gauss=np.int64(9))
    assert m.n_gauss == 9
    X, r = m.shape([0.1, 0.0], np.int32(5))
    assert r.shape == (5, 3) and np.isfinite(r).all()
    assert np.allclose(m.pose([0, 0])[1], m.pose(np.zeros(2, dtype=np.float32))[1])


# ---------------------------------------------------------------- every kernel, valid calls


def test_every_kernel_model_and_statics():
    loads = Loads(gravity=(0, 0, -9.81), points=(PointLoad(0.2, (0, 0, -0.1), (0, 0.01, 0)),
                                                 PointLoad(0.1, (0, 0.1, 0), frame="local")))
    for robot, basis in ((preset("paper-3tendon"), "ky=2,kz=1,ex=0,tx=0"), (preset("prototype"), "ky=2,ex=0"),
                         (preset("prototype").with_law("linear"), "ky=2,ex=0")):
        m = GVSModel(robot, basis, loads, extra_points=[0.05])
        q = 0.05 * np.arange(1, m.n + 1)
        qd = 0.1 * np.ones(m.n)
        s = m.evaluate(q, qd)
        assert np.isfinite(s.M).all() and np.isfinite(s.C).all() and np.isfinite(s.Be).all()
        u = -np.ones(m.n_a)
        assert np.isfinite(m.forward_dynamics(q, qd, u)).all()
        assert np.isfinite(m.jacobian(q, qd)[1]).all() and np.isfinite(m.external(q)).all()
        assert np.isfinite(m.shape(q, 7)[1]).all()
        if robot.rod.law == "linear":
            assert np.isfinite(sum(m.energy(q, qd)))
        assert np.isfinite(residual_jacobian(m, q, u)).all()
        assert solve_statics(m, u).converged
        x = np.r_[q, qd]
        a = sdc_form(m, x, u)
        assert np.isfinite(a.A).all()


def test_every_kernel_simulation_and_observer():
    for robot, basis in ((preset("paper-1tendon"), "ky=1,ex=0"), (preset("paper-3tendon"), "ky=2,kz=2,ex=0")):
        m = GVSModel(robot, basis, Loads(gravity=(0, 0, -9.81)))
        u = -np.ones(m.n_a)
        for integ, opts in (("stiff", {}), ("rk45", {}), ("rk4", {"dt": 1e-4})):
            sim = simulate(m, 0.01, u_a=u, integrator=integ, dt_out=0.005, **opts)
            assert sim.success and np.isfinite(sim.q).all()
        obs = SDREObserver(m)
        run = obs.run(sim.t, sim.y_a, sim.u_a)
        assert np.isfinite(run.q).all()
        a = sdc_form(m, np.r_[sim.q[-1], sim.qdot[-1]], u)
        r = solve_filter_are(a.A, a.C, 10 * np.eye(2 * m.n), 0.1 * np.eye(m.n_a), 1.0)
        assert np.isfinite(r.P).all()
