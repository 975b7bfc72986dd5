"""Dynamics with hysteretic disk friction: the friction states as extra states.

A wrapper around a model's :class:`~tendoscope.model.system.System` (composition, so that it
follows whatever that system contract becomes): the state is ``x = [q; qdot; s]`` (2n + ns,),
``s`` the friction states of :class:`~tendoscope.model.friction.FrictionStates`, and::

    [q; qdot]' = f(q, qdot, u; s)                  (the model's dynamics with states s)
    s'         = (w - |w| s) / delta,  w = -dL/dq(q) qdot       (Dahl, model.friction)

``w`` the sliding speeds toward the actuator at the disks (``L`` the distal lengths). The rate
is not smooth at ``w = 0``: use an explicit integrator with steps whose sliding stays below the
pre-sliding length (``|w| dt << delta``), e.g. :func:`integrate` here (classical RK4 with the
states clipped to [-1, 1]).
"""

from __future__ import annotations

import numpy as np

from tendoscope.model.friction import FrictionStates, dahl_rate


class HystereticSystem:
    """``x' = f(t, x, u)`` with ``x = [q; qdot; s]`` for a model with hysteretic tendons.

    ``system`` is ``model.system`` (a :class:`~tendoscope.model.system.System`). The model's
    routings hold the states of the last evaluation (:meth:`dynamics` sets them)."""

    def __init__(self, system):
        self.system = system
        self.model = system.model
        self.states = FrictionStates(self.model)
        self.n = system.n
        self.n_s = self.states.n
        self.n_x = system.n_x + self.n_s

    def split(self, x):
        """``(q, qdot, s)`` views of ``x``."""
        n = self.n
        return x[:n], x[n:2 * n], x[2 * n:]

    def dynamics(self, t, x, u_a=None, u_e=None) -> np.ndarray:
        """``x'`` (2n + ns,) at ``x``: the model's ``[qdot; qdd]`` with states ``s`` and the
        Dahl rate of the states."""
        x = np.asarray(x, dtype=float)
        q, qd, s = self.split(x)
        self.states.set(np.clip(s, -1.0, 1.0))
        xd = self.system.dynamics(t, x[:2 * self.n], u_a, u_e)
        w = -self.states.distal_jacobian(q) @ qd
        return np.concatenate([xd, dahl_rate(s, w, self.states.delta)])

    def initial(self, q=None, qdot=None, s=None) -> np.ndarray:
        """A state vector from ``q``, ``qdot`` (default zero) and ``s`` (default the current)."""
        n = self.n
        q = np.zeros(n) if q is None else np.asarray(q, dtype=float)
        qd = np.zeros(n) if qdot is None else np.asarray(qdot, dtype=float)
        s = self.states.get() if s is None else np.asarray(s, dtype=float)
        return np.concatenate([q, qd, s])


def integrate(hsys: HystereticSystem, x0, u_of_t, t_end: float, dt: float, u_e=None):
    """Classical RK4 from ``x0`` over ``[0, t_end]`` [s] with step ``dt`` [s] and actuator forces
    ``u_of_t(t)`` [N]; states clipped to [-1, 1] after each step. Returns ``(t (K,), x (K, nx))``."""
    k = max(1, int(round(t_end / dt)))
    h = t_end / k
    x = np.asarray(x0, dtype=float).copy()
    ts, xs = [0.0], [x.copy()]
    ns = hsys.n_s
    for i in range(k):
        t = i * h
        f = lambda tt, xx: hsys.dynamics(tt, xx, u_of_t(tt), u_e)  # noqa: E731
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if ns:
            x[-ns:] = np.clip(x[-ns:], -1.0, 1.0)
        if not np.all(np.isfinite(x)):
            from tendoscope.errors import TendoscopeError

            raise TendoscopeError(f"hysteretic dynamics: non-finite state at t = {t + h:.6g} s")
        ts.append(t + h)
        xs.append(x.copy())
    return np.array(ts), np.array(xs)


HYSTERETIC_METHOD = "rk4+friction-states"
"""``SimulationResult.method`` of :func:`simulate_hysteretic`."""


def simulate_hysteretic(model, duration: float, u_a=None, x0=None, dt: float | None = None,
                        dt_out: float = 0.01, s0=None):
    """Simulate a model with hysteretic tendons over ``duration`` [s] carrying the friction
    states (:class:`HystereticSystem`, :func:`integrate`): the
    :func:`~tendoscope.simulation.simulate.simulate` of such robots (``tendoscope simulate``).

    ``u_a``: callable ``t -> (n_a,)`` [N] or constant; ``x0 = [q0, qdot0]`` (default rest);
    ``s0`` the initial friction states (default :data:`~tendoscope.model.friction.INITIAL_STATE`).
    The step [s] is ``dt`` (default: half the classical RK4 stability limit of the
    linearisation at ``x0``), lowered to that limit where larger and to a divisor of ``dt_out``;
    outputs every ``dt_out`` [s], linearly interpolated between steps (``h <= dt_out``). The
    Dahl rate is not smooth at zero sliding: keep the per-step sliding below the pre-sliding
    length (module docstring). Returns a
    :class:`~tendoscope.simulation.simulate.SimulationResult` with ``friction_states`` (K, ns)."""
    import time

    from tendoscope import limits
    from tendoscope.errors import InputError, check_finite
    from tendoscope.simulation.simulate import (
        STABILITY,
        SimulationResult,
        _as_fun,
        check_output_rows,
        dynamics_function,
        stiffest_rate,
    )

    duration = check_finite("duration", duration, positive=True, unit="s")
    dt_out = check_finite("dt_out", dt_out, positive=True, unit="s")
    check_output_rows(duration, dt_out)
    n = model.n
    x0 = np.zeros(2 * n) if x0 is None else model.check_state(x0, "x0")
    hs = HystereticSystem(model.system)
    if s0 is not None:
        hs.states.set(np.clip(np.asarray(s0, dtype=float), -1.0, 1.0))
    ua_f = _as_fun(u_a, model.n_a, "u_a")
    _, jac = dynamics_function(model, ua_f)
    rate = stiffest_rate(jac, x0)
    h_max = 0.5 * STABILITY["rk4"] / rate if np.isfinite(rate) and rate > 0 else dt_out
    h = h_max if dt is None else min(check_finite("dt", dt, positive=True, unit="s"), h_max)
    h = dt_out / int(np.ceil(dt_out / h))
    if duration / h > limits.MAX_FIXED_STEPS:
        raise InputError("duration", duration, f"at most {limits.MAX_FIXED_STEPS} steps of {h:.3g} s "
                         "(the hysteretic dynamics' stable RK4 step; tendoscope.limits)")
    t0 = time.perf_counter()
    ts, xs = integrate(hs, hs.initial(x0[:n], x0[n:]), ua_f, duration, h)
    wall = time.perf_counter() - t0
    t_eval = np.arange(0.0, duration + 0.5 * dt_out, dt_out)
    t_eval = t_eval[t_eval <= duration + 1e-12]
    X = np.stack([np.interp(t_eval, ts, xs[:, j]) for j in range(xs.shape[1])], axis=1)
    q, qd, S = X[:, :n], X[:, n:2 * n], X[:, 2 * n:]
    ua = np.array([np.asarray(ua_f(t), dtype=float) for t in t_eval]).reshape(len(t_eval), model.n_a)
    ya = np.array([model.tendons(qi)[1] for qi in q]).reshape(len(t_eval), model.n_a)
    tip = np.array([model.tip(qi)[0] for qi in q])
    k = len(ts) - 1
    return SimulationResult(t_eval, q, qd, ua, ya, tip, HYSTERETIC_METHOD, k, 4 * k, 0, wall, True,
                            f"fixed step {h:.3g} s", friction_states=S)
