"""Consistency of the EKF and UKF on stiff bases (issue 19): mean NEES and NIS on runs of
the filter's own stochastic system, so that any departure from ``nx`` (NEES) and ``n_y``
(NIS) is the filter's own bookkeeping (discretisation of the process noise, Jacobian,
inputs between samples), not model error.

Truth (:func:`stochastic_run`, the default since issue 19): the filter's system (same robot
and basis, gravity, the unknown tip force along z as a state with the filter's own load
model) driven by white noise of exactly the intensities the filter assumes (``SIG_X`` on
``[q, qdot]``, ``SIG_W`` [N/sqrt(s)] on the force, which starts at 1 N), pulled by a 3 N,
3 rad/s sine on tendon 1, sampled by fine local-linearisation steps; tendon lengths with
white noise ``SIG_Y`` [m]; the filter's initial estimate drawn from ``N(x_0, P0)``. The
filter estimates the force (load augmentation, component ``Fz``) from zero. Means over the
samples after ``SKIP`` s; a consistent filter gives NEES near ``nx`` and NIS near 1 (one
tendon), within about +-30 % over a few seconds of time-correlated samples.

Why not the noise-free truth (:func:`truth_run`, ``--truth deterministic``, the truth before
issue 19): it has no process noise on ``[q, qdot]`` and starts exactly at the filter's
``x0``, while the filter's covariance holds ``SIG_X`` and ``P0``. Along a stiff mode of rate
``lambda`` that covariance is ``SIG_X^2 / 2 lambda`` (1e-12 on ``ky=3,ex=1``) against an error
of zero, so each such direction adds about 0 instead of 1 to the NEES (whitened error
variances 0.005-0.06 in the five stiffest directions): the conservative NEES of 8-10 for 13
states was the test's truth, not the filter.

Run:  python benchmarks/nees.py [--T 6] [--seeds 1,2,3]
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
NO_LOAD_TOO = ("ky=2", "compliance:ky=5,ex=1")   # also run without load estimation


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


SUBSTEPS = 20      # truth steps per sample interval (stochastic_run)


def stochastic_run(robot_name, basis, T, seed=1, load=1.0, with_load=True, substeps=SUBSTEPS):
    """``(model, t, y, u_a, truth [q, qdot(, Fz)], x0)`` of the filter's own stochastic system
    (the default truth since issue 19): the state ``[q, qdot(, w)]`` of the filter's system
    (:class:`~tendoscope.estimation.filtering.GVSSystem`, with the same load augmentation
    and load model) driven by white noise of the filter's intensities (``SIG_X`` on ``[q,
    qdot]``, ``SIG_W`` on the load), sampled by ``substeps`` local-linearisation steps per
    sample interval (exponential Euler with the exact Gaussian increment of the linearised
    flow: mean ``x + d phi1 f + d phi2 df``, covariance ``int e^{Js} Qc e^{J^T s} ds`` of the
    substep ``d``, so the stiff modes get their stationary variance ``sigma^2 / 2 lambda``).
    The filter's initial estimate ``x0`` is drawn from ``N(truth_0, P0)``. The deterministic
    part agrees with the stiff Radau integrator (``check_truth``)."""
    from tendoscope.estimation._linalg import discretise
    from tendoscope.estimation.filtering import GVSSystem

    rng = np.random.default_rng(seed)
    robot = preset(robot_name)
    basis = resolve_basis(basis, robot, G)
    model = GVSModel(robot, basis, Loads(G))
    n = model.n
    aug = LoadAugmentation(model, load_noise=SIG_W, components=[f"Fz@{model.L:g}m"]) if with_load else None
    sysm = GVSSystem(model, aug)
    sd = np.r_[np.full(2 * n, SIG_X), [SIG_W] if with_load else []]
    Qc = np.diag(sd**2)
    wave = Waveform("sine", 1, 3.0, 3.0)
    K = int(round(T / H)) + 1
    d = H / substeps
    x = np.zeros(sysm.nx)
    if with_load:
        x[2 * n] = load
    xs = [x.copy()]
    us = [np.atleast_1d(wave(k * H)) for k in range(K)]
    for k in range(1, K):
        for j in range(substeps):
            # the actuator follows the sampled command linearly between samples (first-order
            # hold), as the filter assumes: see the module notes on inputs between samples
            a0, a1 = j / substeps, (j + 1) / substeps
            u0, u1 = (1 - a0) * us[k - 1] + a0 * us[k], (1 - a1) * us[k - 1] + a1 * us[k]
            J = sysm.jacobian(x, u0)
            f0 = sysm.f(x, u0)
            Phi, Qd, G0, G1 = discretise(J, Qc, np.ascontiguousarray(np.stack([f0, sysm.f(x, u1) - f0], 1)), d)
            w, V = np.linalg.eigh(0.5 * (Qd + Qd.T))
            x = x + G0[:, 0] + G1[:, 1] + V @ (np.sqrt(np.clip(w, 0.0, None)) * rng.normal(size=len(w)))
        xs.append(x.copy())
    X = np.array(xs)
    t = np.arange(K) * H
    u_a = np.array(us)
    y = np.array([model.tendons(xk[:n])[1] for xk in X]) + rng.normal(size=(K, model.n_a)) * SIG_Y
    P0 = np.r_[np.full(n, 1e-3), np.full(n, 1e-2), [1.0] if with_load else []]
    x0 = X[0, :2 * n] + P0[:2 * n] * rng.normal(size=2 * n)
    return model, t, y, u_a, X, x0


def check_truth(robot_name, basis, T=0.5, substeps=SUBSTEPS):
    """Largest tendon-length difference [m] between the noise-free :func:`stochastic_run`
    scheme and the stiff Radau integrator (rtol 1e-8) over ``T`` s with the 1 N tip force
    (no load noise): the truth's own discretisation error, to compare with ``SIG_Y``."""
    global SIG_X, SIG_W
    keep = SIG_X, SIG_W
    SIG_X, SIG_W = 1e-300, 1e-300
    try:
        model, t, _, u_s, X, _ = stochastic_run(robot_name, basis, T, substeps=substeps)
    finally:
        SIG_X, SIG_W = keep
    robot = preset(robot_name)
    b = model.basis
    plant = GVSModel(robot, b, Loads(G, (PointLoad(robot.rod.L, (0.0, 0.0, 1.0)),)))
    # the truth's load decays at the filter's rate along Fz (LoadAugmentation.leak_matrix)
    sim = simulate(plant, T, lambda tt: np.array([np.interp(tt, t, u_s[:, 0])]),
                   lambda tt: np.array([1.0, np.interp(tt, t, X[:, -1])]),
                   dt_out=H, rtol=1e-8, atol=1e-10)
    y_sub = np.array([model.tendons(xk[:model.n])[1] for xk in X])
    return float(np.max(np.abs(y_sub - sim.y_a)))


def nees_nis(cls, model, t, y, u_a, truth, with_load=True, x0=None):
    """Mean NEES and NIS of filter class ``cls`` over the run (after ``SKIP``)."""
    n = model.n
    if with_load:
        aug = LoadAugmentation(model, load_noise=SIG_W, components=[f"Fz@{model.L:g}m"])
        f = cls(model, load=aug, process_noise=np.r_[np.full(2 * n, SIG_X), SIG_W], measurement_noise=SIG_Y,
                P0=np.r_[np.full(n, 1e-3), np.full(n, 1e-2), 1.0], x0=truth[0, :2 * n] if x0 is None else x0)
        ref = truth
    else:
        f = cls(model, process_noise=np.full(2 * n, SIG_X), measurement_noise=SIG_Y,
                P0=np.r_[np.full(n, 1e-3), np.full(n, 1e-2)], x0=truth[0, :2 * n] if x0 is None else x0)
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
    ap.add_argument("--truth", choices=("stochastic", "deterministic"), default="stochastic",
                    help="stochastic: the filter's own stochastic system (stochastic_run, the default); "
                         "deterministic: the noise-free Radau truth of before issue 19 (truth_run)")
    ap.add_argument("--seeds", default="1,2,3",
                    help="comma-separated seeds; the table gives the mean over them and their spread "
                         "(one run's mean NEES is a time average of correlated samples and varies between seeds "
                         "by several percent (e.g. 6.1 +- 0.4 for 6 states, 6 s): judge the +-30 %% band on "
                         "the mean over seeds)")
    ap.add_argument("--bases", default=" ".join(BASES),
                    help="space-separated basis specs")
    ap.add_argument("--sig-x", type=float, default=SIG_X,
                    help="process-noise intensity on [q, qdot] [x-unit/sqrt(s)] of both the truth and the "
                         "filter (default %(default)g; the filters' own default on q is "
                         "estimation.filtering.DEFAULT_Q_NOISE = 1e-3)")
    args = ap.parse_args()
    if not (np.isfinite(args.sig_x) and args.sig_x > 0):
        ap.error(f"sig-x: got {args.sig_x!r}, expected a finite intensity > 0 [x-unit/sqrt(s)]")
    globals()["SIG_X"] = args.sig_x   # the truth and the filters read the module's intensity
    seeds = [int(x) for x in args.seeds.split(",")]
    print(f"{args.robot}, {args.T:g} s at {1 / H:g} Hz, 3 N 3 rad/s sine, unknown tip force 1 N + random walk, "
          f"{args.truth} truth, seeds {seeds}, process noise {args.sig_x:g} on [q, qdot]")
    print(f"{'basis':22s} {'load est.':9s} {'nx':>3s} {'EKF NEES':>9s} {'EKF NIS':>8s} {'UKF NEES':>9s} {'UKF NIS':>8s}")
    for basis in args.bases.split():
        for with_load in (False, True) if basis in NO_LOAD_TOO else (True,):
            res = []
            for seed in seeds:
                if args.truth == "stochastic":
                    model, t, y, u, X, x0 = stochastic_run(args.robot, basis, args.T, seed=seed,
                                                           load=1.0 if with_load else 0.0, with_load=with_load)
                    res.append([nees_nis(c, model, t, y, u, X, with_load=with_load, x0=x0) for c in (EKF, UKF)])
                else:
                    run = truth_run(args.robot, basis, args.T, seed=seed, load=1.0 if with_load else 0.0,
                                    sig_w=SIG_W if with_load else 0.0)
                    res.append([nees_nis(c, *run, with_load=with_load) for c in (EKF, UKF)])
            a = np.array([[row[0][:2], row[1][:2]] for row in res])
            r, sd = a.mean(axis=0), (a.std(axis=0, ddof=1) if len(res) > 1 else np.zeros((2, 2)))
            nx = res[0][0][2]
            print(f"{basis:22s} {'yes' if with_load else 'no':9s} {nx:3d} {r[0, 0]:9.3g} {r[0, 1]:8.3g} "
                  f"{r[1, 0]:9.3g} {r[1, 1]:8.3g}   NEES spread over seeds (sd) {sd[0, 0]:.2g} / {sd[1, 0]:.2g}",
                  flush=True)


if __name__ == "__main__":
    main()
