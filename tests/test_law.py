"""The incompressible constitutive law (``[rod] law = "incompressible"``, docs/constitutive-law.md).

Independent references: a closed form solved by hand (uniform rod, straight tendon: constant
compression and curvature with the stretch-scaled stiffness), central finite differences of
the elastic force and of the statics residual, the small-strain limit (the linear law to
O(eps)), and the dynamics written out from the model terms for the SDC factorisation."""

import dataclasses

import numpy as np
import pytest

from tendoscope.errors import InputError, TendoscopeError
from tendoscope.model.gvs import GVSModel
from tendoscope.model.robot import DiskTendon, RadialRouting, Robot, Rod, Taper, Tendon
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.setups.paper import PAPER_ROD
from tendoscope.simulation.statics import solve_statics

L = PAPER_ROD.L
BASIS = "ky=2,kz=1,ex=1"


def _law(robot, law):
    return dataclasses.replace(robot, rod=dataclasses.replace(robot.rod, law=law))


def _robots(law="incompressible"):
    X = tuple(L * (i + 1) / 5 for i in range(5))
    disk = DiskTendon(X, tuple((0.0, 0.8 * float(PAPER_ROD.r(x))) for x in X), mu=0.1,
                      base_offset=(0.0, 0.8 * float(PAPER_ROD.r(0.0))))
    cont = (Tendon(RadialRouting(90.0)), Tendon(RadialRouting(210.0)))
    rod = dataclasses.replace(PAPER_ROD, law=law)
    return {"continuous": Robot(rod, cont), "mixed": Robot(rod, (disk, cont[1]))}


def _state(m, scale=0.3, seed=3):
    """A random bent, stretched state (axial strain a few % to ~15 % at the Gauss points)."""
    rng = np.random.default_rng(seed)
    units = np.array(m.basis.units())
    return rng.normal(size=m.n) * scale * np.where(units == "rad", 1.0, 0.3)


def test_robot_file_round_trip_show_and_validation():
    rob = _robots()["continuous"]
    text = dump_robot(rob)
    assert 'law = "incompressible"' in text
    assert loads_robot(text) == rob
    assert loads_robot(text.replace('law = "incompressible"', "")).rod.law == "incompressible"  # default
    assert loads_robot(text.replace('law = "incompressible"', 'law = "linear"')).rod.law == "linear"
    with pytest.raises(InputError, match="rod.law"):
        loads_robot(text.replace('law = "incompressible"', 'law = "neo-hookean"'))
    with pytest.raises(InputError, match="rod.law"):
        dataclasses.replace(PAPER_ROD, law="hyper")
    from tendoscope.cli.statics import describe_robot

    assert "law = incompressible" in describe_robot(rob)


def test_closed_form_uniform_rod_straight_tendon():
    """Uniform rod, one straight tendon at offset d (+z), tension T, constant modes ky, ex.
    Hand solution: the tendon stays parallel to the centre line (t = x), so at every section
    the rod carries the compression T and the moment T d. With N = EA (e - 1)/e and
    M = EI k / e^3: e = EA / (EA + T) and k_y = -T d e^3 / (EI) (pulling at +z bends toward +z);
    the centre line is an arc of radius e/|k| over the rest length L. The linear law gives
    e = 1 - T/(EA), k_y = -T d/(EI): 10 % different here."""
    r, d, Lr, E, T = 0.004, 0.0005, 0.25, 2e6, 10.0
    rob = Robot(Rod(Lr, Taper(r, r), E, 0.5, 1000.0, law="incompressible"),
                (Tendon(RadialRouting(90.0, d / r)),))
    m = GVSModel(rob, "ky=0,ex=0")
    res = solve_statics(m, [-T])
    assert res.converged
    A, I = np.pi * r**2, np.pi * r**4 / 4
    e = E * A / (E * A + T)
    k = -T * d * e**3 / (E * I)
    xi = m.strain(res.q, np.linspace(0, Lr, 5))
    np.testing.assert_allclose(xi[:, 3], e, rtol=1e-10)
    np.testing.assert_allclose(xi[:, 1], k, rtol=1e-10)
    tip = m.tip(res.q)[0]
    rho = e / abs(k)
    np.testing.assert_allclose(tip, [rho * np.sin(abs(k) * Lr), 0.0, rho * (1 - np.cos(abs(k) * Lr))],
                               atol=1e-9)
    # the linear law on the same robot: the hand solution without the stretch factors
    ml = GVSModel(_law(rob, "linear"), "ky=0,ex=0")
    xl = ml.strain(solve_statics(ml, [-T]).q, np.array([0.1]))[0]
    np.testing.assert_allclose([xl[3], xl[1]], [1 - T / (E * A), -T * d / (E * I)], rtol=1e-10)


def test_small_strain_limit_is_the_linear_law():
    rob = _robots()["continuous"]
    m, ml = GVSModel(rob, BASIS), GVSModel(_law(rob, "linear"), BASIS)
    K0, D0 = m.stiffness(np.zeros(m.n))
    np.testing.assert_allclose(K0, ml.K, rtol=1e-13, atol=1e-13 * abs(ml.K).max())
    np.testing.assert_allclose(D0, ml.D, rtol=1e-13, atol=1e-13 * abs(ml.D).max())
    q = _state(m)
    rel = []
    for eps in (1e-2, 1e-3, 1e-4):
        f, fl = m.elastic_force(eps * q), ml.elastic_force(eps * q)
        rel.append(np.linalg.norm(f - fl) / np.linalg.norm(fl))
    # the difference is O(eps^2), relative O(eps): each decade of eps gives a decade less
    assert rel[0] < 0.05
    assert 7 < rel[0] / rel[1] < 13 and 7 < rel[1] / rel[2] < 13


def test_stiffness_follows_the_stretch_at_a_gauss_point():
    """One stretched state with a uniform axial strain: every section factor is known by hand
    (1/e on stretch/shear, 1/e^3 on bending/torsion), so K(q) is the rest K with the E A
    and G A parts over e and the E I, G J parts over e^3."""
    rob = _robots()["continuous"]
    m = GVSModel(rob, "tx=0,ky=1,kz=0,ex=0,sy=0,sz=0")
    names = m.basis.labels()
    q = np.zeros(m.n)
    q[names.index("ex0")] = 0.2
    e = 1.2
    K, _ = m.stiffness(q)
    Kl = GVSModel(_law(rob, "linear"), m.basis).K
    ang = [k for k, s in enumerate(names) if s[0] in "tk"]
    lin = [k for k, s in enumerate(names) if s[0] in "es"]
    assert len(ang) == 4 and len(lin) == 3
    np.testing.assert_allclose(K[np.ix_(ang, ang)], Kl[np.ix_(ang, ang)] / e**3, rtol=1e-12)
    np.testing.assert_allclose(K[np.ix_(lin, lin)], Kl[np.ix_(lin, lin)] / e, rtol=1e-12)


def test_elastic_force_jacobian_matches_finite_differences():
    m = GVSModel(_robots()["continuous"], "ky=3,kz=2,ex=2,sy=1")
    q = _state(m, 0.4)
    Jf = m.elastic_force_jacobian(q)
    h = 1e-7
    fd = np.zeros_like(Jf)
    for i in range(m.n):
        e = np.zeros(m.n)
        e[i] = h
        fd[:, i] = (m.elastic_force(q + e) - m.elastic_force(q - e)) / (2 * h)
    assert np.abs(Jf - fd).max() <= 1e-6 * np.abs(fd).max()
    assert np.abs(Jf - m.stiffness(q)[0]).max() > 1e-2 * np.abs(fd).max()  # dK/dq q matters


@pytest.mark.parametrize("kind", ["continuous", "mixed"])
def test_static_jacobian_and_statics(kind):
    m = GVSModel(_robots()[kind], BASIS)
    sys_ = m.system
    u = np.array([-4.0, -1.5])
    q = _state(m)
    Jr = sys_.static_jacobian(q, u)
    h = 1e-6
    fd = np.zeros_like(Jr)
    for i in range(m.n):
        e = np.zeros(m.n)
        e[i] = h
        fd[:, i] = (sys_.static_residual(q + e, u)[0] - sys_.static_residual(q - e, u)[0]) / (2 * h)
    assert np.abs(Jr - fd).max() <= 1e-5 * np.abs(fd).max()
    st = solve_statics(m, u)
    assert st.converged
    x = np.concatenate([st.q, np.zeros(m.n)])
    assert np.abs(sys_.dynamics(0.0, x, u)).max() < 1e-6 * np.abs(m.elastic_force(st.q)).max()


@pytest.mark.parametrize("kind", ["continuous", "mixed"])
def test_dynamics_and_sdc_use_the_stretch_stiffness(kind):
    """qdd = M^-1 (Ba u + F - (C + D(q)) qd - K(q) q) written out from the model terms, and
    A(x) x + B u reproduces it (K(q), D(q) in place of K, D is a valid SDC factorisation)."""
    rob = dataclasses.replace(_robots()[kind], rod=dataclasses.replace(_robots()[kind].rod, eta=3.3e3))
    m = GVSModel(rob, BASIS)
    q = _state(m)
    qd = np.random.default_rng(5).normal(size=m.n)
    x = np.concatenate([q, qd])
    u = np.array([-2.0, -0.5])
    s = m.evaluate(q, qd)
    K, D = m.stiffness(q)
    assert np.array_equal(s.K, K) and np.array_equal(s.D, D)
    assert np.abs(K - m.K).max() > 1e-2 * np.abs(m.K).max()
    qdd = np.linalg.solve(s.M, s.Ba @ u + s.F - (s.C + D) @ qd - K @ q)
    f = m.system.dynamics(0.0, x, u)
    np.testing.assert_allclose(f[m.n:], qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())
    sd = m.system.sdc(x, u)
    np.testing.assert_allclose(sd.A @ x + sd.drift, f, rtol=1e-9, atol=1e-9 * np.abs(f).max())


def test_linear_law_unchanged_and_energy_only_for_it():
    rob = _robots()["continuous"]
    ml = GVSModel(_law(rob, "linear"), BASIS)
    q = _state(ml)
    K, D = ml.stiffness(q)
    assert K is ml.K and D is ml.D
    assert ml.elastic_force_jacobian(q) is ml.K
    np.testing.assert_array_equal(ml.elastic_force(q), ml.K @ q)
    m = GVSModel(rob, BASIS)
    with pytest.raises(TendoscopeError, match="no elastic potential"):
        m.energy(q, np.zeros(m.n))
    with pytest.raises(InputError, match="stretch"):
        qbad = np.zeros(m.n)
        qbad[m.basis.labels().index("ex0")] = -1.0
        m.stiffness(qbad)


def test_incompressible_model_matches_the_pyelastica_plant():
    """Against the independent plant (PyElastica, native law n/e, m/e^3; tip positions from
    benchmarks/law_study.py, stored in tests/data/law/plant_tips.json): paper-3tendon, tendon 1
    pulled, gravity -z. The matched law is within 1 mm of the plant; the linear law is
    not (it bends ~4 mm further at 3 N)."""
    import json
    from pathlib import Path

    from tendoscope.model.gvs import Loads
    from tendoscope.setups import preset

    ref = json.loads((Path(__file__).parent / "data" / "law" / "plant_tips.json").read_text())
    rob = preset(ref["robot"])
    err = {}
    for law in ("linear", "incompressible"):
        m = GVSModel(_law(rob, law), ref["basis"], Loads(gravity=tuple(ref["gravity_m_s2"])))
        q = None
        err[law] = []
        for T, tip in zip(ref["tensions_N"], ref["plant_native_tip_m"], strict=True):
            st = solve_statics(m, [-T, 0.0, 0.0], q0=q)
            assert st.converged
            q = st.q
            err[law].append(float(np.linalg.norm(m.tip(q)[0] - tip)))
    assert max(err["incompressible"]) < 1e-3
    assert err["linear"][1] > 3e-3 and err["linear"][2] > 3e-3
