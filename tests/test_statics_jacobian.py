"""The exact statics Jacobians (issue 19): the disk tendons' ``d(Ba u)/dq`` and the external
loads' ``d(Be u_e)/dq`` from one backward pass over the node wrenches
(``model/_wrench_kernels.py``, ``disks.disk_wrench_jacobian``), checked against Richardson
extrapolated central differences of ``Ba(q) u`` and of the static residual (which the
backward pass does not use), with capstan friction, hysteretic friction states, spacer disks
with mass and point loads."""

import numpy as np
import pytest

from tendoscope.model.friction import FrictionStates
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import resolve_robot
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, prototype_robot

RTOL = 1e-6


def fd(fun, q, h=1e-4):
    """Richardson-extrapolated central differences ``(4 D(h/2) - D(h)) / 3`` (error h^4)."""

    def d(hh):
        cols = []
        for i in range(len(q)):
            e = np.zeros(len(q))
            e[i] = hh
            cols.append((fun(q + e) - fun(q - e)) / (2 * hh))
        return np.array(cols).T

    return (4 * d(h / 2) - d(h)) / 3


def bent_state(m, seed=0):
    rng = np.random.default_rng(seed)
    scale = np.array([0.3 if u == "rad" else 3e-3 for u in m.basis.units()])
    return scale * rng.standard_normal(m.n)


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def tendon_force(m, u):
    return lambda q: m.tendons(q)[0] @ u


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_disk_tendon_force_jacobian_capstan(mu):
    """Prototype per-disk basis (the run-time POD snapshot model), bent, capstan friction."""
    m = GVSModel(prototype_robot(mu=mu), "sections=disks:ky=3,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    q = bent_state(m)
    u = np.array([-4.0])
    st = m._disk_models[0].evaluate_full(*m._pose_at(q))
    assert np.all(st.phi > 1e-3)            # every disk wraps (away from the kink at phi = 0)
    J = m.tendon_force_jacobian(q, u)
    assert rel(J, fd(tendon_force(m, u), q)) < RTOL
    # the transmission's own central differences agree too (step 1e-7: looser)
    part = m.transmission.pose_parts[0]
    assert rel(J, part.force_jacobian(q, u, m._pose_at)) < 1e-5


def test_disk_tendon_force_jacobian_hysteretic_states():
    rob = prototype_robot(mu=0.25, friction="hysteretic", presliding=1e-3)
    m = GVSModel(rob, "ky=3,kz=1,ex=1,sz=1")
    fs = FrictionStates(m)
    fs.set(np.random.default_rng(3).uniform(-1.0, 1.0, fs.n))   # mixed sliding directions
    q = bent_state(m, 1)
    u = np.array([-2.5])
    assert rel(m.tendon_force_jacobian(q, u), fd(tendon_force(m, u), q)) < RTOL


def test_static_jacobian_spacer_disks_gravity_and_loads():
    """The shipped CRL robot (four disk tendons, spacer disks with mass) under gravity, a spatial
    tip force and moment and a local-frame load: the whole residual Jacobian, and the loads'
    part (System.load_jacobian, the filters' call of the same backward pass) against
    differences of ``Be(q) u_e``."""
    rob = resolve_robot("crl-tdcr")
    assert rob.disks is not None and rob.disks.total_mass > 0
    L = rob.rod.L
    loads = Loads(gravity=(0.0, 0.0, -9.81),
                  points=(PointLoad(L, (0.3, -0.2, 0.1), (0.01, 0.0, -0.02), "spatial"),
                          PointLoad(0.6 * L, (0.0, 0.2, 0.0), frame="local")))
    m = GVSModel(rob, "ky=2,kz=2,ex=1", loads)
    q = bent_state(m, 2)
    u = -np.array([1.0, 3.0, 0.0, 2.0])
    ue = np.array([1.0, 0.7, -1.3])
    sys_ = m.system
    Js = sys_.static_jacobian(q, u, ue)
    Jf = fd(lambda x: sys_.static_residual(x, u, ue)[0], q)
    assert rel(Js, Jf) < RTOL
    assert rel(sys_.load_jacobian(q, ue), fd(lambda x: m.external(x) @ ue, q)) < RTOL
    # the tendon part alone (its scale is far below K's)
    assert rel(m.tendon_force_jacobian(q, u), fd(tendon_force(m, u), q)) < RTOL


def test_static_jacobian_zero_inputs_is_elastic():
    m = GVSModel(prototype_robot(), "ky=2,ex=1", Loads(gravity=PROTOTYPE_GRAVITY))
    q = bent_state(m)
    J = m.system.static_jacobian(q, np.zeros(1), np.zeros(1))
    np.testing.assert_array_equal(J, m.elastic_force_jacobian(q))
    assert not np.any(m.tendon_force_jacobian(q, np.zeros(1)))


def test_incompressible_elastic_force_matches_stiffness():
    """``K(q) q`` without forming ``K`` (stretch_force) against ``K(q) @ q``."""
    m = GVSModel(prototype_robot(), "sections=disks:ky=3,ex=1")
    assert m.law == "incompressible"
    q = bent_state(m, 4)
    K, _ = m.stiffness(q)
    np.testing.assert_allclose(m.elastic_force(q), K @ q, rtol=0, atol=1e-13 * np.abs(K @ q).max())
