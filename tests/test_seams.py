"""The measurement and tendon-kind seams, used from outside the package as a lab would: a toy
tendon kind and a toy sensor are defined and registered here, then run through the model,
the robot file and the estimators (SDRE, EKF). Checked against independent numbers: the toy
kind (one straight chord, computed here in numpy) against the built-in disk tendon with one
disk at the tip, the toy sensor's Jacobian and the tendon-length Jacobian (disk tendons with
capstan friction) against central finite differences."""

from dataclasses import dataclass

import numpy as np
import pytest

from tendoscope.estimation.observability import observability_at
from tendoscope.estimation.registry import make_estimator
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.model.measurement import MeasurementBase, Stack, TendonLengths
from tendoscope.model.robot import DiskTendon, Robot
from tendoscope.model.robotfile import dump_robot, loads_robot
from tendoscope.model.tendon_kinds import TendonKind, kind_of, register_tendon_kind
from tendoscope.setups import preset
from tendoscope.setups.paper import PAPER_ROD
from tendoscope.simulation.inputs import Waveform
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics

L = PAPER_ROD.L
G = Loads(gravity=(0.0, 0.0, -9.81))


# --------------------------------------------------------------------------- a toy tendon kind


@dataclass(frozen=True)
class TipChord:
    """One straight chord from a base-plate hole at local ``(y, z)`` [m] to an anchor at the
    same local offset at the tip."""

    y: float
    z: float
    name: str = ""


class TipChordTransmission:
    """``Ba`` and ``y_a`` of :class:`TipChord` tendons, written here from the geometry alone."""

    uses_pose = True

    def __init__(self, columns, tendons, grid):
        self.columns = tuple(columns)
        self.d = [np.array([0.0, t.y, t.z]) for t in tendons]
        self.tip = len(grid.X) - 1

    def evaluate(self, q, pose):
        R, r, J = pose
        n, k = J.shape[2], len(self.columns)
        Ba, ya = np.zeros((n, k)), np.zeros(k)
        for j, d in enumerate(self.d):
            p0 = r[0] + R[0] @ d
            p1 = r[self.tip] + R[self.tip] @ d
            c = np.linalg.norm(p1 - p0)
            e = (p1 - p0) / c
            fl = R[self.tip].T @ e          # force on the rod per unit u_a (tension -1), local
            Ba[:, j] = J[self.tip].T @ np.concatenate([np.cross(d, fl), fl])
            ya[j] = c - L                   # rest: a straight chord of length L
        return Ba, ya

    def length_jacobian(self, q, pose):
        return self.evaluate(q, pose)[0].T   # one chord: uniform tension, Ba^T = dl/dq

    def force_jacobian(self, q, u, pose_at):
        n = len(q)
        out = np.zeros((n, n))
        for i in range(n):
            e = np.zeros(n)
            e[i] = 1e-7
            out[:, i] = (self.evaluate(q + e, pose_at(q + e))[0]
                         - self.evaluate(q - e, pose_at(q - e))[0]) @ u / 2e-7
        return out


class TipChordKind(TendonKind):
    name = "tip-chord"
    tendon_type = TipChord
    file_keys = {"tip-chord": ("kind", "name", "y", "z")}

    def model_nodes(self, tendon, L, quad):
        return [(L, None)]

    def transmission(self, columns, tendons, grid):
        return TipChordTransmission(columns, tendons, grid)

    def read(self, rd, t, path, kind, name):
        return TipChord(rd.number(t, "y", path, "m"), rd.number(t, "z", path, "m"), name)

    def write(self, t, k):
        return ['kind = "tip-chord"', f"y = {t.y!r}", f"z = {t.z!r}"]


register_tendon_kind(TipChordKind(), replace_existing=True)

Y, Z = 0.0, 0.006   # [m] hole offset: inside the rod at the base, 2 radii out at the tip


def _robots():
    toy = Robot(PAPER_ROD, (TipChord(Y, Z),), name="toy")
    ref = Robot(PAPER_ROD, (DiskTendon((L,), ((Y, Z),), base_offset=(Y, Z)),), name="ref")
    return toy, ref


# --------------------------------------------------------------------------- a toy sensor


class TipHeight(MeasurementBase):
    """The tip's spatial z coordinate [m] (a toy motion-capture or laser sensor)."""

    def __init__(self, model, std=5e-4):
        super().__init__(model, ("tip_z",), ("m",), std)

    def h(self, x):
        return self.model.tip(x[:self.model.n])[0][2:]

    def H(self, x):
        n = self.model.n
        q = x[:n]
        R, _ = self.model.pose(q)
        J = self.model.jacobian(q)[-1]        # body Jacobian at the tip (6, n): [omega; v]
        out = np.zeros((1, 2 * n))
        out[0, :n] = (R[-1] @ J[3:])[2]        # spatial velocity of the tip = R v
        return out


def _fd(f, x, h=1e-6):
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))]).T


def _bent(m, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=m.n) * 2.0
    q[np.array([lab.startswith("e") for lab in m.basis.labels()])] *= 0.01
    return np.r_[q, rng.normal(size=m.n)]


# --------------------------------------------------------------------------- tests


def test_tendon_length_jacobian_is_exact_for_disk_tendons_with_friction():
    """H of TendonLengths against central differences of y_a on a bent rod; the friction
    makes Ba^T (the SDC rows) differ from the gradient by about the capstan loss."""
    m = GVSModel(preset("prototype").with_material(mu=0.15), "ky=3,ex=1")
    x = _bent(m, 1) * 0.3
    H = TendonLengths(m).H(x)
    fd = _fd(lambda v: m.tendons(v[:m.n])[1], x)
    scale = np.abs(fd).max()
    assert np.abs(H - fd).max() < 1e-7 * scale
    Ba = m.tendons(x[:m.n])[0]
    assert np.abs(Ba.T - fd[:, :m.n]).max() > 1e-2 * scale      # Ba^T is not the gradient
    C, z = TendonLengths(m).sdc(x)
    np.testing.assert_allclose(C @ x + z, m.tendons(x[:m.n])[1], rtol=1e-12, atol=1e-15)


def test_toy_kind_reproduces_the_disk_tendon_with_one_disk():
    toy, ref = _robots()
    mt, mr = GVSModel(toy, "ky=2,kz=1,ex=1"), GVSModel(ref, "ky=2,kz=1,ex=1")
    np.testing.assert_array_equal(mt.X, mr.X)
    x = _bent(mt, 2) * 0.5
    q = x[:mt.n]
    for a, b in zip(mt.tendons(q), mr.tendons(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(mt.system.dynamics(0, x, [-0.5]), mr.system.dynamics(0, x, [-0.5]),
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(mt.tendon_length_jacobian(q), _fd(lambda v: mt.tendons(v)[1], q),
                               rtol=0, atol=1e-7)
    assert kind_of(toy.tendons[0]).name == "tip-chord"


def test_toy_kind_in_a_robot_file():
    toy, _ = _robots()
    text = dump_robot(toy)
    assert 'kind = "tip-chord"' in text
    assert loads_robot(text) == toy


@pytest.mark.parametrize("estimator", ["sdre", "ekf"])
def test_estimates_with_the_toy_kind_equal_the_disk_tendon(estimator):
    toy, ref = _robots()
    runs = []
    for robot in (toy, ref):
        m = GVSModel(robot, "ky=1,ex=0", G)
        sim = simulate(m, 0.4, Waveform("sine", 1, 3.0, 4.0), dt_out=0.01, rtol=1e-8, atol=1e-10)
        assert sim.success
        runs.append((sim, make_estimator(estimator, m).run(sim.t, sim.y_a, sim.u_a)))
    (s1, r1), (s2, r2) = runs
    np.testing.assert_allclose(s1.y_a, s2.y_a, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(r1.q, r2.q, rtol=1e-6, atol=1e-8)
    assert set(r1.status) == {"ok"}


def test_toy_sensor_jacobian_equals_finite_differences():
    m = GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=1")
    x = _bent(m, 3) * 0.4
    s = TipHeight(m)
    np.testing.assert_allclose(s.H(x), _fd(s.h, x), rtol=0, atol=1e-8)
    stack = Stack([TendonLengths(m), s])
    assert stack.ny == 4 and stack.columns == ("y1", "y2", "y3", "tip_z")
    np.testing.assert_allclose(stack.H(x), _fd(stack.h, x), rtol=0, atol=1e-8)
    sys_ = m.system_with(stack)
    np.testing.assert_allclose(sys_.sdc(x).C, stack.H(x), rtol=0, atol=0)   # default C = H
    r = observability_at(m, x, measurement=stack)
    assert r.rank >= observability_at(m, x).rank


@pytest.mark.parametrize("estimator", ["sdre", "ekf"])
def test_estimate_with_a_toy_sensor(estimator):
    """Same-model data with tendon lengths and the tip height: the stacked estimate
    converges from a large initial error; readings of the wrong size are refused."""
    from tendoscope.errors import InputError

    m = GVSModel(preset("paper-1tendon"), "ky=1,ex=0", G)
    q0 = solve_statics(m, np.zeros(m.n_a)).q
    sim = simulate(m, 2.5, Waveform("sine", 1, 7.0, 5.0), x0=np.r_[q0, 0 * q0], dt_out=0.01,
                   rtol=1e-8, atol=1e-10)
    stack = Stack([TendonLengths(m), TipHeight(m)])
    y = np.c_[sim.y_a, sim.tip[:, 2]]
    x0 = np.zeros(2 * m.n)
    x0[0] = 1.0
    est = make_estimator(estimator, m, x0=x0, measurement=stack)
    run = est.run(sim.t, y, sim.u_a)
    err = np.linalg.norm(run.tip() - sim.tip, axis=1)
    assert err[0] > 0.01 and np.all(err[sim.t >= 2.0] < 1e-3)   # (the EKF corrects at t = 0)
    with pytest.raises(InputError, match="y_a"):
        est.update(2.0, sim.y_a[-1], sim.u_a[-1])


def test_kernel_records_match_the_kernel_signatures():
    """KernelArgs / Work field names and order are those of the compiled kernels' parameters
    (a misordered positional argument would silently give wrong physics)."""
    import inspect

    from tendoscope.model import _kernels as kern
    from tendoscope.model.discretisation import KernelArgs, Work

    def params(f):
        return list(inspect.signature(getattr(f, "py_func", f)).parameters)

    ka, wk = list(KernelArgs._fields), list(Work._fields)
    p = params(kern.evaluate_all)
    assert p[3:3 + len(ka)] == ka and p[3 + len(ka):] == wk
    p = params(kern.accelerations)
    assert p[5:5 + len(ka)] == ka and p[5 + len(ka) + 2:] == wk
    p = params(kern.sdc_matrices)
    i = 2 + len(ka)
    assert p[2:i] == ka and p[i:i + 3] == ["K", "D", "has_grav"] and p[i + 3:i + 3 + len(wk)] == wk
