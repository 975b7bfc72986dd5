"""Stiff integrator: 3-stage Radau IIA (order 5), after Hairer & Wanner's RADAU5.

Method: implicit Runge-Kutta collocation at the Radau points, order 5,
stage order 3, A- and L-stable, stiffly accurate (no error amplification on
strongly damped modes, whatever ``h * lambda``).  The stage equations are
solved by a simplified Newton iteration in the eigen-basis of the Butcher
matrix: one real and one complex ``n x n`` LU factorisation per step size,
then only triangular solves.

Cost control (what makes it cheap for small, stiff, cheap-to-evaluate models):

* the Jacobian is reused across steps as long as Newton converges fast
  (contraction rate <= ``jac_update``); it is recomputed only when Newton
  slows down or fails, or after a rejected step;
* the LU factors are reused while the step size stays the same: a step-size
  increase of less than 20 % is not taken (Hairer's ``QUOT1/QUOT2``);
* Newton starts from the extrapolated collocation polynomial of the previous
  step and may stop after a single iteration (convergence rate carried over
  from the previous step);
* LAPACK ``getrf/getrs`` are called directly (no per-call input checking).

Error estimate: Hairer's embedded 3rd-order estimate filtered by
``(mu/h I - J)^-1`` (stiff-proof), with the predictive (Gustafsson) step-size
controller.  Outputs at ``t_eval`` use the collocation polynomial (cubic,
error O(h^4)).

No time derivative ``df/dt`` is needed (unlike Rosenbrock methods), so inputs
that are only piecewise smooth in time are handled by the error control.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgetrf, dgetrs, zgetrf, zgetrs

from tendoscope.errors import InputError
from tendoscope.simulation.integrators.base import (
    EPS,
    Adaptive,
    Implicit,
    Integrator,
    Solution,
    StepOutputs,
    UsesJacobian,
    as_tol,
    initial_step,
    nonfinite_message,
    prepare,
    set_step_options,
)

__all__ = ["Radau5", "Stiff"]


def _radau_constants():
    """Radau IIA (s=3) constants, derived from the collocation conditions."""
    s6 = math.sqrt(6.0)
    c = np.array([(4 - s6) / 10, (4 + s6) / 10, 1.0])
    k = np.arange(3)
    V = c[:, None] ** k  # V[i, k] = c_i^k
    Vint = c[:, None] ** (k + 1) / (k + 1)
    A = Vint @ np.linalg.inv(V)  # A[i, j] = int_0^{c_i} l_j(s) ds
    Ainv = np.linalg.inv(A)
    lam, vec = np.linalg.eig(Ainv)
    ir = int(np.argmin(np.abs(lam.imag)))
    ic = int(np.argmax(lam.imag))
    T = np.column_stack([vec[:, ir].real, vec[:, ic].real, vec[:, ic].imag])
    TI = np.linalg.inv(T)
    Lam = TI @ Ainv @ T  # block diag: [mu_r] + [[x, -y], [y, x]]
    mu_r = Lam[0, 0]
    mu_c = complex(Lam[1, 1], Lam[2, 1])
    assert abs(Lam[1, 1] - Lam[2, 2]) < 1e-10 and abs(Lam[1, 2] + Lam[2, 1]) < 1e-10
    assert np.abs(Lam[0, 1:]).max() < 1e-10 and np.abs(Lam[1:, 0]).max() < 1e-10
    # dense output: y(t + theta h) = y + Q [theta, theta^2, theta^3],  Q = Z^T P
    P = np.linalg.inv(c[:, None] ** (k + 1)).T
    # error estimate weights (Hairer & Wanner, IV.8, eq. 8.20), without gamma_0
    E = np.array([-13 - 7 * s6, -13 + 7 * s6, -1.0]) / 3
    # exact block form of TI A^-1 T
    Lam = np.array([[mu_r, 0, 0], [0, mu_c.real, -mu_c.imag], [0, mu_c.imag, mu_c.real]])
    return c, A, T, TI, mu_r, mu_c, Lam, P, E


_C, _A, _T, _TI, _MU_R, _MU_C, _LAM, _P, _E = _radau_constants()
_POW = np.arange(1, 4)[:, None]

_NIT = 7  # maximum Newton iterations per step
_SAFE = 0.9
_FAC_LARGE = 5.0  # h_new >= h / 5
_FAC_SMALL = 1.0 / 8.0  # h_new <= 8 h
_QUOT_KEEP = 1.2  # keep h (and the LU factors) if 1 <= h_new / h <= 1.2


class Radau5(Integrator, Adaptive, Implicit, UsesJacobian):
    """Adaptive 3-stage Radau IIA (order 5) for stiff systems.

    Parameters
    ----------
    rtol, atol : relative and absolute local error tolerances (scalars or
        per-component arrays).  The weighted RMS norm of the local error
        estimate with weights ``atol + rtol * max(|x_old|, |x_new|)`` is kept <= 1.
    h0 : initial step (default: automatic, one extra ``f`` evaluation).
    h_max : largest allowed step (default: no limit).  Set it when inputs
        inside ``f`` have features shorter than the natural step.
    max_steps : maximum number of attempted steps before giving up.
    jac_update : Newton contraction rate above which the Jacobian is
        recomputed after an accepted step.  Default: ``0.03`` when ``jac`` is
        given, ``0.1`` for the internal finite-difference Jacobian (``n``
        evaluations of ``f``).  Use ``1.0`` to recompute only after a Newton
        failure or a rejected step.
    newton_tol : Newton stopping tolerance relative to the error weights
        (default ``max(10 eps / rtol, min(0.03, sqrt(rtol)))``).

    Notes
    -----
    ``jac`` only drives the Newton iteration (and filters the error
    estimate): an approximate Jacobian (e.g. one that leaves out the
    configuration dependence of the mass matrix) costs some Newton
    iterations but not accuracy.  The error estimate is of order 3 for an
    order-5 method, i.e. conservative: measured global errors are typically
    0.1-2 x ``rtol`` on mechanical test problems (without Hairer's
    tolerance rescaling, so ``rtol`` means the same as for :class:`RK45`).  For real-time simulation
    of stiff soft-robot models ``rtol=1e-3..1e-4`` with ``atol = 1e-3 * rtol``
    (in the units of ``q`` and ``qdot``) is usually the sweet spot.
    """

    name = "radau5"

    def __init__(
        self,
        rtol=1e-6,
        atol=1e-9,
        h0=None,
        h_max=math.inf,
        max_steps=1_000_000,
        jac_update=None,
        newton_tol=None,
    ):
        set_step_options(self, rtol, atol, h0, h_max, max_steps)
        if jac_update is not None and not jac_update >= 0:
            raise InputError("jac_update", jac_update, "a number of steps >= 0")
        self.jac_update = jac_update
        self.newton_tol = newton_tol

    def integrate(self, f, t_span, x0, t_eval=None, jac=None, progress=None) -> Solution:
        f, t0, tf, y, f0, t_eval = prepare(f, t_span, x0, t_eval)
        n = y.size
        rtol = as_tol(self.rtol, n, "rtol", floor=100 * EPS)
        atol = as_tol(self.atol, n, "atol")
        rtol_min = float(np.min(rtol))
        if self.newton_tol is None:
            tol = max(10 * EPS / rtol_min, min(0.03, rtol_min**0.5))
        else:
            tol = float(self.newton_tol)
        thet = self.jac_update
        if thet is None:
            thet = 0.03 if jac is not None else 0.1
        span = tf - t0
        method = self.name
        counts = {"nfev": 1, "njev": 0, "steps": 0, "rej": 0}

        out = StepOutputs(t_eval, t0, y, progress, tf)
        dense, ts, xs, prog = out.dense, out.ts, out.xs, out.prog
        next_te = out.next_te
        p_next = prog.next_t

        def finish(success, message):
            t_out, x_out = out.arrays(success)
            return Solution(
                t_out,
                x_out,
                counts["steps"],
                counts["rej"],
                counts["nfev"],
                counts["njev"],
                success,
                message,
                method,
            )

        if not np.isfinite(f0).all():
            return finish(False, nonfinite_message(t0, y, f0))

        # ---------------- Jacobian ----------------
        if jac is not None:

            def jacobian(t, y, fy):
                J = np.asarray(jac(t, y), dtype=float)
                if J.shape != (n, n):
                    raise InputError("jac", J.shape, f"jac(t, x) of shape ({n}, {n})")
                counts["njev"] += 1
                return J

        else:
            ywork = np.empty(n)

            def jacobian(t, y, fy):
                # forward differences, increments as in Hairer's RADAU5
                J = np.empty((n, n))
                ywork[:] = y
                delta = np.sqrt(EPS * np.maximum(1e-5, np.abs(y)))
                for j in range(n):
                    yj = y[j]
                    ywork[j] = yj + delta[j]
                    d = ywork[j] - yj
                    J[:, j] = (f(t, ywork) - fy) * (1.0 / d)
                    ywork[j] = yj
                counts["nfev"] += n
                counts["njev"] += 1
                return J

        J = jacobian(t0, y, f0)
        if not np.isfinite(J).all():
            return finish(False, f"Jacobian at t={t0:.9g} is not finite")
        jac_current = True

        h_max = min(self.h_max, span)
        if self.h0 is None:
            h, k = initial_step(f, t0, y, f0, span, 3, rtol, atol)
            counts["nfev"] += k
        else:
            h = self.h0
        h = min(h, h_max)

        C0h, C1h = _C[0], _C[1]
        T, TI, E, P, Lam, POW = _T, _TI, _E, _P, _LAM, _POW
        mu_r, mu_c = _MU_R, _MU_C
        dot = np.dot
        vdot = np.vdot
        sqrt = math.sqrt
        isfinite = math.isfinite
        diag = np.arange(n) * (n + 1)  # flat indices of the diagonal
        F = np.empty((3, n))
        dW = np.empty((3, n))
        inv3n = 1.0 / (3 * n)
        h_min_rel = 16 * EPS * max(abs(t0), abs(tf))
        max_steps = self.max_steps

        t = t0
        lu_r = None
        Q_prev = None  # collocation polynomial of the last accepted step
        t_prev = h_prev = y_prev = None
        faccon = 1.0
        first = True
        rejected = False
        h_acc = err_acc = None
        bad = None  # last non-finite trial (for the failure message)
        nfev = 0  # local counter, folded into counts at the end

        while t < tf:
            if counts["steps"] + counts["rej"] >= max_steps:
                counts["nfev"] += nfev
                return finish(False, f"max_steps={max_steps} reached at t={t:.9g}")
            if h < h_min_rel:
                counts["nfev"] += nfev
                if bad is not None:
                    return finish(
                        False, nonfinite_message(bad[0], bad[1], bad[2], " (step size underflow)")
                    )
                return finish(False, f"step size too small at t={t:.9g} (h={h:.3g})")
            last = t + 1.0001 * h >= tf
            if last and h != tf - t:
                h = tf - t
                lu_r = None

            if lu_r is None:
                Mr = mu_r / h
                Mc = mu_c / h
                LamH = Lam * (1.0 / h)
                Er = -J  # a new C-contiguous array
                Er.flat[diag] += Mr
                Ec = Er.astype(complex)
                Ec.flat[diag] += Mc - Mr
                lu_r, piv_r, info_r = dgetrf(Er, overwrite_a=True)
                lu_c, piv_c, info_c = zgetrf(Ec, overwrite_a=True)
                if info_r != 0 or info_c != 0:
                    # singular iteration matrix: retry with a smaller step
                    lu_r = None
                    counts["rej"] += 1
                    rejected = True
                    h *= 0.5
                    continue

            # starting values from the previous collocation polynomial
            if Q_prev is None:
                Z = np.zeros((3, n))
                W = np.zeros((3, n))
            else:
                th = (t - t_prev + _C * h) / h_prev
                Z = dot(Q_prev, th**POW).T + (y_prev - y)
                W = dot(TI, Z)

            # ---------- simplified Newton iteration ----------
            abs_y = np.abs(y)
            inv_scale = 1.0 / (atol + rtol * abs_y)
            faccon = max(faccon, EPS) ** 0.8
            theta = thet
            converged = False
            hfac = 0.5
            dyno_old = thq_old = 0.0
            n_iter = 0
            tc0 = t + C0h * h
            tc1 = t + C1h * h
            t_new = tf if last else t + h
            while n_iter < _NIT:
                n_iter += 1
                Ys = y + Z
                F[0] = f(tc0, Ys[0])
                F[1] = f(tc1, Ys[1])
                F[2] = f(t_new, Ys[2])
                nfev += 3
                # residual of the transformed collocation equations (Lam/h) W = TI F
                R = dot(TI, F) - dot(LamH, W)
                dW[0] = dgetrs(lu_r, piv_r, R[0])[0]
                dWc = zgetrs(lu_c, piv_c, R[1] + 1j * R[2])[0]
                dW[1] = dWc.real
                dW[2] = dWc.imag
                v = dW * inv_scale
                dyno = sqrt(vdot(v, v) * inv3n)
                if not isfinite(dyno):
                    bad = None
                    for i_bad in range(3):
                        if not np.isfinite(F[i_bad]).all():
                            bad = ((tc0, tc1, t_new)[i_bad], Ys[i_bad], F[i_bad].copy())
                            break
                    break
                if n_iter > 1:
                    thq = dyno / dyno_old
                    theta = thq if n_iter == 2 else sqrt(thq * thq_old)
                    thq_old = thq
                    if theta < 0.99:
                        faccon = theta / (1.0 - theta)
                        dyth = faccon * dyno * theta ** (_NIT - n_iter) / tol
                        if dyth >= 1.0:
                            # predicted not to converge within _NIT iterations
                            qnewt = max(1e-4, min(20.0, dyth))
                            hfac = 0.8 * qnewt ** (-1.0 / (4.0 + _NIT - n_iter))
                            break
                    else:
                        break
                dyno_old = max(dyno, EPS)
                W += dW
                Z = dot(T, W)
                if faccon * dyno <= tol:
                    converged = True
                    break

            if not converged:
                if not jac_current:
                    J = jacobian(t, y, f0)
                    jac_current = True
                    lu_r = None
                    continue
                counts["rej"] += 1
                rejected = True
                h *= hfac
                lu_r = None
                continue

            # ---------- error estimate ----------
            y_new = y + Z[2]
            ZE = dot(E, Z) * (1.0 / h)
            err_v = dgetrs(lu_r, piv_r, f0 + ZE)[0]
            sc = atol + rtol * np.maximum(abs_y, np.abs(y_new))
            v = err_v / sc
            err = sqrt(dot(v, v) / n)
            if err >= 1.0 and (first or rejected) and isfinite(err):
                fe = f(t, y + err_v)
                nfev += 1
                err_v = dgetrs(lu_r, piv_r, fe + ZE)[0]
                v = err_v / sc
                err = sqrt(dot(v, v) / n)
            if not isfinite(err):
                bad = (t_new, y_new, None)
                counts["rej"] += 1
                rejected = True
                h *= 0.1
                lu_r = None
                continue

            fac = min(_SAFE, _SAFE * (1 + 2 * _NIT) / (n_iter + 2 * _NIT))
            quot = max(_FAC_SMALL, min(_FAC_LARGE, err**0.25 / fac))
            h_new = h / quot

            if err < 1.0:
                # ---------- accept ----------
                counts["steps"] += 1
                if h_acc is not None:
                    facgus = (h_acc / h) * (err * err / err_acc) ** 0.25 / fac
                    facgus = max(_FAC_SMALL, min(_FAC_LARGE, facgus))
                    h_new = h / max(quot, facgus)
                h_acc = h
                err_acc = max(1e-2, err)
                first = False
                Q_prev = dot(Z.T, P)
                t_prev, h_prev, y_prev = t, h, y
                t_old, y_old = t, y
                t, y = t_new, y_new
                f0 = f(t, y)
                nfev += 1
                if not isfinite(dot(f0, f0)) and not np.isfinite(f0).all():
                    counts["nfev"] += nfev
                    return finish(False, nonfinite_message(t, y, f0))
                if t >= next_te:

                    def interp(theta_, Q=Q_prev, y0=y_old):
                        pw = np.cumprod(np.tile(theta_, (3, 1)), axis=0)
                        return y0[:, None] + Q @ pw

                    next_te = dense.fill(t_old, t, y, interp)
                if ts is not None:
                    ts.append(t)
                    xs.append(y)
                if t >= p_next:
                    p_next = prog.report(t)
                if rejected:
                    h_new = min(h_new, h)
                rejected = False
                h_new = min(h_new, h_max)
                jac_current = False
                qt = h_new / h
                if theta <= thet and 1.0 <= qt <= _QUOT_KEEP:
                    pass  # keep h, J and the LU factors
                else:
                    h = h_new
                    lu_r = None
                    if theta > thet:
                        J = jacobian(t, y, f0)
                        jac_current = True
            else:
                # ---------- reject ----------
                counts["rej"] += 1
                rejected = True
                h = 0.1 * h if first else h_new
                lu_r = None
                if not jac_current:
                    J = jacobian(t, y, f0)
                    jac_current = True

        counts["nfev"] += nfev
        return finish(True, "reached t_final")


Stiff = Radau5
