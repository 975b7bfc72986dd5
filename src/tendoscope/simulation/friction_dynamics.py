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
