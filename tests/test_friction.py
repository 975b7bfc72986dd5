"""Friction that follows the sliding direction (issue 18, :mod:`tendoscope.model.friction`),
checked against what its code does not compute: the capstan kernels (s = 1), closed-form
tensions (s = -1), numerical integration of the Dahl rate, finite differences of the distal
lengths, the power identity of the disks with states, the independent plant."""

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.model.friction import (
    FrictionStates,
    dahl_rate,
    dahl_update,
    dissipation,
    distal_lengths,
    tension_profile,
)
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robot import DiskTendon, Robot
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.setups.paper import PAPER_ROD
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot
from tendoscope.simulation.friction_statics import solve_statics_path
from tendoscope.simulation.statics import solve_statics

L = PAPER_ROD.L
BASIS = "ky=2,kz=1,ex=0"
RNG = np.random.default_rng(18)


def tendon(nd=8, mu=0.2, friction="hysteretic", presliding=1e-3):
    X = tuple(L * (i + 1) / nd for i in range(nd))
    offs = tuple((0.0, 0.9 * float(PAPER_ROD.r(x))) for x in X)
    return DiskTendon(X, offs, mu=mu, base_offset=(0.0, 0.9 * float(PAPER_ROD.r(0.0))),
                      friction=friction, presliding=presliding)


def model(**kw):
    return GVSModel(Robot(PAPER_ROD, (tendon(**kw),)), BASIS)


def rand_q(n):
    q = RNG.normal(size=n) * 0.4
    q[-1] = RNG.normal() * 0.01
    return q


# --------------------------------------------------------------------------- the law


def test_states_one_reproduce_capstan_exactly():
    mh, mc = model(), model(friction="capstan", presliding=0.0)
    assert FrictionStates(mh).n == 7 and FrictionStates(mc).n == 0
    for _ in range(3):
        q = rand_q(mh.n)
        Bh, yh = mh.tendons(q)
        Bc, yc = mc.tendons(q)
        assert np.array_equal(Bh, Bc) and np.array_equal(yh, yc)
        st = mh._disk_models[0].evaluate_full(*mh._pose_at(q), T=2.0)
        assert np.array_equal(st.tension, tension_profile(2.0, st.phi, 0.2))


def test_states_enter_the_tensions_and_ba():
    m = model()
    fs = FrictionStates(m)
    q = rand_q(m.n)
    fs.set(-np.ones(fs.n))
    st = m._disk_models[0].evaluate_full(*m._pose_at(q), T=2.0)
    # sliding out everywhere: the tension rises toward the anchor (closed form)
    assert np.allclose(st.tension, 2.0 * np.exp(0.2 * np.concatenate([[0.0], np.cumsum(st.phi)])), rtol=1e-14)
    s = RNG.uniform(-1, 1, fs.n)
    fs.set(s)
    st = m._disk_models[0].evaluate_full(*m._pose_at(q), T=1.0)
    B, _ = m.tendons(q)
    assert np.allclose(B[:, 0], st.Ba, rtol=1e-12, atol=1e-14)   # compiled kernel = numpy
    assert np.allclose(st.tension[1:] / st.tension[:-1], np.exp(-0.2 * s * st.phi), rtol=1e-13)
    with pytest.raises(InputError):
        fs.set(np.full(fs.n, 1.5))


def test_dahl_update_is_the_exact_integral_of_its_rate():
    delta = 0.5e-3
    for s0, dsig in ((1.0, -2e-3), (-0.3, 0.7e-3), (0.9, 0.0), (-1.0, -1e-3)):
        # RK4 on ds/dsigma = (sgn - s)/delta (the rate with w = d sigma/dt = const)
        s, n = s0, 2000
        h = dsig / n
        w = float(np.sign(dsig))     # speed w = sgn over |dsig| seconds
        f = lambda s, w=w: dahl_rate(s, w, delta)  # noqa: E731
        for _ in range(n):
            k1 = f(s)
            k2 = f(s + 0.5 * abs(h) * k1)
            k3 = f(s + 0.5 * abs(h) * k2)
            k4 = f(s + abs(h) * k3)
            s = s + abs(h) * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        assert float(dahl_update(s0, dsig, delta)) == pytest.approx(float(s), abs=1e-12)
    # rate independent (a path split in two gives the same state), no creep, bounded
    a = dahl_update(dahl_update(0.2, 3e-4, delta), 5e-4, delta)
    assert float(a) == pytest.approx(float(dahl_update(0.2, 8e-4, delta)), abs=1e-15)
    assert float(dahl_update(0.37, 0.0, delta)) == 0.37
    big = dahl_update(np.array([0.5, -0.5]), np.array([1.0, -1.0]), delta)
    assert np.all(np.abs(big) <= 1.0) and big[0] == 1.0 and big[1] == -1.0


def test_distal_lengths_and_their_jacobian():
    m = model()
    fs = FrictionStates(m)
    q, dq = rand_q(m.n), rand_q(m.n)
    P = m._disk_models[0].contacts(*m._pose_at(q)[:2])
    Lh = distal_lengths(P)
    assert Lh[0] == pytest.approx(sum(np.linalg.norm(P[j + 1] - P[j]) for j in range(1, len(P) - 1)))
    h = 1e-6
    fd = (fs.distal(q + h * dq) - fs.distal(q - h * dq)) / (2 * h)
    assert np.allclose(fs.distal_jacobian(q) @ dq, fd, rtol=1e-6, atol=1e-9)
    R, r, _ = m._pose_at(q)
    assert np.allclose(fs.distal_at(R, r), Lh, rtol=1e-14)       # compiled = numpy
    s0 = RNG.uniform(-1, 1, fs.n)
    fs.set(s0)
    L1 = fs.distal(q + 0.01 * dq)
    assert np.allclose(fs.step(Lh, L1), dahl_update(s0, Lh - L1, fs.delta), atol=1e-15)


def test_power_identity_with_states_and_dissipation_in_both_directions():
    """T (-dy_a/dt) - (Ba u_a)^T qdot = sum (T_{i-1} - T_i) w_i with any states; once the
    states follow the sliding (s = sgn w), the friction power is >= 0 loading and unloading."""
    m = model(mu=0.3)
    fs = FrictionStates(m)
    T = 2.0
    dm = m._disk_models[0]
    for _ in range(3):
        q, qd = rand_q(m.n), rand_q(m.n)
        h = 1e-6
        w = -(fs.distal(q + h * qd) - fs.distal(q - h * qd)) / (2 * h)
        ya = lambda x: m.tendons(x)[1][0]  # noqa: E731
        P_act = T * -(ya(q + h * qd) - ya(q - h * qd)) / (2 * h)
        for s in (RNG.uniform(-1, 1, fs.n), np.sign(w), -np.sign(w)):
            fs.set(s)
            st = dm.evaluate_full(*m._pose_at(q), T=T)
            P_rod = float((st.Ba * -T) @ qd)
            P_fric = float(np.sum((st.tension[:-1] - st.tension[1:]) * w))
            assert abs(P_act - P_rod - P_fric) < 1e-7 * max(abs(P_act), abs(P_rod))
            D = dissipation(st.tension[:-1], st.phi, 0.3, s, w)
            assert np.all(D >= 0)
            if np.array_equal(s, np.sign(w)):   # gross sliding: all of it is dissipated
                assert P_fric > 0 and np.allclose(D, (st.tension[:-1] - st.tension[1:]) * w)
            elif np.array_equal(s, -np.sign(w)):
                assert P_fric < 0                  # the one-directional law's failure mode


def test_robot_file_and_validation():
    rob = prototype_robot(friction="hysteretic", presliding=PROTOTYPE_PRESLIDING)
    text = dump_robot(rob)
    assert 'friction = "hysteretic"' in text and "presliding = 0.0005" in text
    back = loads_robot(text)
    assert back.tendons[0].friction == "hysteretic" and back.tendons[0].presliding == 5e-4
    assert "friction =" not in dump_robot(prototype_robot())   # capstan files unchanged
    bad = (('friction = "dahl"', "tendon[0].friction"),
           ('friction = "hysteretic"\npresliding = 0', "tendon[0].presliding"),
           ('friction = "hysteretic"', "tendon[0].presliding"),
           ("presliding = 0.001", "tendon[0].presliding"),
           ('friction = "hysteretic"\npresliding = -1e-3', "tendon[0].presliding"))
    base = dump_robot(prototype_robot())
    for extra, field in bad:
        with pytest.raises(InputError, match=field.replace("[", r"\[").replace("]", r"\]")) as e:
            loads_robot(base + extra + "\n")
        assert "\n" not in str(e.value)


# --------------------------------------------------------------------------- statics


def test_path_statics_hysteresis_and_capstan_loading_branch():
    """Loading from the capstan state keeps s = 1 (the tendon slides in everywhere), so the
    loading branch is the capstan equilibrium; unloading flips the states and leaves the rod
    more bent at the same tension (the friction now holds the tendon in)."""
    rob = prototype_robot(n_disks=5, friction="hysteretic", presliding=PROTOTYPE_PRESLIDING)
    g = Loads(gravity=PROTOTYPE_GRAVITY)
    m = GVSModel(rob, "ky=3,ex=0", g)
    T = np.array([1.5, 3.0, 1.5, 0.0])
    res = solve_statics_path(m, -T[:, None], max_slide=4 * PROTOTYPE_PRESLIDING)
    assert res.converged
    mc = GVSModel(prototype_robot(n_disks=5), "ky=3,ex=0", g)
    for k in (0, 1):
        qc = solve_statics(mc, [-T[k]]).q
        assert np.allclose(res.q[k], qc, atol=1e-8)
        assert np.all(res.s[k] == 1.0)
    assert np.all(res.s[2] < 0)                                 # slid out: reversed
    y = lambda q: m.tendons(q)[1][0]  # noqa: E731
    assert y(res.q[2]) < y(res.q[0]) - 2e-3                      # more reeled in unloading
    tip_gap = np.linalg.norm(m.tip(res.q[2])[0] - m.tip(res.q[0])[0])
    assert tip_gap > 5e-3
    # back at zero tension the states do not matter: the gravity equilibrium again
    q0 = solve_statics(mc, [0.0]).q
    assert np.allclose(res.q[3], q0, atol=1e-8)


# --------------------------------------------------------------------------- dynamics


def test_hysteretic_dynamics_wrapper():
    """[q; qdot] part = the model's dynamics at the states; s' = Dahl rate of the sliding
    speed, here checked against finite differences of the distal lengths along qdot."""
    from tendoscope.simulation.friction_dynamics import HystereticSystem

    m = model()
    hs = HystereticSystem(m.system)
    q, qd = rand_q(m.n), rand_q(m.n)
    s = RNG.uniform(-1, 1, hs.n_s)
    x = hs.initial(q, qd, s)
    xd = hs.dynamics(0.0, x, [-1.0])
    assert np.allclose(xd[:2 * m.n], m.system.dynamics(0.0, x[:2 * m.n], [-1.0]), rtol=1e-12)
    h = 1e-6
    w = -(hs.states.distal(q + h * qd) - hs.states.distal(q - h * qd)) / (2 * h)
    assert np.allclose(xd[2 * m.n:], (w - np.abs(w) * s) / 1e-3, rtol=1e-6, atol=1e-6)


# --------------------------------------------------------------------------- plant


def test_plant_state_update_matches_the_model_law():
    """The plant's compiled update (its own code) on two sets of contact points gives the
    model's distal lengths + exact Dahl update."""
    from tendoscope.plant.friction import update_states

    nd, delta = 6, 5e-4
    P0 = np.cumsum(RNG.normal(size=(nd + 1, 3)) * 0.02, axis=0)
    P1 = P0 + RNG.normal(size=P0.shape) * 1e-3
    s0 = RNG.uniform(-1, 1, nd)
    s, Lp = s0.copy(), np.full(nd, np.nan)
    update_states(P0, nd, delta, s, Lp)
    assert np.array_equal(s, s0)                     # first call only measures
    update_states(P1, nd, delta, s, Lp)
    want = dahl_update(s0[:-1], distal_lengths(P0) - distal_lengths(P1), delta)
    assert np.allclose(s[:-1], want, rtol=0, atol=1e-14)
    assert np.allclose(Lp[:-1], distal_lengths(P1), rtol=1e-14)


def test_plant_unloading_reverses_friction():
    """Independent plant (10 elements): pulled to 2 N then let back to 1 N, its own friction
    states turn negative and the tendon stays reeled in further than the same protocol with
    the capstan law (which cancels the lag of the finite-speed protocol)."""
    from tendoscope.plant.friction import quasi_static_sweep
    from tendoscope.plant.rod import ElasticaPlant

    ys = {}
    for fr, pre in (("hysteretic", PROTOTYPE_PRESLIDING), ("capstan", 0.0)):
        rob = prototype_robot(friction=fr, presliding=pre)
        p = ElasticaPlant(rob, element_length=rob.rod.L / 10, gravity=PROTOTYPE_GRAVITY)
        p.relax([0.0])
        _, y, _ = quasi_static_sweep(p, [[2.0], [1.0]], ramp_time=0.3, hold_time=0.3,
                                     vdamp=p.relaxation_damping())
        ys[fr] = y[-1, 0]
        if fr == "hysteretic":
            assert np.all(p.friction_states(0)[:5] < -0.5)
        else:
            assert np.all(p.friction_states(0) == 1.0)
    assert ys["hysteretic"] < ys["capstan"] - 2.5e-4   # measured: 0.45 mm


def test_plant_start_up_loads_a_hysteretic_bench_from_rest():
    """Recording start-up of a hysteretic plant at 2 N (10 elements): loaded from rest (ramp,
    then the damped relaxation only), it settles, every disk's state ends on the loading side,
    and the equilibrium is the capstan plant's (the hysteretic law with s = +1 is the capstan
    law), which a plain relax reaches. The relaxation's damped attempt restarts from its own
    start, so a fluttering undamped attempt cannot leave it a wild state."""
    from tendoscope.plant.recordings import start_up
    from tendoscope.plant.rod import ElasticaPlant

    tips = {}
    for fr, pre in (("hysteretic", PROTOTYPE_PRESLIDING), ("capstan", 0.0)):
        rob = prototype_robot(friction=fr, presliding=pre)
        p = ElasticaPlant(rob, element_length=rob.rod.L / 10, gravity=PROTOTYPE_GRAVITY)
        start_up(p, np.array([2.0]))
        assert float(np.max(np.abs(p.v))) < 1e-6
        tips[fr] = p.tip()
        if fr == "hysteretic":
            s = p.friction_states(0)
            assert np.all(s > 0.0), s
    assert np.linalg.norm(tips["hysteretic"] - tips["capstan"]) < 1e-3, tips
