"""The tendon-transmission protocol: continuous and disk-guided tendons behind one interface,
checked against single-tendon models (column bookkeeping) and finite differences of ``Ba u``
(force Jacobian)."""

import numpy as np
import pytest

from tendoscope.model.gvs import GVSModel
from tendoscope.model.robot import DiskTendon, RadialRouting, Robot, Tendon
from tendoscope.model.transmission import ContinuousTendons, DiskTendons, Transmission
from tendoscope.setups.paper import PAPER_ROD

L = PAPER_ROD.L
BASIS = "ky=2,kz=1,ex=0"


def _disk(nd, angle_z, mu):
    X = tuple(L * (i + 1) / nd for i in range(nd))
    return DiskTendon(X, tuple((0.0, angle_z * 0.8 * float(PAPER_ROD.r(x))) for x in X), mu=mu,
                      base_offset=(0.0, angle_z * 0.8 * float(PAPER_ROD.r(0.0))))


TENDONS = (_disk(5, 1.0, 0.0), Tendon(RadialRouting(210.0, 0.9)), _disk(4, -1.0, 0.2))
DISK_X = tuple(x for t in TENDONS if isinstance(t, DiskTendon) for x in t.X)


def _q(n, seed):
    q = np.random.default_rng(seed).normal(size=n) * 0.5
    q[-1] *= 0.02
    return q


def test_parts_implement_the_protocol():
    m = GVSModel(Robot(PAPER_ROD, TENDONS), BASIS)
    kinds = {type(p) for p in m.transmission.parts}
    assert kinds == {ContinuousTendons, DiskTendons}
    for p in m.transmission.parts:
        assert isinstance(p, Transmission)
    assert sorted(c for p in m.transmission.parts for c in p.columns) == [0, 1, 2]
    assert m.transmission.uses_pose


def test_mixed_columns_match_single_tendon_models():
    """Each column of the mixed robot's Ba / y_a equals the one-tendon robot's on the same grid."""
    m = GVSModel(Robot(PAPER_ROD, TENDONS), BASIS)
    q, qd = _q(m.n, 1), _q(m.n, 2)
    Ba, ya = m.tendons(q)
    s = m.evaluate(q, qd)
    np.testing.assert_allclose(s.Ba, Ba, rtol=0, atol=1e-15)
    for k, t in enumerate(TENDONS):
        mk = GVSModel(Robot(PAPER_ROD, (t,)), BASIS, extra_points=DISK_X)
        np.testing.assert_array_equal(mk.X, m.X)
        Bk, yk = mk.tendons(q)
        np.testing.assert_allclose(Ba[:, k], Bk[:, 0], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(ya[k], yk[0], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("seed", [3, 4])
def test_force_jacobian_matches_finite_differences(seed):
    m = GVSModel(Robot(PAPER_ROD, TENDONS), BASIS)
    q = _q(m.n, seed)
    u = np.array([-2.0, -1.5, -3.0])
    Jt = m.tendon_force_jacobian(q, u)
    h = 1e-5
    fd = np.zeros((m.n, m.n))
    for i in range(m.n):
        e = np.zeros(m.n)
        e[i] = h
        fd[:, i] = (m.tendons(q + e)[0] @ u - m.tendons(q - e)[0] @ u) / (2 * h)
    assert np.abs(Jt - fd).max() <= 1e-6 * np.abs(fd).max()
    assert np.abs(fd).max() > 1e-3  # a real, non-zero tendon stiffness
    # linear in u: the continuous tendon alone gives its share
    u1 = np.array([0.0, -1.5, 0.0])
    part = m.transmission.continuous.force_jacobian(q, u1[[1]])
    np.testing.assert_allclose(m.tendon_force_jacobian(q, u1), part, rtol=1e-12, atol=1e-15)
