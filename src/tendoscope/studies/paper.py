"""The paper's simulation studies (Section IV) as named, documented scenario definitions.

Every choice the paper leaves open is made here, once:

- Robot: the paper rod (``paper-1tendon`` / ``paper-3tendon`` presets), gravity
  ``GRAVITY = (0, 0, -9.81)`` m/s^2: the rest axis +x is horizontal and tendon 1 (at +z)
  lifts the tip against gravity.
- "Sinusoidal input of amplitude 7 N at 5 rad/s", pulling only: ``T(t) = 7 (1 - cos 5t)/2``
  N (see :mod:`tendoscope.simulation.inputs`); the 3-tendon circle input phases three such
  tensions 120 deg apart.
- Initial true state: static equilibrium under the known loads at zero tension, at rest.
  Initial estimate: the straight rod at rest (``x_hat0 = 0``), i.e. a tip error of ~3.4 cm
  (the sag under gravity); for ``fig3`` deliberately far: constant bending of
  ``FIG3_Q0_HAT`` rad about y and z (tip ~8 cm from the truth).
- Observer: ``Q = 10 I``, ``R = 0.1 I``, ``alpha = 1`` (paper), 100 Hz sampling, exact
  tendon lengths and forces (the simulations are noise-free, as in the paper).
- ``fig3`` step disturbance: ``FIG3_DISTURBANCE`` N (spatial frame) at the tip between
  2 s and 2.25 s, applied to the plant only (unknown to the observer).
- Plant integration: the stiff integrator at ``rtol = 1e-7``, ``atol = 1e-9``.
- Tip error: Euclidean distance between estimated and true tip [m]. "Converged within":
  the first time after which the tip error stays below ``CONVERGED_TIP_ERROR_M`` (1 mm) up
  to the end or to the start of a disturbance. ``table2`` "mean tip error": mean over
  the whole 4 s run at the 100 Hz samples, as the paper's "average position mismatch".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope.estimation.setup import ObserverSettings, build_observer
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.setups import preset
from tendoscope.setups.paper import (  # noqa: F401  (re-exported for the studies)
    AMPLITUDE_N,
    CONVERGED_TIP_ERROR_M,
    FIG3_BASIS,
    FIG3_DISTURBANCE,
    FIG3_DISTURBANCE_WINDOW,
    FIG3_POINT_FORCE,
    FIG3_Q0_HAT,
    GRAVITY,
    OMEGA,
    ONE_TENDON_BASES,
    PAPER_ALPHA,
    PAPER_Q,
    PAPER_R,
    PAPER_TABLE2,
    PLANT_ATOL,
    PLANT_RTOL,
    SAMPLE_RATE_HZ,
    TABLE2_PLANT,
)
from tendoscope.simulation.inputs import Waveform
from tendoscope.simulation.simulate import simulate
from tendoscope.simulation.statics import solve_statics


@dataclass
class CaseResult:
    """One observer run: times ``t`` (K,), true and estimated tips (K, 3) [m], states."""

    name: str
    ndof: int
    t: np.ndarray
    tip_true: np.ndarray
    tip_est: np.ndarray
    x_true: np.ndarray
    x_est: np.ndarray
    observer_time_s: float
    plant_model: GVSModel
    observer_model: GVSModel
    status: np.ndarray
    disturbance: tuple | None = None

    @property
    def tip_error(self) -> np.ndarray:
        return np.linalg.norm(self.tip_est - self.tip_true, axis=1)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def t_r(self) -> float:
        return self.observer_time_s / self.duration

    def converged_within(self, threshold: float = CONVERGED_TIP_ERROR_M) -> float | None:
        """First time after which the tip error stays below ``threshold`` [m] (up to the
        disturbance start, if any); ``None`` if it never does."""
        e = self.tip_error
        end = len(self.t)
        if self.disturbance is not None:
            end = int(np.searchsorted(self.t, self.disturbance[0]))
        bad = np.nonzero(e[:end] >= threshold)[0]
        if len(bad) == 0:
            return float(self.t[0])
        if bad[-1] == end - 1:
            return None
        return float(self.t[bad[-1] + 1])

    def error_at(self, times) -> list[float]:
        return [float(np.interp(t, self.t, self.tip_error)) for t in times]


def _plant_run(plant: GVSModel, waveform, duration, u_e=None, progress=None):
    q0 = solve_statics(plant, np.zeros(plant.n_a), None if u_e is None else u_e(0.0), raise_on_fail=True).q
    x0 = np.concatenate([q0, np.zeros(plant.n)])
    sim = simulate(plant, duration, waveform, u_e, x0=x0, dt_out=1.0 / SAMPLE_RATE_HZ,
                   rtol=PLANT_RTOL, atol=PLANT_ATOL, progress=progress)
    if not sim.success:
        raise RuntimeError(f"plant simulation failed: {sim.message}")
    return sim


def _observe(name, sim, plant, obs_model, x0_hat, disturbance=None):
    # the paper's SDRE observer and weights (Section IV), by the one road to an observer
    settings = ObserverSettings(estimator="sdre", Q=PAPER_Q, R=PAPER_R, alpha=PAPER_ALPHA, x0=x0_hat)
    obs = build_observer(obs_model.robot, settings, model=obs_model).estimator
    run = obs.run(sim.t, sim.y_a, sim.u_a)
    x_true = np.concatenate([sim.q, sim.qdot], axis=1)
    x_est = np.concatenate([run.q, run.qdot], axis=1)
    return CaseResult(name, obs_model.n, sim.t, sim.tip, run.tip(), x_true, x_est, run.wall_time,
                      plant, obs_model, run.status, disturbance)


def fig2a(progress=None, duration: float = 4.0) -> list[CaseResult]:
    """One tendon; plant and observer share the model; bases 1-4 DoF; from the straight
    initial estimate."""
    robot = preset("paper-1tendon")
    loads = Loads(gravity=GRAVITY)
    w = Waveform("sine", 1, AMPLITUDE_N, OMEGA)
    out = []
    for i, spec in enumerate(ONE_TENDON_BASES):
        m = GVSModel(robot, spec, loads)
        sim = _plant_run(m, w, duration)
        out.append(_observe(spec, sim, m, m, np.zeros(2 * m.n)))
        if progress:
            progress((i + 1) / len(ONE_TENDON_BASES))
    return out


def table2(progress=None, duration: float = 4.0) -> list[CaseResult]:
    """One tendon; plant ``ky=4,ex=4`` (10 DoF); observers of 1-4 DoF."""
    robot = preset("paper-1tendon")
    loads = Loads(gravity=GRAVITY)
    w = Waveform("sine", 1, AMPLITUDE_N, OMEGA)
    plant = GVSModel(robot, TABLE2_PLANT, loads)
    sim = _plant_run(plant, w, duration, progress=(lambda f: progress(0.5 * f)) if progress else None)
    out = []
    for i, spec in enumerate(ONE_TENDON_BASES):
        m = GVSModel(robot, spec, loads)
        out.append(_observe(spec, sim, plant, m, np.zeros(2 * m.n)))
        if progress:
            progress(0.5 + 0.5 * (i + 1) / len(ONE_TENDON_BASES))
    return out


def fig3(progress=None, duration: float = 5.0) -> list[CaseResult]:
    """Three tendons, ``ky=2,kz=2,ex=0`` (7 DoF), circle input; case 1 gravity, case 2
    gravity plus -1.5 N along z at mid-length; tip step disturbance 2-2.25 s (plant only);
    initial estimate far from the truth."""
    robot = preset("paper-3tendon")
    L = robot.rod.L
    w = Waveform("circle", 3, AMPLITUDE_N, OMEGA)
    t0, t1 = FIG3_DISTURBANCE_WINDOW
    dist = PointLoad(L, FIG3_DISTURBANCE)
    out = []
    for i, case in enumerate(("gravity", "gravity+point")):
        known = (PointLoad(L / 2, FIG3_POINT_FORCE),) if case != "gravity" else ()
        obs_model = GVSModel(robot, FIG3_BASIS, Loads(GRAVITY, known))
        plant = GVSModel(robot, FIG3_BASIS, Loads(GRAVITY, known + (dist,)))
        n_known = obs_model.n_e

        def u_e(t, n_known=n_known):
            v = np.ones(n_known + 1)
            v[-1] = 1.0 if t0 <= t < t1 else 0.0
            return v

        sim = _plant_run(plant, w, duration, u_e)
        x0_hat = np.zeros(2 * obs_model.n)
        labels = obs_model.basis.labels()
        x0_hat[labels.index("ky0")] = FIG3_Q0_HAT
        x0_hat[labels.index("kz0")] = FIG3_Q0_HAT
        out.append(_observe(f"case {i + 1}: {case}", sim, plant, obs_model, x0_hat, (t0, t1)))
        if progress:
            progress((i + 1) / 2)
    return out


# ---------------------------------------------------------------------- summaries


def summarize_fig2a(cases):
    times = [0.0, 1.0, 2.0, 3.0, 4.0]
    return [{"basis": c.name, "ndof": c.ndof,
             "tip_error_cm_at": [100 * e for e in c.error_at(times)], "tip_error_times_s": times,
             "converged_within_s": c.converged_within(), "t_r": c.t_r} for c in cases]


def summarize_table2(cases):
    return [{"basis": c.name, "ndof": c.ndof, "time_s": c.observer_time_s, "t_r": c.t_r,
             "mean_tip_error_cm": 100 * float(np.mean(c.tip_error))} for c in cases]


def summarize_fig3(cases):
    out = []
    for c in cases:
        tc = c.converged_within()
        e = c.tip_error
        after = e[c.t >= tc] if tc is not None else e
        win = e[(c.t >= c.disturbance[0]) & (c.t < c.disturbance[1] + 0.5)]
        out.append({"case": c.name, "ndof": c.ndof,
                    "mean_tip_error_cm_after_convergence": 100 * float(np.mean(after)),
                    "max_tip_error_cm_during_disturbance": 100 * float(np.max(win)) if len(win) else None,
                    "converged_within_s": tc, "t_r": c.t_r})
    return out


SCENARIOS = {"fig2a": (fig2a, summarize_fig2a), "table2": (table2, summarize_table2),
             "fig3": (fig3, summarize_fig3)}
