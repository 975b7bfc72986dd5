"""The compiled load stiffness d(Be(q) u_e)/dq (``System.load_jacobian``: the backward pass
of ``tendoscope.model._wrench_kernels`` over the loads' node wrenches) against Richardson-extrapolated central differences of the
external generalised force, on bases with every kind of mode (bending, torsion, elongation,
shear), at bent, twisted and stretched states. The tolerance is tight (1e-8 of the largest
entry): a dropped second-order term of the Magnus step (size c h^2) would be about 1e-6."""

import numpy as np
import pytest

from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import RadialRouting, Robot, SpacerDisks, Tendon
from tendoscope.setups.paper import PAPER_ROD


def _fd(m, q, ue, h):
    out = np.empty((m.n, m.n))
    for i in range(m.n):
        e = np.zeros(m.n)
        e[i] = h
        out[:, i] = (m.external(q + e) @ ue - m.external(q - e) @ ue) / (2 * h)
    return out


@pytest.mark.parametrize("basis", ["ky=2,kz=2,tx=0,ex=0", "ky=3,kz=1,tx=1,ex=1,sy=0,sz=0"])
def test_load_stiffness_matches_extrapolated_differences(basis):
    L = PAPER_ROD.L
    robot = Robot(PAPER_ROD, (Tendon(RadialRouting(90.0)), Tendon(RadialRouting(210.0))),
                  disks=SpacerDisks((0.4 * L, 0.8 * L), (0.02, 0.03), 1e-6, 1e-6, 0.02))
    loads = Loads((0.0, 0.0, -9.81), (PointLoad(L, (0.3, -0.7, 0.5), (0.01, 0.02, -0.015)),
                                      PointLoad(0.5 * L, (0.2, 0.4, -0.1), frame="local")))
    m = GVSModel(robot, basis, loads)
    rng = np.random.default_rng(5)
    q = 2.0 * rng.standard_normal(m.n)
    ue = np.array([1.7, 0.8, -1.3])
    Jl = m.system.load_jacobian(q, ue)
    ref = (4.0 * _fd(m, q, ue, 5e-5) - _fd(m, q, ue, 1e-4)) / 3.0
    assert np.abs(ref).max() > 1e-3
    np.testing.assert_allclose(Jl, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


@pytest.mark.parametrize("basis", ["ky=3,kz=1,tx=1,ex=1,sy=0,sz=0", "sections=3:ky=1,kz=1,tx=0,ex=0,sy=0"])
def test_wrench_stiffness_of_given_node_wrenches(basis):
    """The backward pass itself (``wrench_stiffness``) on node wrenches that depend on ``q``
    only as given, ``F_k(q) = F0_k + G_k q`` (``dF = G``): ``d(sum_k J_k^T F_k)/dq`` against
    Richardson-extrapolated central differences of ``sum_k J_k(q)^T F_k(q)`` with ``J`` from
    the forward kinematics (which the backward pass does not call). A sectioned basis takes
    the pass's active-coordinate path."""
    from tendoscope.model._kernels import kinematics
    from tendoscope.model._wrench_kernels import wrench_stiffness

    m = GVSModel(Robot(PAPER_ROD, (Tendon(RadialRouting(90.0)),)), basis, Loads())
    g = m._grid
    n, N = m.n, m.N
    rng = np.random.default_rng(11)
    q = 1.5 * rng.standard_normal(n)
    F0 = rng.standard_normal((N, 6))
    G = rng.standard_normal((N, 6, n))

    def Q(q):
        R, r, J, Jd = np.empty((N, 3, 3)), np.empty((N, 3)), np.empty((N, 6, n)), np.empty((N, 6, n))
        kinematics(q, np.zeros(n), g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, R, r, J, Jd, True, False)
        return np.einsum("kia,ki->a", J, F0 + G @ q)

    def fd(h):
        return np.array([(Q(q + h * e) - Q(q - h * e)) / (2 * h) for e in np.eye(n)]).T

    ref = (4.0 * fd(5e-5) - fd(1e-4)) / 3.0
    out = np.zeros((n, n))
    wrench_stiffness(q, g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, F0 + G @ q, G.copy(), out)
    assert np.abs(ref).max() > 1e-2
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-8 * np.abs(ref).max())
