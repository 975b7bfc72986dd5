"""Forward-dynamics simulation of a :class:`~tendoscope.model.gvs.GVSModel`.

State ``x = [q, qdot]``; inputs are functions of time: ``u_a(t)`` actuator forces [N]
(negative = pulling) and ``u_e(t)`` external-load scales (one per column of ``Be``,
default ones). The recommended integrator is the stiff (implicit) one: the GVS model with
elongation modes and Kelvin-Voigt damping has linearised eigenvalues near ``-8e4 1/s``
(10-DoF paper model), which forces explicit steppers down to ~4e-5 s steps.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError, TendoscopeError
from tendoscope.model.gvs import GVSModel
from tendoscope.simulation.integrators import RECOMMENDED, get_integrator
from tendoscope.simulation.integrators.base import Integrator
from tendoscope.status import Status


@dataclass
class SimulationResult:
    """Trajectory at the output times ``t`` [s]: ``q``/``qdot`` (K, n), ``u_a`` (K, n_a)
    [N], ``y_a`` (K, n_a) [m], ``tip`` (K, 3) [m, spatial frame]; solver statistics and
    ``wall_time`` [s] (``real_time_ratio = wall_time / duration``)."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    u_a: np.ndarray
    y_a: np.ndarray
    tip: np.ndarray
    method: str
    n_steps: int
    n_f_evals: int
    n_jac_evals: int
    wall_time: float
    success: bool
    message: str

    @property
    def status(self) -> Status:
        """:class:`~tendoscope.status.Status` ``OK`` or ``FAILED`` (``success`` is the same
        flag, kept for the JSON output)."""
        return Status.of(self.success, Status.FAILED)

    @property
    def real_time_ratio(self) -> float:
        d = self.t[-1] - self.t[0]
        return self.wall_time / d if d > 0 else float("nan")


def _as_fun(u, size, name):
    if u is None:
        z = np.zeros(size)
        return lambda t: z
    if callable(u):
        return u
    arr = np.asarray(u, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise InputError(name, arr.tolist(), f"{size} values")
    return lambda t: arr


def dynamics_function(model: GVSModel, u_a: Callable | None = None, u_e: Callable | None = None):
    """``(f, jac)`` for ``x' = f(t, x)``: ``f`` evaluates eq. (14); ``jac`` is the
    linearisation ``[[0, I], [-M^-1 (K - d(Ba u_a)/dq), -M^-1 (C + D)]]`` (the derivatives of
    ``M``, ``C`` and the external loads are left out: they do not carry the stiffness, and an
    implicit integrator only needs a good approximation)."""
    n = model.n
    sys_ = model.system
    ua_f = _as_fun(u_a, model.n_a, "u_a")
    ue_f = (lambda t: sys_.default_u_e) if u_e is None else _as_fun(u_e, model.n_e, "u_e")

    def f(t, x):
        ua = np.asarray(ua_f(t), dtype=float)
        ue = np.asarray(ue_f(t), dtype=float)
        try:
            return sys_._rhs(x, ua, ue)
        except np.linalg.LinAlgError:  # non-finite state: let the integrator report it
            return np.concatenate([x[n:], np.full(n, np.nan)])

    def jac(t, x):
        return sys_.jacobian(t, x, ua_f(t), ue_f(t))

    return f, jac


def simulate(model: GVSModel, duration: float, u_a=None, u_e=None, x0=None,
             integrator: str | Integrator = RECOMMENDED, dt_out: float = 0.01,
             progress=None, **integrator_options) -> SimulationResult:
    """Simulate ``duration`` seconds from ``x0 = [q0, qdot0]`` (default: straight at rest).

    ``u_a``: callable ``t -> (n_a,)`` [N] or constant; ``u_e``: callable or constant scales
    of the external loads. Output every ``dt_out`` seconds. ``integrator``: a name
    (``"stiff"`` recommended, ``"rk45"``, ``"rk4"`` with ``dt=...``) or an
    :class:`~tendoscope.simulation.integrators.base.Integrator`.
    """
    if not np.isfinite(duration) or duration <= 0:
        raise InputError("duration", duration, "a simulated time > 0 [s]")
    n = model.n
    x0 = np.zeros(2 * n) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (2 * n,):
        raise InputError("x0", x0.shape, f"a state [q, qdot] of {2 * n} values")
    integ = get_integrator(integrator, **integrator_options) if isinstance(integrator, str) else integrator
    f, jac = dynamics_function(model, u_a, u_e)
    t_eval = np.arange(0.0, duration + 0.5 * dt_out, dt_out)
    t_eval = t_eval[t_eval <= duration + 1e-12]
    t0 = time.perf_counter()
    sol = integ.integrate(f, (0.0, float(duration)), x0, t_eval=t_eval, jac=jac, progress=progress)
    wall = time.perf_counter() - t0
    if len(sol.t) == 0:
        raise TendoscopeError(f"simulation failed at the start: {sol.message}")
    ua_f = _as_fun(u_a, model.n_a, "u_a")
    q = sol.x[:, :n]
    qd = sol.x[:, n:]
    ua = np.array([np.asarray(ua_f(t), dtype=float) for t in sol.t]).reshape(len(sol.t), model.n_a)
    ya = np.array([model.tendons(qi)[1] for qi in q]).reshape(len(sol.t), model.n_a)
    tip = np.array([model.tip(qi)[0] for qi in q])
    return SimulationResult(sol.t, q, qd, ua, ya, tip, sol.method, sol.n_steps, sol.n_f_evals,
                            sol.n_jac_evals, wall, sol.success, sol.message)
