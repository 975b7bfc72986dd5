"""Path-dependent statics with hysteretic disk friction (:mod:`tendoscope.model.friction`).

With friction that follows the sliding direction, the equilibrium under a tension depends on
how the tension got there: a sweep is a *sequence* of static solves that carries the friction
states ``s``. Between two consecutive equilibria ``q_a`` (states ``s_a``) and ``q_b`` the
tendon slides through disk ``i`` by ``d sigma_i = -(L_i(q_b) - L_i(q_a))`` (``L_i`` the
distal length), and the states follow the exact Dahl update
(:func:`~tendoscope.model.friction.dahl_update`). ``q_b`` depends on ``s_b``, so each step
is solved implicitly for ``s_b``::

    G(s) = s - dahl_update(s_a, L(q_a) - L(q_b(s)), delta) = 0,    q_b(s) = statics(u_b; s)

by a semi-smooth Newton method on ``s`` (``_substep``) to :data:`STATE_TOL`. The update is exact only for sliding of
one sign over the step, and the path of the tensions between two given samples is not known,
so steps are split (tensions linearly interpolated) until no state's sliding exceeds
``max_slide`` (default :data:`MAX_SLIDE_FRACTION` of its pre-sliding length).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope.errors import ConvergenceError, InputError
from tendoscope.model.friction import FrictionStates, dahl_update
from tendoscope.simulation.statics import residual_jacobian, solve_statics

MAX_SLIDE_FRACTION = 1.0
"""Default largest sliding per sub-step, as a fraction of the pre-sliding length [-]. The
Dahl update is exact for sliding of one sign, whatever its size; the sub-steps only resolve
sign changes inside a step (our choice, measured in docs/friction.md)."""

STATE_TOL = 1e-9
"""Tolerance on the state residual ``G(s)`` of one sub-step [-]."""

MAX_FIXED_POINT = 30
"""Most Newton iterations on the states per sub-step."""

MAX_SPLITS = 4096
"""Most sub-steps per step of the tension sequence."""


@dataclass
class PathResult:
    """A path of equilibria: ``q`` (K, n) at each requested actuator force, ``s`` (K, ns)
    friction states [-] there, ``substeps`` (K,) sub-steps used to get there, ``converged``
    (every static solve and fixed point converged)."""

    q: np.ndarray
    s: np.ndarray
    substeps: np.ndarray
    converged: bool


def solve_statics_path(model, u_a_sequence, u_e=None, q0=None, s0=None,
                       max_slide: float | None = None, tol: float = 1e-10,
                       raise_on_fail: bool = True) -> PathResult:
    """Equilibria along a sequence of actuator forces ``u_a_sequence`` (K, n_a) [N] (negative
    = pulling), starting from ``q0`` (default straight) with friction states ``s0`` (default
    the model's current states, see :class:`~tendoscope.model.friction.FrictionStates`), the
    path starting at the equilibrium under zero tendon force (gravity and loads ``u_e``
    alone, reached from ``q0``) and ramping linearly from there to the first sample. ``max_slide``
    [m]: largest sliding per sub-step (default :data:`MAX_SLIDE_FRACTION` of the smallest
    pre-sliding length). The model's states are left at the last equilibrium's.

    A model without hysteretic tendons gives ordinary independent solves (one per row)."""
    U = np.asarray(u_a_sequence, dtype=float)
    if U.ndim == 1:
        U = U[:, None]
    if U.ndim != 2 or U.shape[1] != model.n_a or not np.all(np.isfinite(U)):
        raise InputError("u_a_sequence", U.shape, f"(K, {model.n_a}) finite actuator forces [N]")
    fs = FrictionStates(model)
    if s0 is not None:
        fs.set(s0)
    if max_slide is None:
        max_slide = MAX_SLIDE_FRACTION * (float(np.min(fs.delta)) if fs.n else np.inf)
    q = np.zeros(model.n) if q0 is None else model.check_q(q0, "q0").copy()
    u_prev = np.zeros(model.n_a)
    if fs.n:  # start at rest under the external loads alone (no tendon force: no friction)
        res = solve_statics(model, u_prev, u_e, q0=q, tol=tol)
        if not res.converged:
            raise ConvergenceError("path statics: no equilibrium under the external loads alone")
        q = res.q
    Q, S, subs = [], [], []
    ok_all = True
    for k in range(len(U)):
        if fs.n == 0:
            res = solve_statics(model, U[k], u_e, q0=q, tol=tol)
            q, ok, nsub = res.q, res.converged, 1
        else:
            q, ok, nsub = _step(model, fs, q, u_prev, U[k], u_e, max_slide, tol)
        ok_all &= ok
        if not ok and raise_on_fail:
            raise ConvergenceError(f"path statics did not converge at step {k} (u_a = {U[k].tolist()})")
        u_prev = U[k].copy()
        Q.append(q.copy())
        S.append(fs.get())
        subs.append(nsub)
    return PathResult(np.array(Q), np.array(S).reshape(len(U), fs.n), np.array(subs), bool(ok_all))


def _dahl_slope(s_a, dsig, delta):
    """``d dahl_update(s_a, dsig) / d dsig`` (one-sided at ``dsig = 0``: the side the sliding
    would take, chosen by the sign of ``dsig`` with ``+0`` counted as sliding in)."""
    sgn = np.where(dsig < 0.0, -1.0, 1.0)
    return (1.0 - s_a * sgn) * np.exp(-np.abs(dsig) / delta) / delta


def _substep(model, fs, q_a, s_a, L_a, u_b, u_e, tol, max_slide):
    """One implicit sub-step to force ``u_b``: ``(q_b, s_b, L_b, ok, max |sliding|)``; gives
    up early (returning the sliding of the first solve) when that exceeds ``max_slide``.

    Solves ``G(s) = s - dahl_update(s_a, L_a - L(q(s))) = 0`` by a (semi-smooth) Newton
    method on the states, ``q(s)`` the equilibrium at states ``s``: ``dG/ds = I +
    diag(D') dL/dq dq/ds`` with ``dq/ds = -(dr/dq)^-1 dr/ds`` (implicit function theorem,
    ``dr/ds = -d(Ba u)/ds`` by central differences on ``s``). A plain fixed-point iteration
    diverges in the sticking regime right after a reversal, where a small change of the
    states moves the rod by more than the pre-sliding length."""
    n = fs.n
    s = s_a.copy()
    q = q_a

    def solve(s, q):
        fs.set(s)
        res = solve_statics(model, u_b, u_e, q0=q, tol=tol)
        if not res.converged:
            return None, None
        return res.q, fs.distal(res.q)

    q, L = solve(s, q)
    if q is None:
        return q_a, s_a, L_a, False, np.inf
    slide = float(np.max(np.abs(L - L_a)))
    if slide > max_slide:
        return q, s, L, True, slide
    G = s - dahl_update(s_a, L_a - L, fs.delta)
    h = 1e-6
    for _ in range(MAX_FIXED_POINT):
        if float(np.max(np.abs(G))) < STATE_TOL:
            fs.set(s)
            return q, s, L, True, float(np.max(np.abs(L - L_a)))
        fs.set(s)
        Jr = residual_jacobian(model, q, u_b, u_e)
        dBu = np.empty((model.n, n))
        for i in range(n):
            sp, sm = s.copy(), s.copy()
            sp[i] += h
            sm[i] -= h
            fs.set(np.clip(sp, -1, 1))
            Bp = model.tendons(q)[0] @ u_b
            fs.set(np.clip(sm, -1, 1))
            Bm = model.tendons(q)[0] @ u_b
            dBu[:, i] = (Bp - Bm) / (min(sp[i], 1) - max(sm[i], -1))
        dqds = np.linalg.solve(Jr, dBu)                     # dr/ds = -dBu
        dLdq = fs.distal_jacobian(q)
        Dp = _dahl_slope(s_a, L_a - L, fs.delta)
        JG = np.eye(n) + Dp[:, None] * (dLdq @ dqds)
        try:
            ds = -np.linalg.solve(JG, G)
        except np.linalg.LinAlgError:
            break
        lam, nG = 1.0, float(np.linalg.norm(G))
        for _ in range(20):
            sn = np.clip(s + lam * ds, -1.0, 1.0)
            qn, Ln = solve(sn, q)
            if qn is not None:
                Gn = sn - dahl_update(s_a, L_a - Ln, fs.delta)
                if float(np.linalg.norm(Gn)) < (1 - 1e-4 * lam) * nG:
                    break
            lam *= 0.5
        else:
            break
        s, q, L, G = sn, qn, Ln, Gn
    fs.set(s)
    return q, s, L, float(np.max(np.abs(G))) < 1e3 * STATE_TOL, float(np.max(np.abs(L - L_a)))


def _step(model, fs, q, u_a, u_b, u_e, max_slide, tol):
    """From equilibrium ``q`` at force ``u_a`` to force ``u_b``, splitting adaptively."""
    s = fs.get()
    L = fs.distal(q)
    lam, dlam, nsub = 0.0, 1.0, 0
    ok = True
    while lam < 1.0 - 1e-15:
        dl = min(dlam, 1.0 - lam)
        target = u_a + (lam + dl) * (u_b - u_a)
        qn, sn, Ln, okn, slide = _substep(model, fs, q, s, L, target, u_e, tol, max_slide)
        if (not okn or slide > max_slide) and nsub < MAX_SPLITS and dl > 1e-9:
            fs.set(s)
            dlam = 0.5 * dl if not okn else dl * min(0.5, 0.8 * max_slide / slide)
            continue
        ok &= okn
        q, s, L = qn, sn, Ln
        lam += dl
        nsub += 1
        if slide < 0.5 * max_slide:
            dlam = dl * min(2.0, 0.8 * max_slide / max(slide, 1e-300))
    fs.set(s)
    return q, ok, nsub
