"""Fast exact solver for the filter (observer) algebraic Riccati equation of the SDRE observer.

Equation (alpha-shifted filter ARE, eq. 18 of the paper)::

    0 = (A + alpha I) P + P (A + alpha I)^T - P C^T R^-1 C P + Q

with ``Q`` (n x n) and ``R`` (m x m) symmetric positive definite and ``alpha >= 0``.
Write ``F = A + alpha I`` and ``G = C^T R^-1 C``.  The wanted ``P`` is the symmetric
positive (semi)definite *stabilising* solution, i.e. the closed-loop observer matrix
``F - P G`` (error dynamics ``e' = (F - L C) e`` with gain ``L = P C^T R^-1``) is Hurwitz.
It exists iff ``(C, F)`` is detectable (given ``Q > 0``), and it is the same ``P`` that
``scipy.linalg.solve_continuous_are(a=F.T, b=C.T, q=Q, r=R)`` returns (the filter ARE is
the dual of the control ARE).  With ``alpha > 0`` the observer error decays at least as
fast as ``exp(-alpha t)``: ``A - P G`` has all eigenvalues with real part ``< -alpha``.

Methods
-------
``"newton-kleinman"``
    Newton's method on the ARE, warm-started from a previous solution ``P0``.  Iteration
    ``k`` solves the Lyapunov equation ``A_k X + X A_k^T + Q + P_k G P_k = 0`` with
    ``A_k = F - P_k G`` and sets ``P_{k+1} = X``.  It converges quadratically provided
    ``A_0`` is Hurwitz (the warm start is *stabilising*); this is checked by the Lyapunov
    solver itself, and a non-stabilising warm start is reported instead of used.  The
    Lyapunov solver is compiled with numba: for ``n <= KRON_MAX_N`` the Kronecker system
    restricted to the ``n(n+1)/2`` symmetric unknowns is solved by LU, above that the
    matrix-sign-function Newton iteration (with determinant scaling) on the block
    triangular ``[[A_k, W], [0, -A_k^T]]`` is used; both were measured to be the faster
    choice in their range (see ``benchmarks/bench_riccati.py``).
``"hamiltonian"``
    Direct (cold) solve: the determinant-scaled matrix-sign-function Newton iteration on
    the balanced ``2n x 2n`` Hamiltonian ``H = [[F^T, -G], [-Q, -F]]``, ``P`` from the
    least-squares system ``[S12; S22 + I] P = -[S11 + I; S21]`` with ``S = sign(H)``
    (Householder QR), then polished by Newton-Kleinman steps until the residual is below
    ``tol`` (``iterations`` counts these; often 0).  Compiled with numba.
``"scipy"``
    ``scipy.linalg.solve_continuous_are``, used only as the last resort (the sign
    function loses accuracy for extremely ill-conditioned problems, e.g. Q/R ~ 1e15).

Every ``P`` returned with ``ok=True`` is verified: finite, exactly symmetric, residual
criterion below met, and closed loop ``Acl = F - P G`` Hurwitz.  The Hurwitz property is
certified cheaply by Lyapunov's inertia theorem (``P > 0`` and ``-(Acl P + P Acl^T) > 0``,
both by Cholesky, imply ``Acl`` Hurwitz), with an eigenvalue check as fallback when ``Q``
is only semidefinite.  When no stabilising solution exists (``(C, F)`` not detectable,
which includes unobservable modes on the imaginary axis) the result has ``ok=False``,
``status="not_detectable"`` -- never a wrong ``P`` or NaN.

Relative residual (``RiccatiResult.residual``), computed for the returned ``P``::

    ||Res||_F / (||Q||_F + 2 ||F P||_F + ||P G P||_F),   Res = F P + P F^T - P G P + Q

i.e. relative to the size of the terms that make it up.  ``P G P`` is evaluated as
``Y^T Y`` with ``Y = K P``, ``K = L^-1 C``, ``R = L L^T`` (``G = K^T K``), which avoids the
cancellation of ``(P G) P`` when ``P`` is huge in weakly observed directions (small ``R``).
Convergence / ``ok`` requires ``residual <= tol`` *or* that the residual is at the rounding
level of its own evaluation: ``||Res||_F / || |Q| + |F||P| + |P||F|^T + S + S^T ||_F <=
1e-14`` with ``S = |Y|^T |K| |P|`` (``|.|`` elementwise).  The second test only matters for
very ill-conditioned problems (e.g. ``R`` tiny relative to ``Q``) whose ``residual`` has a
floor above ``tol`` in double precision; then ``residual`` may exceed ``tol`` with
``ok=True``.  When neither Newton-Kleinman nor the direct solve reach ``tol``, the
last-resort scipy solution is also accepted (verified stabilising) up to ``ACCEPT_TOL`` = 1e-8.  Well-conditioned problems reach 1e-16 .. 1e-12.  ``tol`` values below
``TOL_FLOOR`` are raised to it.  ``Q = 0`` (solution ``P = 0``) is not supported.

All matrices are float64; inputs are converted to C-contiguous float64 arrays.  The first
call compiles the numba kernels (a few seconds, then cached on disk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from tendoscope.errors import InputError
from tendoscope.estimation._riccati_kernels import (  # noqa: F401 (_lyap_*: tests, benchmarks)
    _NOT_CONVERGED,
    _NOT_HURWITZ,
    _NUMERICAL,
    _OK,
    _RANK,
    _ROUND_TOL,
    _UNCERTIFIED,
    KRON_MAX_N,
    _certify_hurwitz,
    _chol_inv,
    _lyap_kron,
    _lyap_sign,
    _nk_core,
    _prep,
    _residual,
    _sign_care,
)
from tendoscope.estimation.pbh import pbh_test
from tendoscope.status import Status

__all__ = [
    "RiccatiResult",
    "RiccatiSolver",
    "solve_filter_are",
    "KRON_MAX_N",
    "TOL_FLOOR",
    "ACCEPT_TOL",
]

#: Smallest accepted relative-residual tolerance.
TOL_FLOOR = 1e-14
#: Largest relative residual at which the last-resort scipy solution is still accepted
#: (verified stabilising) when neither Newton-Kleinman nor the direct solve reach ``tol``:
#: ill-conditioned load-augmented SDRE problems (issue 19) have residual floors of 1e-10 to
#: 1e-9 there (330 of 601 samples of the disk-guided circle plant run with ``--load tip``
#: were rejected at 1e-10 and fell back to a stale gain); a gain from a P of relative
#: residual 1e-8 is as good as any for an observer.
ACCEPT_TOL = 1e-8
#: Tolerance of the PBH test used to classify a failed solve as "not_detectable".
_PBH_CLASSIFY_TOL = 1e-7



@dataclass(frozen=True)
class RiccatiResult:
    """Outcome of one filter-ARE solve.

    Attributes
    ----------
    P : (n, n) symmetric ndarray.  The stabilising solution when ``ok``; on failure it is
        the warm start (or zeros when there is none) -- never NaN -- and ``status`` says why.
    ok : True iff ``P`` is the stabilising solution to tolerance (finite, symmetric,
        ``residual <= tol`` or at rounding level, ``F - P G`` verified Hurwitz).
    status : a :class:`~tendoscope.status.Status`: ``"ok"``, ``"not_detectable"`` (no stabilising solution: a mode of
        ``A + alpha I`` with ``Re >= 0`` is unobservable through ``C``), ``"not_converged"``
        (no method reached ``tol``/verification although the PBH test passed, e.g. an
        extremely ill-conditioned problem), ``"invalid_input"`` (shapes, non-finite
        entries, ``Q`` not symmetric, ``R`` not symmetric positive definite, ``alpha < 0``).
    message : human-readable cause (also names a fallback that was taken).
    iterations : Newton-Kleinman iterations used (for ``"hamiltonian"`` the polishing
        steps after the direct solve, often 0; 0 for ``"scipy"``).
    residual : relative residual of the returned ``P`` (definition in the module doc).
    method : ``"newton-kleinman"``, ``"hamiltonian"`` or ``"scipy"`` -- the method that
        produced ``P`` (on failure: the last one tried).
    """

    P: np.ndarray
    ok: bool
    status: Status
    message: str
    iterations: int
    residual: float
    method: str


# --------------------------------------------------------------------------------------
# Python layer
# --------------------------------------------------------------------------------------

_CODE_TEXT = {
    _NOT_HURWITZ: "iterate not stabilising",
    _NOT_CONVERGED: "not converged",
    _NUMERICAL: "singular matrix / non-finite values",
    _RANK: "stable invariant subspace of the Hamiltonian is not of graph form",
}

_KERNEL_ERRORS = (ZeroDivisionError, FloatingPointError, ArithmeticError, np.linalg.LinAlgError)


def _closed_loop_hurwitz(F, K, P):
    """Eigenvalue check of F - P K^T K (used only when the Cholesky certificate fails)."""
    ev = np.linalg.eigvals(F - (P @ K.T) @ K)
    return bool(np.all(np.isfinite(ev)) and np.max(ev.real) < 0.0)


def _finish(F, K, P, code):
    if code == _UNCERTIFIED:
        return _OK if _closed_loop_hurwitz(F, K, P) else _NOT_HURWITZ
    return code


def _run_nk(F, K, Q, P0, tol, max_newton, kind):
    try:
        P, code, it, res = _nk_core(F, K, Q, P0, tol, max_newton, kind)
    except _KERNEL_ERRORS:
        return None, _NUMERICAL, 0, np.inf
    return P, _finish(F, K, P, code), it, res


def _run_cold(F, K, Q, tol, max_newton, kind):
    """Direct solve (Hamiltonian sign function) + Newton-Kleinman polish."""
    try:
        P, code, _ = _sign_care(F, K, Q, 100)
        if code != _OK:
            return None, code, 0, np.inf
        P, code, it, res = _nk_core(F, K, Q, P, tol, max_newton, kind)
    except _KERNEL_ERRORS:
        return None, _NUMERICAL, 0, np.inf
    return P, _finish(F, K, P, code), it, res


def _sym_copy(P):
    return np.ascontiguousarray(0.5 * (P + P.T))


def _solve_prepared(F, K, Q, R, A, C, alpha, P0, tol, max_newton, kind=0, notes=None):
    """Driver on validated inputs: warm Newton-Kleinman -> direct solve -> scipy."""
    n = F.shape[0]
    notes = [] if notes is None else notes
    if P0 is not None:
        P, code, it, res = _run_nk(F, K, Q, P0, tol, max_newton, kind)
        if code == _OK:
            return RiccatiResult(P, True, Status.OK, "converged", it, float(res), "newton-kleinman")
        if code == _NOT_HURWITZ and it == 0:
            notes.append("warm start not stabilising")
        else:
            notes.append(f"Newton-Kleinman failed after {it} iterations ({_CODE_TEXT[code]})")
    P, code, it, res = _run_cold(F, K, Q, tol, max_newton, kind)
    if code == _OK:
        msg = "converged" if not notes else "; ".join(notes) + "; used the direct solve"
        return RiccatiResult(P, True, Status.OK, msg, it, float(res), "hamiltonian")
    notes.append(f"direct solve failed ({_CODE_TEXT[code]})")

    # Failure path: never return a wrong P.  Fall back to the warm start (or zeros).
    Pfail = np.zeros((n, n)) if P0 is None else _sym_copy(P0)
    res_fail = float(_residual(F, K, Q, Pfail)[0])
    pbh = pbh_test(A, C, alpha, _PBH_CLASSIFY_TOL)
    det, smin = pbh.detectable, pbh.margin_unstable
    if not det:
        msg = (
            "(C, A + alpha I) is not detectable: a mode with Re >= 0 is unobservable "
            f"(relative PBH margin {smin:.3g}); no stabilising solution exists"
        )
        return RiccatiResult(Pfail, False, Status.NOT_DETECTABLE, msg, 0, res_fail, "hamiltonian")
    try:
        Ps = scipy.linalg.solve_continuous_are(F.T, C.T, Q, R)
        if np.all(np.isfinite(Ps)):
            Ps = _sym_copy(Ps)
            res_s, res_r, _, PGP, FP = _residual(F, K, Q, Ps)
            res_s = float(res_s)
            hurwitz = _certify_hurwitz(Ps, PGP, FP) or _closed_loop_hurwitz(F, K, Ps)
            if hurwitz and (res_s <= max(tol, ACCEPT_TOL) or res_r <= _ROUND_TOL):
                msg = "; ".join(notes) + "; solved by scipy" + (
                    f" (residual {res_s:.3g}, accepted below ACCEPT_TOL)" if res_s > tol else "")
                return RiccatiResult(Ps, True, Status.OK, msg, 0, res_s, "scipy")
            notes.append(f"scipy result rejected (residual {res_s:.3g}, Hurwitz {hurwitz})")
        else:
            notes.append("scipy returned non-finite values")
    except (np.linalg.LinAlgError, ValueError) as exc:
        notes.append(f"scipy failed ({exc})")
    return RiccatiResult(Pfail, False, Status.NOT_CONVERGED, "; ".join(notes), 0, res_fail, "scipy")


def _invalid(n, P0, msg):
    P = np.zeros((n, n))
    if P0 is not None:
        try:
            P0a = np.asarray(P0, dtype=np.float64)
            if P0a.shape == (n, n) and np.all(np.isfinite(P0a)):
                P = _sym_copy(P0a)
        except (TypeError, ValueError):
            pass
    return RiccatiResult(P, False, Status.INVALID_INPUT, msg, 0, float("inf"), "newton-kleinman")


def _f64(x):
    return np.ascontiguousarray(x, dtype=np.float64)


def solve_filter_are(A, C, Q, R, alpha=0.0, P0=None, *, tol=1e-10, max_newton=8):
    """Stabilising solution of ``0 = F P + P F^T - P C^T R^-1 C P + Q``, ``F = A + alpha I``.

    Parameters
    ----------
    A : (n, n) system matrix (state-dependent coefficient of the SDRE model).
    C : (m, n) output matrix (a 1-D array is taken as one output row).
    Q : (n, n) symmetric positive definite (process-noise) weight.
    R : (m, m) symmetric positive definite (measurement-noise) weight.
    alpha : float >= 0, prescribed degree of stability.
    P0 : optional (n, n) warm start, e.g. the previous solution.  Newton-Kleinman is run
        from it; if it is not stabilising or Newton does not converge in ``max_newton``
        iterations the direct solve is used instead (``message`` says so).  A non-finite
        ``P0`` is ignored (cold solve, noted in ``message``).
    tol : relative-residual tolerance (see module doc), raised to ``TOL_FLOOR`` if below.
    max_newton : maximum Newton-Kleinman iterations (warm start and polishing).

    Returns
    -------
    RiccatiResult.  Never raises for numerical reasons and never returns NaN; invalid
    input gives ``status="invalid_input"``.
    """
    A = _f64(A)
    C = _f64(C)
    if C.ndim == 1:
        C = C.reshape(1, -1)
    Q = _f64(Q)
    R = _f64(np.atleast_2d(R))
    n = A.shape[0] if A.ndim == 2 else 0
    m = C.shape[0] if C.ndim == 2 else 0
    if P0 is not None:
        P0 = _f64(P0)
    err = None
    if A.ndim != 2 or A.shape != (n, n) or n == 0:
        err = f"A has shape {A.shape}, expected (n, n)"
    elif C.ndim != 2 or C.shape[1] != n or m == 0:
        err = f"C has shape {C.shape}, expected (m, {n})"
    elif Q.shape != (n, n):
        err = f"Q has shape {Q.shape}, expected ({n}, {n})"
    elif R.shape != (m, m):
        err = f"R has shape {R.shape}, expected ({m}, {m})"
    elif P0 is not None and P0.shape != (n, n):
        err = f"P0 has shape {P0.shape}, expected ({n}, {n})"
    elif not (float(alpha) >= 0.0 and math.isfinite(float(alpha))):
        err = f"alpha = {alpha} must be finite and >= 0"
    if err is not None:
        return _invalid(n, P0, err)
    Linv, rok = _chol_inv(R)
    if not rok:
        return _invalid(n, P0, "R is not symmetric positive definite (or not finite)")
    F, K, pcode = _prep(A, C, Q, Linv, float(alpha))
    if pcode != 0:
        why = "A, C or Q has non-finite entries" if pcode == 1 else "Q is not symmetric"
        return _invalid(n, P0, why)
    if not np.array_equal(Q, Q.T):
        Q = _sym_copy(Q)
    notes = []
    if P0 is not None and not np.all(np.isfinite(P0)):
        P0 = None
        notes.append("warm start has non-finite entries and was ignored")
    tol = max(float(tol), TOL_FLOOR)
    return _solve_prepared(F, K, Q, R, A, C, float(alpha), P0, tol, int(max_newton), notes=notes)


class RiccatiSolver:
    """Stateful warm-starting filter-ARE solver for one SDRE observer.

    ``Q`` (n x n), ``R`` (m x m) and ``alpha`` are fixed at construction (validated there,
    ``ValueError`` if invalid).  Each :meth:`solve` takes the current ``A`` and ``C`` and
    runs Newton-Kleinman from the last *good* ``P``; it falls back to the direct solve
    when that warm start is not stabilising or Newton does not converge (``method`` and
    ``message`` of the result say what happened).  The first call is a direct solve.  A
    failed solve leaves the stored warm start unchanged and returns it with ``ok=False``.

    ``extrapolate=True`` (opt-in) first tries the linear predictor ``2 P_k - P_{k-1}`` of
    the last two good solutions, used only if its ARE residual is smaller than that of
    ``P_k``; if Newton fails from it, the normal path from ``P_k`` follows.  On a smooth
    trajectory sampled finely this typically saves one of the two Newton iterations; on
    a random walk it gains nothing and costs two residual evaluations.
    """

    def __init__(self, n, m, Q, R, alpha, tol=1e-10, max_newton=8, *, extrapolate=False):
        self.n = int(n)
        self.m = int(m)
        Q = _f64(Q)
        R = _f64(np.atleast_2d(R))
        if Q.shape != (self.n, self.n) or R.shape != (self.m, self.m):
            raise InputError("Q/R", (Q.shape, R.shape), f"weights of shapes ({n},{n}) / ({m},{m})")
        if not np.all(np.isfinite(Q)) or np.max(np.abs(Q - Q.T)) > 1e-10 * max(
            1.0, np.max(np.abs(Q))
        ):
            raise InputError("Q", "non-finite or asymmetric", "a finite symmetric state weight")
        self.Q = _sym_copy(Q)
        self._Linv, rok = _chol_inv(R)
        if not rok:
            raise InputError("R", "not SPD", "a symmetric positive definite output weight")
        self.R = _sym_copy(R)
        self.alpha = float(alpha)
        if not (self.alpha >= 0.0 and math.isfinite(self.alpha)):
            raise InputError("alpha", alpha, "a finite decay shift >= 0 [1/s]")
        self.tol = max(float(tol), TOL_FLOOR)
        self.max_newton = int(max_newton)
        self.extrapolate = bool(extrapolate)
        self._P = None
        self._Pprev = None
        self.last = None  #: the last RiccatiResult

    @property
    def P(self):
        """Current warm start: the last good solution (None before the first one)."""
        return self._P

    def reset(self, P=None):
        """Forget the warm start, or replace it by ``P``."""
        self._P = None if P is None else _sym_copy(_f64(P))
        self._Pprev = None

    def _try_predictor(self, F, K):
        """Newton-Kleinman from 2 P_k - P_{k-1} if that is the better start, else None."""
        Ph = 2.0 * self._P - self._Pprev
        try:
            if _residual(F, K, self.Q, Ph)[0] >= _residual(F, K, self.Q, self._P)[0]:
                return None
        except _KERNEL_ERRORS:
            return None
        P, code, it, res = _run_nk(F, K, self.Q, Ph, self.tol, self.max_newton, 0)
        if code != _OK:
            return None
        return RiccatiResult(
            P, True, Status.OK, "converged (extrapolated warm start)", it, float(res), "newton-kleinman"
        )

    def solve(self, A, C) -> RiccatiResult:
        """Solve the filter ARE for the current ``A`` (n x n) and ``C`` (m x n)."""
        n, m = self.n, self.m
        A = _f64(A)
        C = _f64(C)
        if C.ndim == 1 and m == 1:
            C = C.reshape(1, -1)
        if A.shape != (n, n) or C.shape != (m, n):
            res = _invalid(n, self._P, f"A {A.shape} / C {C.shape}, expected ({n},{n}) / ({m},{n})")
        else:
            F, K, pcode = _prep(A, C, self.Q, self._Linv, self.alpha)
            if pcode != 0:
                res = _invalid(n, self._P, "A or C has non-finite entries")
            else:
                res = None
                if self.extrapolate and self._Pprev is not None:
                    res = self._try_predictor(F, K)
                if res is None:
                    res = _solve_prepared(
                        F, K, self.Q, self.R, A, C, self.alpha, self._P, self.tol, self.max_newton
                    )
        if res.ok:
            self._Pprev = self._P
            self._P = res.P.copy()
        else:
            self._Pprev = None
        self.last = res
        return res
