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
from tendoscope.model.gvs import GVSModel, check_model
from tendoscope.status import Status

DEFAULT_TOL = 1e-10
"""The relative residual below which :func:`solve_statics` (by default) and
:func:`statics_state` call the statics converged [-]."""


class StaticsWarning(UserWarning):
    """:func:`statics_state` with ``best_effort`` returned a state whose statics did not
    converge."""


@dataclass
class StaticsResult:
    """Equilibrium ``q`` and how it was reached (``residual`` is the relative residual
    ``|r| / max(|K q|, |Ba u_a|, |F|, tiny)`` of ``q`` under the full load)."""

    q: np.ndarray
    converged: bool
    iterations: int
    residual: float
    load_steps: int
    message: str

    @property
    def status(self) -> Status:
        """:class:`~tendoscope.status.Status` ``OK`` or ``NOT_CONVERGED`` (``converged`` is
        the same flag, kept for the JSON output)."""
        return Status.of(self.converged)


def residual(model: GVSModel, q, u_a, u_e=None):
    """``r(q) = K q - Ba(q) u_a - Be(q) u_e`` [generalised force] and its scale
    (:meth:`~tendoscope.model.system.System.static_residual`)."""
    return model.system.static_residual(q, u_a, u_e)


def load_jacobian(model: GVSModel, q, u_e=None):
    """``d(Be(q) u_e)/dq`` (n, n), exact (:meth:`~tendoscope.model.system.System.load_jacobian`)."""
    return model.system.load_jacobian(model.check_q(q), u_e)


def residual_jacobian(model: GVSModel, q, u_a, u_e=None):
    """Exact ``dr/dq = K - d(Ba u_a)/dq - d(Be u_e)/dq``
    (:meth:`~tendoscope.model.system.System.static_jacobian`)."""
    return model.system.static_jacobian(q, u_a, u_e)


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
            # a trial step beyond limits.MAX_STATE (which the model refuses) is halved too
            if np.all(np.isfinite(qn)) and float(np.max(np.abs(qn), initial=0.0)) <= limits.MAX_STATE:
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


def solve_statics(model: GVSModel, u_a, u_e=None, q0=None, tol: float = DEFAULT_TOL,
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
    if not ok and np.all(np.isfinite(q)) and float(np.max(np.abs(q), initial=0.0)) <= limits.MAX_STATE:
        # the residual of the returned q under the full load (continuation's last solve was
        # at a part of it)
        r, scale = residual(model, q, u_a, ue)
        rel = np.linalg.norm(r) / scale
    msg = "converged" if ok else "statics did not converge (try a smaller load or more load steps)"
    res = StaticsResult(q, bool(ok), total_it, float(rel), steps, msg)
    if raise_on_fail and not ok:
        raise ConvergenceError(f"{msg}: relative residual {rel:.3g} after {total_it} Newton iterations")
    return res


def statics_state(model, u_a, fallback=None, *, best_effort: bool = False) -> np.ndarray:
    """The state ``[q, 0]`` of the model's statics under the actuator forces ``u_a`` [N] (as
    the estimators take them: load-cell corrected). The start of ``x0 = "statics"``
    (:func:`tendoscope.estimation.setup.initial_state`) and the rest shape of the base
    sensor's offset (:func:`tendoscope.estimation.sensors.rest_state`).

    Where the statics do not converge to a finite ``q``: ``fallback`` (a state ``[q, qdot]``)
    if given; else, with ``best_effort``, the state :func:`solve_statics` ended on (if
    finite): the equilibrium of the last converged load-continuation step, at part of the
    load (the straight state when no step converged), never a diverging Newton iterate,
    with a :class:`StaticsWarning` naming its residual under the full load; else
    :class:`~tendoscope.errors.ConvergenceError` naming the residual and the tolerance. A
    non-converged state is never returned silently."""
    st = solve_statics(model, u_a, tol=DEFAULT_TOL)
    if st.converged and np.all(np.isfinite(st.q)):
        return np.concatenate([st.q, np.zeros(model.n)])
    if fallback is not None:
        return np.asarray(fallback, dtype=float)
    why = (f"statics under u_a = {np.asarray(u_a, dtype=float).tolist()} N did not converge: "
           f"relative residual {st.residual:.3g} against the tolerance {DEFAULT_TOL:.3g} after "
           f"{st.iterations} Newton iterations in {st.load_steps} load steps")
    if best_effort and np.all(np.isfinite(st.q)):
        import warnings

        warnings.warn(f"{why}; using the equilibrium at the last converged part of the load", StaticsWarning, stacklevel=2)
        return np.concatenate([st.q, np.zeros(model.n)])
    raise ConvergenceError(why)
