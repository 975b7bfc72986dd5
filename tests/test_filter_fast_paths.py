"""The filters' fast paths equal the plain computations they replace (to round-off):
the UKF's smaller flow block, one-evaluation linearisation, and the batched sigma-point
dynamics and outputs."""

import numpy as np
import pytest
from disk_robots import disk_tendon

from tendoscope.estimation._linalg import discretise, discretise_flow
from tendoscope.estimation.filtering import GVSSystem
from tendoscope.estimation.load import LoadAugmentation
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.robot import RadialRouting, Robot, Tendon
from tendoscope.setups.paper import PAPER_ROD

L = PAPER_ROD.L


@pytest.mark.parametrize("stiff", [1.0, 3e4])
def test_discretise_flow_matches_the_full_block(stiff):
    """``B = I`` with the ramp along one direction (size 3N+1) against :func:`discretise`
    with ``B = I`` (size 4N), on a damped stiff ``J`` (many doublings)."""
    rng = np.random.default_rng(1)
    N = 9
    Qr, _ = np.linalg.qr(rng.standard_normal((N, N)))
    J = Qr @ np.diag(-stiff * rng.uniform(0.01, 1.0, N)) @ Qr.T + 0.1 * rng.standard_normal((N, N))
    Qc = np.diag(rng.uniform(0.1, 1.0, N))
    d = 300.0 * rng.standard_normal(N)
    Phi, Qd, G0, G1 = discretise(J, Qc, np.eye(N), 0.01)
    Phi2, Qd2, G02, g1 = discretise_flow(J, Qc, d, 0.01)
    for a, b in ((Phi2, Phi), (Qd2, Qd), (G02, G0), (g1, G1 @ d)):
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()


def _models():
    disk = disk_tendon(5, 0.0, 0.8, 0.1)
    cont = (Tendon(RadialRouting(90.0)), Tendon(RadialRouting(210.0)))
    g = Loads((0.0, 0.0, -9.81), ())
    return {"continuous": GVSModel(Robot(PAPER_ROD, cont), "ky=2,kz=1,ex=0", g),
            "mixed": GVSModel(Robot(PAPER_ROD, (disk, cont[1])), "ky=2,kz=1,ex=0", g)}


@pytest.mark.parametrize("kind", ["continuous", "mixed"])
@pytest.mark.parametrize("with_load", [False, True])
def test_linearise_and_batches_equal_the_separate_calls(kind, with_load):
    m = _models()[kind]
    S = GVSSystem(m, LoadAugmentation(m) if with_load else None)
    rng = np.random.default_rng(4)
    x = 0.3 * rng.standard_normal(S.nx)
    ua, ua1 = np.array([-2.0, -0.5]), np.array([-2.2, -0.4])
    J0 = S.jacobian(x, ua)
    f0 = S.f(x, ua)
    df0 = S.f(x, ua1) - f0
    J, f, df = S.linearise(x, ua, None, ua1, None)
    assert np.abs(J - J0).max() <= 1e-12 * np.abs(J0).max()
    assert np.abs(f - f0).max() <= 1e-12 * np.abs(f0).max()
    assert np.abs(df - df0).max() <= 1e-8 * np.abs(df0).max()   # df0 is a difference of large f
    assert np.abs(df0).max() > 1e-3
    X = x + 0.05 * rng.standard_normal((S.nx + 1, S.nx))
    F = np.array([S.f(xi, ua) for xi in X])
    np.testing.assert_allclose(S.f_many(X, ua), F, rtol=0, atol=1e-13 * np.abs(F).max())
    Y = np.array([S.h(xi) for xi in X])
    np.testing.assert_allclose(S.h_many(X), Y, rtol=0, atol=1e-14 * np.abs(Y).max())


def test_disk_batches_equal_the_row_by_row_model():
    """The compiled sigma-point batches of a disk-tendon model (two routings with different
    disk counts and friction, a continuous tendon between them, gravity and a point load,
    friction states away from 1) give what ``System._accel`` and the tendon-length
    measurement give row by row; a changed friction state reaches them."""
    from tendoscope.model.loads import PointLoad

    d5, d3 = disk_tendon(5, 0.0, 0.8, 0.2), disk_tendon(3, -0.7, 0.0, 0.05)
    loads = Loads((0.0, 0.0, -9.81), (PointLoad(L, (0.1, -0.2, 0.05)),))
    m = GVSModel(Robot(PAPER_ROD, (d5, Tendon(RadialRouting(210.0)), d3)), "ky=2,kz=1,ex=1", loads)
    assert m.transmission.disk_batch() is not None     # the compiled path, not the fallback
    sysm = m.system
    rng = np.random.default_rng(7)
    Q = 0.3 * rng.standard_normal((6, m.n))
    QD = rng.standard_normal((6, m.n))
    UE = 1.0 + 0.3 * rng.standard_normal((6, m.n_e))
    ua = np.array([-2.0, -0.5, -1.2])
    out = []
    for s5 in (np.ones(4), rng.uniform(-1.0, 1.0, 4)):
        m._disk_models[0].s = s5
        A = sysm._accel_many(Q, QD, ua, UE)
        B = np.array([sysm._accel(Q[p].copy(), QD[p].copy(), ua, UE[p]) for p in range(6)])
        assert np.abs(A - B).max() <= 1e-12 * np.abs(B).max()
        out.append(A)
    assert np.abs(out[1] - out[0]).max() > 1e-9 * np.abs(B).max()           # the states count
    assert np.abs(A - sysm._accel_many(Q, QD, ua, np.ones_like(UE))).max() > 1e-9 * np.abs(B).max()
    Xs = np.concatenate([Q, QD], axis=1)
    Y = np.array([sysm.measurement.h(x) for x in Xs])
    assert np.array_equal(sysm._output_many(Xs), Y)
