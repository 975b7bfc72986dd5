"""Adaptive explicit Runge-Kutta: Dormand-Prince 5(4) (as MATLAB ``ode45``).

Seven stages with FSAL (six new ``f`` evaluations per accepted step), local
extrapolation (the 5th-order solution is propagated), Hairer's PI step-size
controller (DOPRI5, beta = 0.04) and Shampine's 4th-order continuous
extension for outputs at ``t_eval``.

Explicit: on stiff problems the step is bounded by stability
(``|h * lambda_min| <~ 3.3``), e.g. ``h <~ 4e-5 s`` for eigenvalues near
``-8e4 1/s`` whatever the tolerance; use the stiff integrator there.
"""

from __future__ import annotations

import math

import numpy as np

from tendoscope.simulation.integrators.base import (
    EPS,
    Adaptive,
    Integrator,
    Solution,
    StepOutputs,
    as_tol,
    initial_step,
    nonfinite_message,
    prepare,
    set_step_options,
)

__all__ = ["RK45", "DormandPrince"]

# Butcher tableau (Dormand & Prince 1980)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.zeros((7, 7))
_A[1, :1] = [1 / 5]
_A[2, :2] = [3 / 40, 9 / 40]
_A[3, :3] = [44 / 45, -56 / 15, 32 / 9]
_A[4, :4] = [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]
_A[5, :5] = [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]
_A[6, :6] = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
_B = _A[6, :6].copy()
# y5 - y4 (error estimate weights over the 7 stages, the 7th is f(t+h, y_new))
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
# continuous extension (Shampine 1986): y(t + theta h) = y + h K^T P [theta, .., theta^4]
_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)

# step-size control (Hairer, Norsett & Wanner, DOPRI5 defaults)
_SAFE = 0.9
_BETA = 0.04
_EXPO1 = 0.2 - _BETA * 0.75
_FAC_MIN = 0.2  # h_new >= 0.2 h
_FAC_MAX = 10.0  # h_new <= 10 h


class RK45(Integrator, Adaptive):
    """Dormand-Prince 5(4) adaptive explicit Runge-Kutta (MATLAB ``ode45``).

    Parameters
    ----------
    rtol, atol : relative and absolute local error tolerances (scalars or
        per-component arrays); the weighted RMS norm of the local error
        estimate with weights ``atol + rtol * max(|x_old|, |x_new|)`` is kept <= 1.
    h0 : initial step (default: automatic, one extra ``f`` evaluation).
    h_max : largest allowed step (default: no limit).  Set it when inputs
        inside ``f`` have features shorter than the natural step.
    max_steps : maximum number of attempted steps before giving up.
    """

    name = "rk45"

    def __init__(self, rtol=1e-6, atol=1e-9, h0=None, h_max=math.inf, max_steps=1_000_000):
        set_step_options(self, rtol, atol, h0, h_max, max_steps)

    def integrate(self, f, t_span, x0, t_eval=None, jac=None, progress=None) -> Solution:
        f, t0, tf, y, f0, t_eval = prepare(f, t_span, x0, t_eval)
        n = y.size
        rtol = as_tol(self.rtol, n, "rtol", floor=100 * EPS)
        atol = as_tol(self.atol, n, "atol")
        nfev = 1
        n_steps = n_rej = 0
        span = tf - t0
        method = self.name

        out = StepOutputs(t_eval, t0, y, progress, tf)
        dense, ts, xs, prog = out.dense, out.ts, out.xs, out.prog
        next_te = out.next_te
        p_next = prog.next_t

        def finish(success, message):
            t_out, x_out = out.arrays(success)
            return Solution(t_out, x_out, n_steps, n_rej, nfev, 0, success, message, method)

        if not np.isfinite(f0).all():
            return finish(False, nonfinite_message(t0, y, f0))

        h_max = min(self.h_max, span)
        if self.h0 is None:
            h, k = initial_step(f, t0, y, f0, span, 4, rtol, atol)
            nfev += k
        else:
            h = self.h0
        h = min(h, h_max)

        A, B, C, E = _A, _B, _C, _E
        a2, a3, a4, a5 = A[1, 0], A[2, :2], A[3, :3], A[4, :4]
        a6 = A[5, :5]
        K = np.empty((7, n))
        K[0] = f0
        Ks2, Ks3, Ks4, Ks5, Ks6 = K[:2], K[:3], K[:4], K[:5], K[:6]
        K0, K1, K2, K3, K4, K5, K6 = K
        abs_y = np.abs(y)
        t = t0
        facold = 1e-4
        rejected = False
        h_min_rel = 16 * EPS * max(abs(t0), abs(tf))
        dot = np.dot
        isfinite = math.isfinite
        sqrt = math.sqrt
        max_steps = self.max_steps

        while t < tf:
            if n_steps + n_rej >= max_steps:
                return finish(
                    False,
                    f"max_steps={max_steps} reached at t={t:.9g} (h={h:.3g}; "
                    "if the problem is stiff, use the 'stiff' integrator)",
                )
            last = False
            if t + 1.01 * h >= tf:
                h = tf - t
                last = True
            # --- the seven stages (the 7th is FSAL) ---
            K1[:] = f(t + C[1] * h, y + (h * a2) * K0)
            K2[:] = f(t + C[2] * h, y + h * dot(a3, Ks2))
            K3[:] = f(t + C[3] * h, y + h * dot(a4, Ks3))
            K4[:] = f(t + C[4] * h, y + h * dot(a5, Ks4))
            t_new = tf if last else t + h
            K5[:] = f(t_new, y + h * dot(a6, Ks5))
            y_new = y + h * dot(B, Ks6)
            K6[:] = f(t_new, y_new)
            nfev += 6
            abs_new = np.abs(y_new)
            err_v = dot(E, K) * h / (atol + rtol * np.maximum(abs_y, abs_new))
            err = sqrt(float(dot(err_v, err_v)) / n)

            if not isfinite(err):
                # non-finite trial (overflow or NaN from f): retry with a much smaller step
                n_rej += 1
                rejected = True
                h *= 0.1
                if h < h_min_rel:
                    return finish(False, nonfinite_message(t, y_new, K6, " (step size underflow)"))
                continue

            if err <= 1.0:
                # --- accept ---
                n_steps += 1
                fac11 = err**_EXPO1
                fac = fac11 / facold**_BETA
                fac = min(1 / _FAC_MIN, max(1 / _FAC_MAX, fac / _SAFE))
                h_new = h / fac
                facold = max(err, 1e-4)
                if rejected:
                    h_new = min(h_new, h)
                rejected = False
                if t_new >= next_te:
                    y_old, h_old, t_old = y, h, t
                    Q = K.T @ _P

                    def interp(theta, Q=Q, y_old=y_old, h_old=h_old):
                        pw = np.cumprod(np.tile(theta, (4, 1)), axis=0)
                        return y_old[:, None] + h_old * (Q @ pw)

                    next_te = dense.fill(t_old, t_new, y_new, interp)
                t = t_new
                y = y_new
                abs_y = abs_new
                K0[:] = K6
                if ts is not None:
                    ts.append(t)
                    xs.append(y)
                if t >= p_next:
                    p_next = prog.report(t)
                h = min(h_new, h_max)
            else:
                # --- reject ---
                n_rej += 1
                rejected = True
                h = h / min(1 / _FAC_MIN, err**_EXPO1 / _SAFE)
                if h < h_min_rel:
                    return finish(False, f"step size too small at t={t:.9g} (h={h:.3g})")

        return finish(True, "reached t_final")


DormandPrince = RK45
