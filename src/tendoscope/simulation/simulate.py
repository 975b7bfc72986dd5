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

from tendoscope import limits
from tendoscope.errors import InputError, TendoscopeError, check_finite
from tendoscope.model.gvs import GVSModel, check_model, check_vector
from tendoscope.simulation.integrators import RECOMMENDED, get_integrator
from tendoscope.simulation.integrators.base import Integrator
from tendoscope.status import Status


@dataclass
class SimulationResult:
    """Trajectory at the output times ``t`` [s]: ``q``/``qdot`` (K, n), ``u_a`` (K, n_a)
    [N], ``y_a`` (K, n_a) [m], ``tip`` (K, 3) [m, spatial frame]; solver statistics and
    ``wall_time`` [s] (``real_time_ratio = wall_time / duration``); ``friction_states`` (K, ns)
    [-] of the disks of hysteretic tendons where they were simulated
    (:func:`~tendoscope.simulation.friction_dynamics.simulate_hysteretic`), else ``None``."""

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
    friction_states: np.ndarray | None = None   # (K, ns) with hysteretic tendons (friction_dynamics)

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
    arr = check_vector(name, u, size, "constant input values", "force" if name == "u_a" else None,
                       flatten=True)
    return lambda t: arr


EXPLICIT = ("rk4", "rk45", "dopri5")
"""Names of the explicit integrators (stability-limited step on stiff models)."""

STABILITY = {"rk4": 2.78, "rk45": 3.3, "dopri5": 3.3}
"""Real-axis stability limits ``h |lambda|`` of the explicit methods (classic RK4: 2.785;
Dormand-Prince 5(4): about 3.3)."""


STIFF_STEP = 1e-3
"""[s] a model whose explicit stability limit is below this step is called stiff."""


class StiffnessWarning(UserWarning):
    """An explicit integrator on a stiff model (slow, or unstable for the given step)."""


def stiffest_rate(jac, x0) -> float:
    """``max |lambda|`` [1/s] of the linearisation ``jac(0, x0)`` (the stiffest mode)."""
    try:
        lam = np.linalg.eigvals(jac(0.0, x0))
    except (np.linalg.LinAlgError, ValueError, InputError):
        return float("nan")
    lam = lam[np.isfinite(lam)]
    return float(np.max(np.abs(lam))) if lam.size else float("nan")


def warn_explicit(integ, rate: float, duration: float) -> None:
    """Warn once when an explicit integrator will be slow (more than
    :data:`tendoscope.limits.EXPLICIT_STEPS_WARN` stability-limited steps) or unstable
    (a fixed step above the stability limit) on a model whose stiffest mode is ``rate``."""
    import warnings

    if not np.isfinite(rate) or rate <= 0:
        return
    h_max = STABILITY.get(integ.name, 2.78) / rate
    dt = getattr(integ, "dt", None)
    if dt is not None and dt > h_max:
        warnings.warn(f"rk4 step dt = {dt:g} s is above its stability limit ~{h_max:.2g} s for this model "
                      f"(fastest mode {rate:.3g} 1/s): expect a blow-up; use --integrator stiff",
                      StiffnessWarning, stacklevel=3)
        return
    steps = duration / (h_max if dt is None else dt)
    if h_max < STIFF_STEP and steps > limits.EXPLICIT_STEPS_WARN:
        warnings.warn(f"{integ.name} on a stiff model (fastest mode {rate:.3g} 1/s) needs steps below "
                      f"~{h_max:.2g} s, about {steps:.3g} steps for {duration:g} s: "
                      "--integrator stiff is much faster", StiffnessWarning, stacklevel=3)


def check_output_rows(duration: float, dt_out: float) -> int:
    """The number of output samples ``floor(duration / dt_out) + 1``, after checking
    ``0 < dt_out <= duration`` and the :data:`tendoscope.limits.MAX_OUTPUT_ROWS` limit."""
    if not 0 < dt_out <= duration:
        raise InputError("dt_out", dt_out, f"an output interval in (0, duration = {duration:g}] s")
    rows = duration / dt_out + 1
    if rows > limits.MAX_OUTPUT_ROWS:
        raise InputError("dt_out", dt_out, f"an output interval >= {duration / (limits.MAX_OUTPUT_ROWS - 1):.3g} s "
                         f"(duration / dt_out gives {rows:.3g} output rows, at most "
                         f"{limits.MAX_OUTPUT_ROWS}; tendoscope.limits)")
    return int(rows)


def dynamics_function(model: GVSModel, u_a: Callable | None = None, u_e: Callable | None = None):
    """``(f, jac)`` for ``x' = f(t, x)``: ``f`` evaluates eq. (14); ``jac`` is the
    linearisation ``[[0, I], [-M^-1 (K - d(Ba u_a)/dq), -M^-1 (C + D)]]`` (the derivatives of
    ``M``, ``C`` and the external loads are left out: they do not carry the stiffness, and an
    implicit integrator only needs a good approximation)."""
    check_model(model)
    n = model.n
    sys_ = model.system
    ua_f = _as_fun(u_a, model.n_a, "u_a")
    ue_f = (lambda t: sys_.default_u_e) if u_e is None else _as_fun(u_e, model.n_e, "u_e")

    def f(t, x):
        if not np.all(np.abs(x) <= limits.MAX_STATE):  # non-finite or exploding: a blow-up
            return np.full(2 * n, np.nan)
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
    check_model(model)
    duration = check_finite("duration", duration, positive=True, unit="s")
    dt_out = check_finite("dt_out", dt_out, positive=True, unit="s")
    check_output_rows(duration, dt_out)
    n = model.n
    x0 = np.zeros(2 * n) if x0 is None else model.check_state(x0, "x0")
    if integrator_options.get("dt") is not None:
        dt = check_finite("dt", integrator_options["dt"], positive=True, unit="s")
        if duration / dt > limits.MAX_FIXED_STEPS:
            raise InputError("dt", dt, f"a step >= {duration / limits.MAX_FIXED_STEPS:.3g} s (duration / dt "
                             f"is at most {limits.MAX_FIXED_STEPS} steps; tendoscope.limits)")
    integ = get_integrator(integrator, **integrator_options) if isinstance(integrator, str) else integrator
    f, jac = dynamics_function(model, u_a, u_e)
    t_eval = np.arange(0.0, duration + 0.5 * dt_out, dt_out)
    t_eval = t_eval[t_eval <= duration + 1e-12]
    explicit = integ.name in EXPLICIT
    rate = stiffest_rate(jac, x0) if explicit else None
    if explicit:
        warn_explicit(integ, rate, duration)
    t0 = time.perf_counter()
    sol = integ.integrate(f, (0.0, float(duration)), x0, t_eval=t_eval, jac=jac, progress=progress)
    wall = time.perf_counter() - t0
    if not sol.success and explicit and ("non-finite" in sol.message or "too small" in sol.message):
        raise TendoscopeError(
            f"simulation blew up ({integ.name}): {sol.message}; the state left |x| <= {limits.MAX_STATE:g}. "
            f"Likely cause: the model is stiff (fastest linearised mode {rate:.3g} 1/s, explicit steps must "
            f"stay below ~{STABILITY[integ.name] / rate:.2g} s): use --integrator stiff")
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
