"""``GVSModel.evaluate`` of a disk-tendon model computes the disk tendons' columns of ``Ba``,
their lengths and ``z_a`` in its compiled call (``_batch_kernels.evaluate_packed_disks``):
they equal the NumPy reference ``DiskRouting.evaluate_full`` (which no compiled kernel
uses) at the same node poses, column by column around a continuous tendon, with friction
states away from 1 read at each call, and the continuous column where it belongs."""

import numpy as np
from disk_robots import L, disk_tendon

from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import RadialRouting, Robot, Tendon
from tendoscope.setups.paper import PAPER_ROD


def test_evaluate_disk_columns_match_the_numpy_reference():
    d5, d3 = disk_tendon(5, 0.0, 0.8, 0.2), disk_tendon(3, -0.7, 0.0, 0.05)
    cont = Tendon(RadialRouting(210.0))
    loads = Loads((0.0, 0.0, -9.81), (PointLoad(L, (0.1, -0.2, 0.05)),))
    basis = "ky=2,kz=1,ex=1"
    m = GVSModel(Robot(PAPER_ROD, (d5, cont, d3)), basis, loads)
    assert m.transmission.disk_batch() is not None          # the compiled disk path
    rng = np.random.default_rng(3)
    q, qd = 0.4 * rng.standard_normal(m.n), rng.standard_normal(m.n)
    seen = []
    for s5 in (np.ones(4), rng.uniform(-1.0, 1.0, 4)):
        m._disk_models[0].s = s5
        st = m.evaluate(q, qd)
        R, rr, J = m._pose_at(q)
        for col, dm in ((0, m._disk_models[0]), (2, m._disk_models[1])):
            ref = dm.evaluate_full(R, rr, J)
            np.testing.assert_allclose(st.Ba[:, col], ref.Ba, rtol=0, atol=1e-12 * np.abs(ref.Ba).max())
            assert abs(st.y_a[col] - ref.y_a) <= 1e-15
        Bc, yc = m.transmission.continuous.evaluate(q)
        np.testing.assert_array_equal(st.Ba[:, 1], Bc[:, 0])
        assert st.y_a[1] == yc[0]
        np.testing.assert_allclose(st.z_a, st.y_a - st.Ba.T @ q, rtol=0, atol=1e-15)
        seen.append(st.Ba[:, 0].copy())
    assert np.abs(seen[1] - seen[0]).max() > 1e-6 * np.abs(seen[0]).max()   # the states count


def test_one_disk_routing_reads_its_own_friction_states():
    """One disk routing (``disk_batch``'s one-routing branch, which hands its own state array
    to the kernel): its column equals the NumPy reference for states set after the first call."""
    d4 = disk_tendon(4, 0.0, -0.8, 0.15)
    m = GVSModel(Robot(PAPER_ROD, (Tendon(RadialRouting(30.0)), d4)), "ky=2,kz=1,ex=1",
                 Loads((0.0, 0.0, -9.81)))
    assert len(m.transmission.disk_batch()[5]) == 1          # one routing, in column 1
    rng = np.random.default_rng(5)
    q, qd = 0.4 * rng.standard_normal(m.n), rng.standard_normal(m.n)
    seen = []
    for s4 in (np.ones(3), rng.uniform(-1.0, 1.0, 3)):
        m._disk_models[0].s = s4
        st = m.evaluate(q, qd)
        ref = m._disk_models[0].evaluate_full(*m._pose_at(q))
        np.testing.assert_allclose(st.Ba[:, 1], ref.Ba, rtol=0, atol=1e-12 * np.abs(ref.Ba).max())
        assert abs(st.y_a[1] - ref.y_a) <= 1e-15
        seen.append(st.Ba[:, 1].copy())
    assert np.abs(seen[1] - seen[0]).max() > 1e-6 * np.abs(seen[0]).max()   # the new states count
