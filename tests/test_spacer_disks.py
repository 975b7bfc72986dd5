"""Rigid spacer disks (issue 17): the robot description, the robot file, the hole check, and
the disks' mass and rotary inertia in the GVS model against closed forms, finite differences,
energy balance and the independent PyElastica plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tendoscope.errors import InputError
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robot import DiskTendon, Robot, Rod, SpacerDisks, Taper
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.simulation.statics import solve_statics

L, R, E, RHO = 0.3, 0.002, 2e10, 1000.0
EI = E * math.pi * R**4 / 4
M_ROD = RHO * math.pi * R**2 * L


def _rod(E=E, law="linear"):
    return Rod(L, Taper(R, R), E, 0.5, RHO, 0.0, law)


def _tip_disk(m, ja=0.0, jd=0.0):
    return Robot(_rod(), (), disks=SpacerDisks((L,), m, ja, jd, 0.01))


def test_tip_mass_statics_matches_euler_bernoulli():
    """Small deflection under a tip disk's weight plus the rod's own weight:
    ``delta = m g L^3 / 3EI + q L^4 / 8EI`` (geometric nonlinearity < 0.1 % here)."""
    m = 0.01
    mod = GVSModel(_tip_disk(m), "ky=6", Loads(gravity=(0.0, 0.0, -9.81)))
    tip = mod.tip(solve_statics(mod, np.zeros(0), raise_on_fail=True).q)[0]
    delta = m * 9.81 * L**3 / (3 * EI) + M_ROD / L * 9.81 * L**4 / (8 * EI)
    assert 0.005 < delta / L < 0.05
    assert tip[2] == pytest.approx(-delta, rel=2e-3)
    assert mod.mass == pytest.approx(M_ROD + m, rel=1e-12)
    assert float(np.sum(mod.node_mass())) == pytest.approx(M_ROD + m, rel=1e-12)


def test_tip_mass_frequency_matches_closed_form():
    """First bending frequency of a cantilever with a tip mass: the root of
    ``1 + cos b cosh b + (m / m_rod) b (cos b sinh b - sin b cosh b) = 0``,
    ``f = b^2 sqrt(EI / (rho A L^4)) / 2 pi`` (no gravity, rotary inertia neglected)."""
    m = 0.01
    mod = GVSModel(_tip_disk(m), "ky=6")
    s = mod.evaluate(np.zeros(mod.n), np.zeros(mod.n))
    f = math.sqrt(min(np.linalg.eigvals(np.linalg.solve(s.M, s.K)).real)) / (2 * math.pi)
    ratio = m / M_ROD
    b = brentq(lambda b: 1 + math.cos(b) * math.cosh(b)
               + ratio * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b)), 0.1, 1.875)
    f_ref = b**2 * math.sqrt(EI / (M_ROD / L * L**4)) / (2 * math.pi)
    assert f == pytest.approx(f_ref, rel=1e-4)
    # the disk lowers the frequency a lot (the check is not vacuous)
    s0 = GVSModel(Robot(_rod(), ()), "ky=6").evaluate(np.zeros(mod.n), np.zeros(mod.n))
    f0 = math.sqrt(min(np.linalg.eigvals(np.linalg.solve(s0.M, s0.K)).real)) / (2 * math.pi)
    assert f < 0.6 * f0


def test_disk_inertia_is_rigid_body_kinetic_energy():
    """``qd^T M qd / 2`` gains exactly each disk's rigid-body energy
    ``(m |v|^2 + J_ax w_x^2 + J_d (w_y^2 + w_z^2)) / 2``, with the velocities computed by
    finite differences of the disk frames' poses (not from the model's Jacobian)."""
    disks = SpacerDisks((0.1, 0.2, 0.3), (0.004, 0.003, 0.005), (3e-6, 1e-6, 2e-6), (2e-6, 1.5e-6, 1.2e-6), 0.02)
    basis = "tx=1,ky=2,kz=2,ex=1"
    m1 = GVSModel(Robot(_rod(), (), disks=disks), basis)
    m0 = GVSModel(Robot(_rod(), ()), basis, extra_points=disks.X)
    rng = np.random.default_rng(3)
    q, qd = 0.5 * rng.standard_normal(m1.n), rng.standard_normal(m1.n)
    dT = 0.5 * qd @ (m1.evaluate(q, qd).M - m0.evaluate(q, qd).M) @ qd
    h = 1e-6
    (Rp, rp), (Rm, rm) = m1.pose(q + h * qd), m1.pose(q - h * qd)
    R0, _ = m1.pose(q)
    ref = 0.0
    for i, X in enumerate(disks.X):
        k = m1.node_index(X)
        v = (rp[k] - rm[k]) / (2 * h)
        W = R0[k].T @ (Rp[k] - Rm[k]) / (2 * h)          # [w]^ in the disk frame
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        ref += 0.5 * (disks.mass[i] * v @ v + disks.inertia_axial[i] * w[0] ** 2
                      + disks.inertia_diametral[i] * (w[1] ** 2 + w[2] ** 2))
    assert dT == pytest.approx(ref, rel=1e-6)


def test_disk_gravity_is_gradient_of_potential():
    """The gravity load with disks is minus the gradient of the potential ``-sum m_i g . r_i``
    (central differences of :meth:`GVSModel.energy`)."""
    disks = SpacerDisks((0.15, 0.3), (0.006, 0.004), 1e-6, 1e-6, 0.02)
    mod = GVSModel(Robot(_rod(), (), disks=disks), "ky=2,kz=2", Loads(gravity=(0.0, 3.0, -9.81)))
    q = 0.3 * np.random.default_rng(5).standard_normal(mod.n)
    Fg = mod.external(q)[:, 0]
    h = 1e-6
    grad = np.array([(mod.energy(q + h * e, 0 * q)[2] - mod.energy(q - h * e, 0 * q)[2]) / (2 * h)
                     for e in np.eye(mod.n)])
    assert np.allclose(Fg, -grad, rtol=1e-6, atol=1e-9 * np.abs(Fg).max())


def test_energy_is_conserved_with_disks():
    """No damping, no input, the linear law: kinetic + elastic + gravity potential is constant
    along a simulated free motion of a rod with heavy disks (Coriolis terms consistent with
    the mass matrix; a wrong C drifts the energy by far more than the tolerance)."""
    from tendoscope.simulation.simulate import simulate

    disks = SpacerDisks((0.15, 0.3), (0.004, 0.005), (4e-6, 3e-6), (2.5e-6, 2e-6), 0.02)
    rod = Rod(L, Taper(0.004, 0.004), 2e6, 0.5, RHO, 0.0, "linear")
    mod = GVSModel(Robot(rod, (), disks=disks), "tx=1,ky=1,kz=1", Loads(gravity=(0.0, 0.0, -9.81)))
    x0 = np.zeros(2 * mod.n)
    x0[mod.n:] = np.linspace(3.0, -3.0, mod.n)
    res = simulate(mod, 0.4, x0=x0, integrator="rk45", dt_out=0.02, rtol=1e-10, atol=1e-12)
    E = np.array([sum(mod.energy(q, qd)) for q, qd in zip(res.q, res.qdot, strict=True)])
    parts = np.array(mod.energy(res.q[len(E) // 2], res.qdot[len(E) // 2]))
    assert np.ptp(E) < 1e-6 * np.abs(parts).max()
    kin = [mod.energy(q, qd)[0] for q, qd in zip(res.q, res.qdot, strict=True)]
    assert np.ptp(kin) > 0.3 * max(kin)            # the energy really moves between the forms


def test_plant_with_tip_disk_matches_gvs_and_euler_bernoulli():
    """The PyElastica plant lumps the disk on its own (node mass, element inertia): its static
    tip under gravity matches Euler-Bernoulli and the GVS model with the same disk."""
    pytest.importorskip("elastica")
    from tendoscope.plant.rod import ElasticaPlant

    # a soft, thick rod (the plant's explicit time step stays large)
    Lp, r, Ep, rho, m = 0.25, 0.006, 5e7, 1121.0, 0.005
    EIp = Ep * math.pi * r**4 / 4
    rod = Rod(Lp, Taper(r, r), Ep, 0.5, rho, 0.0, "linear")
    rob = Robot(rod, (), disks=SpacerDisks((Lp,), m, 1e-7, 1e-7, 0.01))
    g = (0.0, 0.0, -9.81)
    p = ElasticaPlant(rob, element_length=Lp / 20, law="linear", gravity=g)
    p.relax([])
    q_rod = rho * math.pi * r**2 * 9.81
    delta = m * 9.81 * Lp**3 / (3 * EIp) + q_rod * Lp**4 / (8 * EIp)
    assert 0.02 < delta / Lp < 0.1
    assert p.tip()[2] == pytest.approx(-delta, rel=0.01)
    mod = GVSModel(rob, "ky=6", Loads(gravity=g))
    tip = mod.tip(solve_statics(mod, np.zeros(0), raise_on_fail=True).q)[0]
    assert p.tip()[2] == pytest.approx(tip[2], rel=0.01)
    p0 = ElasticaPlant(Robot(rod, ()), element_length=Lp / 20, law="linear", extra_points=(Lp,))
    assert float(np.sum(p.mass) - np.sum(p0.mass)) == pytest.approx(m, rel=1e-12)


# --------------------------------------------------------------------------- description


def _crl_like(radius=0.045, offset=0.0375):
    X = tuple(0.06 * i for i in range(1, 5))
    t = DiskTendon(X=X, offsets=((offset, 0.0),) * 4, mu=0.0, base_offset=(offset, 0.0))
    rod = Rod(0.24, Taper(R, R), 7.3e9, 0.33, 6450.0, 0.0, "linear")
    return Robot(rod, (t,), name="crl-like",
                 disks=SpacerDisks((0.0, *X), (0.0, 0.008, 0.008, 0.008, 0.012), 8e-6, 4e-6, radius))


def test_hole_checked_against_disk_radius():
    """A 37.5 mm hole on a 2 mm rod is accepted on 45 mm disks (it is refused without them),
    and refused with a one-line message naming the disk radius on 30 mm disks."""
    rob = _crl_like()
    assert rob.disks.n == 5
    with pytest.raises(InputError, match="5 local radii"):
        Robot(rob.rod, rob.tendons)
    with pytest.raises(InputError) as e:
        _crl_like(radius=0.03)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith("tendons[0].offsets[0]") and "disks.radius[1] = 0.03 m at X = 0.06 m" in msg


@pytest.mark.parametrize("kw, field", [
    (dict(X=(0.1, 0.05), radius=0.01), "disks.X"),
    (dict(X=(0.1,), mass=-1.0, radius=0.01), "disks.mass[0]"),
    (dict(X=(0.1, 0.2), mass=(1.0,), radius=0.01), "disks.mass"),
    (dict(X=(0.1,), inertia_axial=3.0, inertia_diametral=1.0, radius=0.01), "disks.inertia_axial[0]"),
    (dict(X=(0.1,), radius=0.0), "disks.radius[0]"),
])
def test_disk_validation(kw, field):
    with pytest.raises(InputError) as e:
        SpacerDisks(**kw)
    assert str(e.value).startswith(field) and "\n" not in str(e.value)


def test_robot_file_round_trip_with_disks():
    rob = _crl_like()
    text = dump_robot(rob)
    assert "[disks]" in text
    back = loads_robot(text, source="crl.toml")
    assert back == rob
    bad = text.replace("radius = 0.045", "radius = 0.02")
    with pytest.raises(InputError, match="crl.toml: tendon\\[0\\]"):
        loads_robot(bad, source="crl.toml")
    with pytest.raises(InputError, match="crl.toml: disks.colour"):
        loads_robot(text.replace("[disks]  # rigid spacer disks", "[disks]\ncolour = 1"), source="crl.toml")
