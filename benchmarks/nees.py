"""Consistency of the EKF and UKF on stiff bases (issue 19): mean NEES and NIS on runs of
the filter's own stochastic system, so that any departure from ``nx`` (NEES) and ``n_y``
(NIS) is the filter's own bookkeeping (discretisation of the process noise, Jacobian,
inputs between samples), not model error.

Truth: the observer's model (same robot and basis) under gravity and a tip force along z
that starts at 1 N and follows the filter's own load model (a random walk of intensity
``SIG_W`` [N/sqrt(s)], bounded by ``LOAD_CORRELATION_TIME_OBSERVED``; the only process noise), pulled by
a 3 N, 3 rad/s sine on tendon 1, integrated by the stiff Radau integrator at tight
tolerance; tendon lengths with white noise ``SIG_Y`` [m]. The filter estimates the unknown
tip force (load augmentation, component ``Fz``) from zero, with the true noise intensities
(tiny ``SIG_X`` on ``[q, qdot]``). Means over the samples after ``SKIP`` s; a consistent
filter gives NEES near ``nx`` and NIS near 1 (one tendon), within about +-30 % over a few
seconds of time-correlated samples.

Run:  python benchmarks/nees.py [--T 6]
"""

from __future__ import annotations

import argparse

import numpy as np

from tendoscope.estimation import load as load_module
from tendoscope.estimation.ekf import EKF
from tendoscope.estimation.load import LoadAugmentation
from tendoscope.estimation.ukf import UKF
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import preset
from tendoscope.simulation.basis_fit import resolve_basis
from tendoscope.simulation.inputs import Waveform
from tendoscope.simulation.simulate import simulate

G = (0.0, 0.0, -9.81)
H = 0.01           # [s] sample period
SIG_W = 0.05       # [N/sqrt(s)] random-walk intensity of the tip force
SIG_Y = 2e-5       # [m] tendon-length noise
SIG_X = 1e-4       # [x-unit/sqrt(s)] filter process noise on [q, qdot] (the truth has none)
SKIP = 1.0         # [s] transient left out of the means
BASES = ("ky=2", "ky=3,ex=1", "compliance:ky=5,ex=1", "pod:dof=4", "ky=4,ex=4")


def truth_run(robot_name, basis, T, seed=1, load=1.0, sig_w=SIG_W):
    """``(model, t, y, u_a, truth [q, qdot, Fz])`` of the stochastic system (module docstring;
    ``load=0, sig_w=0``: no tip force, the sine alone)."""
    rng = np.random.default_rng(seed)
    robot = preset(robot_name)
    basis = resolve_basis(basis, robot, G)
    L = robot.rod.L
    plant = GVSModel(robot, basis, Loads(G, (PointLoad(L, (0.0, 0.0, 1.0)),)))
    K = int(round(T / H)) + 1
    # the filter's load model, sampled exactly: w' = -w / tau + noise (tau infinite before issue 19;
    # since the detectability-aware load model, tau_observed along a well-observed direction, as Fz)
    tau = getattr(load_module, "LOAD_CORRELATION_TIME_OBSERVED",
                  getattr(load_module, "LOAD_CORRELATION_TIME", np.inf))
    a = np.exp(-H / tau)
    sd = sig_w * np.sqrt(H) if np.isinf(tau) else sig_w * np.sqrt(tau / 2 * (1 - a * a))
    w = np.empty(K)
    w[0] = load
    for k in range(1, K):
        w[k] = a * w[k - 1] + sd * rng.normal()
    tk = np.arange(K) * H
    sim = simulate(plant, T, Waveform("sine", 1, 3.0, 3.0), lambda t: np.array([1.0, np.interp(t, tk, w)]),
                   dt_out=H, rtol=1e-8, atol=1e-10)
    if not sim.success or len(sim.t) != K:
        raise RuntimeError(f"truth simulation of {basis} failed")
    y = sim.y_a + rng.normal(size=sim.y_a.shape) * SIG_Y
    model = GVSModel(robot, basis, Loads(G))
    return model, sim.t, y, sim.u_a, np.c_[sim.q, sim.qdot, w]


def nees_nis(cls, model, t, y, u_a, truth, with_load=True):
    """Mean NEES and NIS of filter class ``cls`` over the run (after ``SKIP``)."""
    n = model.n
    if with_load:
        aug = LoadAugmentation(model, load_noise=SIG_W, components=[f"Fz@{model.L:g}m"])
        f = cls(model, load=aug, process_noise=np.r_[np.full(2 * n, SIG_X), SIG_W], measurement_noise=SIG_Y,
                P0=np.r_[np.full(n, 1e-3), np.full(n, 1e-2), 1.0], x0=truth[0, :2 * n])
        ref = truth
    else:
        f = cls(model, process_noise=np.full(2 * n, SIG_X), measurement_noise=SIG_Y,
                P0=np.r_[np.full(n, 1e-3), np.full(n, 1e-2)], x0=truth[0, :2 * n])
        ref = truth[:, :2 * n]
    nees, nis = [], []
    for k in range(len(t)):
        e = f.update(t[k], y[k], u_a[k])
        x = np.r_[e.q, e.qdot] if not with_load else np.r_[e.q, e.qdot, e.load.values[2]]
        d = x - ref[k]
        nees.append(d @ np.linalg.solve(e.P, d))
        nis.append(e.innovation @ np.linalg.solve(f.S, e.innovation))
    k0 = int(round(SKIP / H))
    return float(np.mean(nees[k0:])), float(np.mean(nis[k0:])), f.nx


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--T", type=float, default=6.0, help="run length [s]")
    ap.add_argument("--robot", default="paper-1tendon")
    args = ap.parse_args()
    print(f"{args.robot}, {args.T:g} s at {1 / H:g} Hz, 3 N 3 rad/s sine, unknown tip force 1 N + random walk")
    print(f"{'basis':22s} {'load est.':9s} {'nx':>3s} {'EKF NEES':>9s} {'EKF NIS':>8s} {'UKF NEES':>9s} {'UKF NIS':>8s}")
    for basis in BASES:
        run = truth_run(args.robot, basis, args.T)
        for with_load in (True,) if basis != "ky=2" else (False, True):
            if not with_load:   # no tip force: the sine alone (inputs between samples)
                res = [nees_nis(c, *truth_run(args.robot, basis, args.T, load=0.0, sig_w=0.0), with_load=False)
                       for c in (EKF, UKF)]
            else:
                res = [nees_nis(c, *run) for c in (EKF, UKF)]
            nx = res[0][2]
            print(f"{basis:22s} {'yes' if with_load else 'no':9s} {nx:3d} {res[0][0]:9.3g} {res[0][1]:8.3g} "
                  f"{res[1][0]:9.3g} {res[1][1]:8.3g}", flush=True)


if __name__ == "__main__":
    main()
