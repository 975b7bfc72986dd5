"""Static equilibrium ``K q = Ba(q) u_a + Be(q) u_e`` (the paper's identification model).

Newton's method with the exact Jacobian of the discrete residual, a backtracking line
search, and load continuation (the load is ramped from zero) when a full-load Newton
solve does not converge, which makes large deflections robust.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tendoscope import limits
from tendoscope.errors import ConvergenceError, check_finite
from tendoscope.model import _kernels as kern
from tendoscope.model.gvs import GVSModel, check_model


@dataclass
class StaticsResult:
    """Equilibrium ``q`` and how it was reached (``residual`` is the relative residual
    ``|r| / max(|K q|, |Ba u_a|, |F|, tiny)``)."""

    q: np.ndarray
    converged: bool
    iterations: int
    residual: float
    load_steps: int
    message: str


def residual(model: GVSModel, q, u_a, u_e=None):
    """``r(q) = K q - Ba(q) u_a - Be(q) u_e`` [generalised force] and its scale."""
    u_a = model.check_u_a(u_a)
    ue = model.check_u_e(u_e)
    Ba, _ = model.tendons(q)
    Be = model.external(q)
    Kq = model.K @ q
    act = Ba @ u_a
    F = Be @ ue
    scale = max(np.linalg.norm(Kq), np.linalg.norm(act), np.linalg.norm(F), 1e-300)
    return Kq - act - F, scale


def load_jacobian(model: GVSModel, q, u_e=None):
    """``d(Be(q) u_e)/dq`` (n, n), exact: uses ``dJ/dq_i`` from the ``Jdot`` recursion with
    ``qdot = e_i`` and ``d(R^T x)/dq_i = -[omega_i]^ R^T x`` for spatial-frame loads."""
    n = model.n
    ue = model.check_u_e(u_e)
    q = model.check_q(q)
    J = model.jacobian(q)
    R = model._R.copy()
    # local-frame wrenches per node, from spatial loads (force/moment per node)
    N = model.N
    Fsp = np.zeros((N, 6))  # spatial wrench at nodes
    Floc_fixed = np.zeros((N, 6))
    c = 0
    if model.loads.has_gravity:
        Fsp[:, 3:] += ue[0] * (model.W * model.rod_rhoA())[:, None] * model.grav[None, :]
        c = 1
    for j, p in enumerate(model.loads.points):
        k = model.pl_idx[j]
        if p.frame == "spatial":
            Fsp[k] += ue[c + j] * p.wrench
        else:
            Floc_fixed[k] += ue[c + j] * p.wrench
    Floc = np.concatenate([np.einsum("kji,kj->ki", R, Fsp[:, :3]),
                           np.einsum("kji,kj->ki", R, Fsp[:, 3:])], axis=1) + Floc_fixed
    out = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        _, dJ = model.jacobian(q, e)
        w = J[:, :3, i]  # (N, 3) body angular velocity per unit qdot_i
        dF = np.concatenate([-np.cross(w, Floc[:, :3] - Floc_fixed[:, :3]),
                             -np.cross(w, Floc[:, 3:] - Floc_fixed[:, 3:])], axis=1)
        out[:, i] = np.einsum("kji,kj->i", dJ, Floc) + np.einsum("kji,kj->i", J, dF)
    return out


def residual_jacobian(model: GVSModel, q, u_a, u_e=None):
    """Exact ``dr/dq = K - d(Ba u_a)/dq - d(Be u_e)/dq``."""
    q = model.check_q(q)
    u_a = model.check_u_a(u_a)
    Jt = np.zeros((model.n, model.n))
    if model._cont:
        kern.tendon_force_jacobian(q, np.ascontiguousarray(u_a[model._cont]), model.W_t, model.Phi,
                                   model.xi_star, model.td, model.tdd, Jt)
    if model._disk_models:
        Jt += _fd_disk_jacobian(model, q, u_a)
    Jl = load_jacobian(model, q, u_e) if model.n_e else 0.0
    return model.K - Jt - Jl


def _fd_disk_jacobian(model, q, u_a, h=1e-7):
    """Central-difference ``d(Ba_disk u)/dq`` for disk-guided tendons."""
    n = model.n
    out = np.zeros((n, n))
    ud = np.zeros_like(u_a)
    ud[model._disk] = u_a[model._disk]
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        Bp, _ = model.tendons(q + e)
        Bm, _ = model.tendons(q - e)
        out[:, i] = (Bp - Bm) @ ud / (2 * h)
    return out


def _newton(model, q0, u_a, u_e, tol, max_iter):
    q = q0.copy()
    r, scale = residual(model, q, u_a, u_e)
    if np.linalg.norm(r) <= tol * 1e-3 * scale or not np.any(r):
        return q, True, 0, np.linalg.norm(r) / scale  # already in equilibrium (e.g. no load)
    for it in range(1, max_iter + 1):
        Jr = residual_jacobian(model, q, u_a, u_e)
        try:
            dq = -np.linalg.solve(Jr, r)
        except np.linalg.LinAlgError:
            return q, False, it, np.inf
        lam = 1.0
        nr = np.linalg.norm(r)
        for _ in range(30):
            qn = q + lam * dq
            if np.all(np.isfinite(qn)):
                rn, scale = residual(model, qn, u_a, u_e)
                if np.all(np.isfinite(rn)) and np.linalg.norm(rn) < (1 - 1e-4 * lam) * nr:
                    break
            lam *= 0.5
        else:
            return q, False, it, nr / scale
        q, r = qn, rn
        rel = np.linalg.norm(r) / scale
        if rel < tol and np.linalg.norm(lam * dq) < 1e-6 * max(1.0, np.linalg.norm(q)):
            return q, True, it, rel
        if rel < tol * 1e-3:
            return q, True, it, rel
    return q, False, max_iter, np.linalg.norm(r) / scale


def solve_statics(model: GVSModel, u_a, u_e=None, q0=None, tol: float = 1e-10,
                  max_iter: int = 50, max_load_steps: int = 256, raise_on_fail: bool = False
                  ) -> StaticsResult:
    """Equilibrium configuration under actuator forces ``u_a`` [N] (negative = pulling)
    and external-load scales ``u_e`` (default ones), from ``q0`` (default straight).

    Tries a full-load Newton solve, then load continuation ``lambda: 0 -> 1`` with
    adaptive increments. With ``raise_on_fail``, a non-converged solve raises
    :class:`~tendoscope.errors.ConvergenceError`.
    """
    check_model(model)
    u_a = model.check_u_a(u_a)
    ue = model.check_u_e(u_e).copy()
    q0 = np.zeros(model.n) if q0 is None else model.check_q(q0, "q0").copy()
    check_finite("tol", tol, positive=True)
    max_iter = limits.check_count("max_iter", max_iter, "substeps")
    max_load_steps = limits.check_count("max_load_steps", max_load_steps, "substeps")
    q, ok, it, rel = _newton(model, q0, u_a, ue, tol, max_iter)
    total_it = it
    steps = 1
    if not ok:
        lam, dlam, q = 0.0, 0.1, q0.copy()
        steps = 0
        while lam < 1.0 and steps < max_load_steps:
            target = min(1.0, lam + dlam)
            qn, okn, it, rel = _newton(model, q, target * u_a, target * ue, tol, 25)
            total_it += it
            steps += 1
            if okn:
                q, lam = qn, target
                dlam = min(2 * dlam, 0.5)
            else:
                dlam *= 0.5
                if dlam < 1e-6:
                    break
        ok = lam >= 1.0 and okn
    ok = bool(ok) and bool(np.isfinite(rel)) and bool(np.all(np.isfinite(q)))  # never converged with NaN
    msg = "converged" if ok else "statics did not converge (try a smaller load or more load steps)"
    res = StaticsResult(q, bool(ok), total_it, float(rel), steps, msg)
    if raise_on_fail and not ok:
        raise ConvergenceError(f"{msg}: relative residual {rel:.3g} after {total_it} Newton iterations")
    return res
