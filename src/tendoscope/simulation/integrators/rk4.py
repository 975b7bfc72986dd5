"""Fixed-step classic Runge-Kutta (RK4).

Four ``f`` evaluations per step, global error O(dt^4).  The step grid is
``t0 + k * dt`` (computed by multiplication, no drift); the last step is
shortened to end exactly at ``tf``.  Outputs at ``t_eval`` points between grid
points use cubic Hermite interpolation with the exact slopes at both ends
(O(dt^4), consistent with the method), so ``t_eval`` never changes the steps.

Explicit: stable only for ``dt * |lambda| <~ 2.78`` on real negative
eigenvalues (``dt <~ 3.5e-5 s`` for ``lambda = -8e4 1/s``).
"""

from __future__ import annotations

import math

import numpy as np

from tendoscope.errors import InputError
from tendoscope.simulation.integrators.base import (
    DenseOutputs,
    Integrator,
    Progress,
    Solution,
    nonfinite_message,
    prepare,
)

__all__ = ["RK4"]


class RK4(Integrator):
    """Classic 4th-order Runge-Kutta with fixed step ``dt``.

    Parameters
    ----------
    dt : step size (> 0).
    max_steps : refuse to start runs needing more steps than this.
    """

    name = "rk4"

    def __init__(self, dt: float, max_steps: int = 100_000_000):
        dt = float(dt)
        if not (dt > 0 and math.isfinite(dt)):
            raise InputError("dt", dt, "a finite step > 0 [s]")
        self.dt = dt
        self.max_steps = int(max_steps)

    def integrate(self, f, t_span, x0, t_eval=None, jac=None, progress=None) -> Solution:
        f, t0, tf, y, f0, t_eval = prepare(f, t_span, x0, t_eval)
        dt = self.dt
        span = tf - t0
        # number of steps: the last one may be shorter; a remainder below
        # 1e-9 dt (round-off of span / dt) is absorbed into the last step
        n_full = math.floor(span / dt)
        rem = span - n_full * dt
        n_total = n_full + (1 if rem > 1e-9 * dt else 0)
        n_total = max(n_total, 1)
        if n_total > self.max_steps:
            raise InputError("dt", dt, f"a step giving at most max_steps = {self.max_steps} steps on "
                             f"{t_span} (it needs {n_total})")
        method = self.name
        nfev = 1

        dense = DenseOutputs(t_eval, t0, y) if t_eval is not None else None
        next_te = dense.next_te if dense is not None else math.inf
        if dense is None:
            T = t0 + dt * np.arange(n_total + 1, dtype=float)
            T[-1] = tf
            X = np.empty((n_total + 1, y.size))
            X[0] = y
        prog = Progress(progress, t0, tf)
        prog.start()
        p_next = prog.next_t
        k_done = 0

        def finish(success, message):
            if dense is not None:
                t_out, x_out = dense.result(success)
            else:
                t_out, x_out = T[: k_done + 1].copy(), X[: k_done + 1].copy()
            if success:
                prog.finish()
            return Solution(t_out, x_out, k_done, 0, nfev, 0, success, message, method)

        if not np.isfinite(f0).all():
            return finish(False, nonfinite_message(t0, y, f0))

        k1 = f0
        isfinite = math.isfinite
        t = t0
        for k in range(1, n_total + 1):
            t_new = tf if k == n_total else t0 + k * dt
            h = t_new - t
            hh = 0.5 * h
            k2 = f(t + hh, y + hh * k1)
            k3 = f(t + hh, y + hh * k2)
            k4 = f(t_new, y + h * k3)
            y_new = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            nfev += 3
            if not isfinite(float(y_new.sum())) and not np.isfinite(y_new).all():
                return finish(
                    False, nonfinite_message(t_new, y_new, None, f" (step from t={t:.9g})")
                )
            # slope at the new point: first stage of the next step (and Hermite data)
            if k < n_total or t_new >= next_te:
                k1_new = f(t_new, y_new)
                nfev += 1
            if dense is None:
                X[k] = y_new
            elif t_new >= next_te:

                def interp(theta, y0=y, y1=y_new, d0=h * k1, d1=h * k1_new):
                    # cubic Hermite basis on [0, 1]
                    th2 = theta * theta
                    th3 = th2 * theta
                    return (
                        np.outer(y0, 2 * th3 - 3 * th2 + 1)
                        + np.outer(d0, th3 - 2 * th2 + theta)
                        + np.outer(y1, 3 * th2 - 2 * th3)
                        + np.outer(d1, th3 - th2)
                    )

                next_te = dense.fill(t, t_new, y_new, interp)
            t = t_new
            y = y_new
            k_done = k
            if k < n_total:
                k1 = k1_new
            if t >= p_next:
                p_next = prog.report(t)
        return finish(True, "reached t_final")
