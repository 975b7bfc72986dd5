"""Simulation: energy balance (conservative without damping, decaying with it), and
agreement of the integrators on the stiff GVS model."""

import numpy as np

from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robot import Robot, Rod
from tendoscope.setups import preset
from tendoscope.simulation.inputs import Waveform, parse_input
from tendoscope.simulation.simulate import simulate


def total_energy(m, sim):
    return np.array([sum(m.energy(q, qd)) for q, qd in zip(sim.q, sim.qdot, strict=True)])


def test_energy_conserved_without_damping():
    rod = preset("paper-1tendon").rod
    rob = Robot(Rod(rod.L, rod.radius, rod.E, rod.nu, rod.rho, eta=0.0, law="linear"), ())  # energy: linear law
    m = GVSModel(rob, "ky=2,kz=1,ex=0", Loads(gravity=(0.0, 0.0, -9.81)))
    x0 = np.zeros(2 * m.n)
    x0[0], x0[3] = 0.6, 0.4  # released from a bent shape: large swinging motion in 3D
    sim = simulate(m, 0.5, x0=x0, rtol=1e-10, atol=1e-12, dt_out=0.005)
    E = total_energy(m, sim)
    swing = np.ptp([m.energy(q, qd)[0] for q, qd in zip(sim.q, sim.qdot, strict=True)])
    assert swing > 1e-3  # kinetic energy really changes
    assert np.ptp(E) < 1e-6 * swing


def test_energy_decays_with_damping():
    m = GVSModel(preset("paper-1tendon").with_law("linear"), "ky=2,ex=0", Loads(gravity=(0.0, 0.0, -9.81)))
    x0 = np.zeros(2 * m.n)
    x0[0] = 0.6
    sim = simulate(m, 0.3, x0=x0, rtol=1e-10, atol=1e-12, dt_out=0.0005)
    E = total_energy(m, sim)
    assert np.all(np.diff(E) <= 1e-12 * abs(E).max())
    # energy balance: E(t) - E(0) = -int qd^T D qd dt (no input; gravity is in E)
    diss = np.array([qd @ m.D @ qd for qd in sim.qdot])
    lost = np.concatenate([[0.0], np.cumsum(0.5 * (diss[1:] + diss[:-1]) * np.diff(sim.t))])
    assert E[-1] < E[0] - 0.5 * (E[0] - E.min())
    assert np.abs((E - E[0]) + lost).max() < 1e-3 * lost[-1]


def test_integrators_agree_on_stiff_model():
    m = GVSModel(preset("paper-1tendon"), "ky=2,ex=1", Loads(gravity=(0.0, 0.0, -9.81)))
    w = Waveform("sine", 1, 7.0, 5.0)
    ref = simulate(m, 0.3, w, integrator="stiff", rtol=1e-10, atol=1e-12)
    for name, opts in (("stiff", {"rtol": 1e-5, "atol": 1e-8}), ("rk45", {"rtol": 1e-6, "atol": 1e-9}),
                       ("rk4", {"dt": 2e-5})):
        s = simulate(m, 0.3, w, integrator=name, **opts)
        assert s.success
        assert np.abs(s.tip - ref.tip).max() < 1e-5, name


def test_tendon_pull_lifts_tip_toward_tendon():
    m = GVSModel(preset("paper-3tendon"), "ky=1,kz=1,ex=0")
    s = simulate(m, 0.5, parse_input("constant:amp=2,tendon=1", 3))
    assert s.tip[-1, 2] > 0.02 and abs(s.tip[-1, 1]) < 1e-9
    assert s.y_a[-1, 0] < 0 and s.y_a[-1, 1] > 0  # pulled tendon shortens, the others lengthen
