"""Common interface, result type and shared helpers of the time integrators.

All integrators solve ``x' = f(t, x)`` forward in time on ``t_span = (t0, tf)``
with ``tf > t0`` and a 1-D float state ``x``.  ``f(t, x)`` must return an array
of the same shape as ``x`` (a list is accepted but costs a conversion per call).

The per-step code of the solvers is written for small states (2..40) and cheap
right-hand sides, where the Python overhead of a step matters as much as the
arithmetic: helpers here are therefore called at most once per step, or only
when something happens (an output time is passed, a progress threshold is
crossed, a failure).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError

__all__ = [
    "Solution",
    "Integrator",
    "Adaptive",
    "Implicit",
    "UsesJacobian",
]

RHS = Callable[[float, np.ndarray], np.ndarray]
JacFn = Callable[[float, np.ndarray], np.ndarray]
ProgressFn = Callable[[float], object]

EPS = float(np.finfo(float).eps)


@dataclass
class Solution:
    """Result of :meth:`Integrator.integrate`.

    ``t`` (K,) output times and ``x`` (K, n) states at those times.  When the
    integration fails (``success`` False), ``t``/``x`` hold the outputs reached
    before the failure (all finite) and ``message`` says what went wrong.
    """

    t: np.ndarray
    x: np.ndarray
    n_steps: int
    n_rejected: int
    n_f_evals: int
    n_jac_evals: int
    success: bool
    message: str
    method: str

    @property
    def status(self):
        """:class:`~tendoscope.status.Status` ``OK`` or ``FAILED`` (= ``success``)."""
        from tendoscope.status import Status

        return Status.of(self.success, Status.FAILED)

    def __repr__(self) -> str:  # the arrays can be huge: keep the repr short
        return (
            f"Solution(method={self.method!r}, success={self.success}, "
            f"t=[{self.t[0] if len(self.t) else '-'} .. {self.t[-1] if len(self.t) else '-'}] "
            f"({len(self.t)} outputs), n_steps={self.n_steps}, n_rejected={self.n_rejected}, "
            f"n_f_evals={self.n_f_evals}, n_jac_evals={self.n_jac_evals}, "
            f"message={self.message!r})"
        )


class Adaptive:
    """Marker: the integrator chooses its step size from an error estimate."""


class Implicit:
    """Marker: the integrator solves (linearly) implicit stage equations."""


class UsesJacobian:
    """Marker: the integrator uses ``jac(t, x)`` (finite differences if none is given)."""


class Integrator(abc.ABC):
    """Abstract time integrator for ``x' = f(t, x)``."""

    name: str = "integrator"

    @abc.abstractmethod
    def integrate(
        self,
        f: RHS,
        t_span: tuple[float, float],
        x0,
        t_eval=None,
        jac: JacFn | None = None,
        progress: ProgressFn | None = None,
    ) -> Solution:
        """Integrate ``x' = f(t, x)`` from ``x(t_span[0]) = x0`` to ``t_span[1]``.

        Parameters
        ----------
        f : callable ``f(t, x) -> dx/dt`` (array of shape ``x.shape``).
        t_span : ``(t0, tf)`` with ``tf > t0``.
        x0 : initial state, 1-D.
        t_eval : optional increasing output times inside ``[t0, tf]``.  Default:
            every accepted step (adaptive) / every step (fixed step), ``t0``
            included.
        jac : optional ``jac(t, x) -> (n, n)`` dense Jacobian ``df/dx``; only
            used by integrators with the :class:`UsesJacobian` marker.
        progress : optional ``progress(fraction)`` callback, called at most
            about 100 times, with fractions in ``[0, 1]`` (last call: 1.0 on
            success).
        """

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_"))
        return f"{type(self).__name__}({opts})"


# --------------------------------------------------------------------------
# shared helpers (private to the integrators package)
# --------------------------------------------------------------------------


def prepare(f: RHS, t_span, x0, t_eval):
    """Validate the inputs; return ``(f, t0, tf, x0, f0, t_eval)``.

    ``f0 = f(t0, x0)`` is returned so that solvers can reuse it (one
    evaluation, counted by the caller).  ``f`` is wrapped only if it does not
    return a float64 array of the right shape.
    """
    try:
        t0, tf = (float(v) for v in t_span)
    except (TypeError, ValueError) as exc:
        raise InputError("t_span", t_span, "a pair (t0, tf) [s]") from exc
    if not (math.isfinite(t0) and math.isfinite(tf)):
        raise InputError("t_span", t_span, "finite times (t0, tf) [s]")
    if not tf > t0:
        raise InputError("t_span", t_span, "tf > t0 (forward integration) [s]")
    x0 = np.array(x0, dtype=float)
    if x0.ndim != 1 or x0.size == 0:
        raise InputError("x0", x0.shape, "a non-empty 1-D state array")
    if not np.isfinite(x0).all():
        raise InputError("x0", nonfinite_detail(x0), "a finite initial state (x0 is not finite)")
    n = x0.size

    f0 = f(t0, x0.copy())
    if not (isinstance(f0, np.ndarray) and f0.dtype == np.float64 and f0.shape == (n,)):
        f0 = np.asarray(f0, dtype=float)
        if f0.size != n:
            raise InputError("f", f"f(t0, x0) returned {f0.size} values (shape {f0.shape})",
                             f"a derivative of the state size {n}")
        f_user = f

        def f(t, x, _f=f_user, _n=n):
            return np.asarray(_f(t, x), dtype=float).reshape(_n)

        f0 = f0.reshape(n)

    if t_eval is not None:
        t_eval = np.array(t_eval, dtype=float).ravel()
        if t_eval.size and not np.isfinite(t_eval).all():
            raise InputError("t_eval", "non-finite times", "finite output times [s]")
        if t_eval.size > 1 and np.any(np.diff(t_eval) < 0):
            raise InputError("t_eval", "unsorted times", "output times sorted in increasing order [s]")
        tol = 4 * EPS * max(abs(t0), abs(tf))
        if t_eval.size and (t_eval[0] < t0 - tol or t_eval[-1] > tf + tol):
            raise InputError("t_eval", (float(t_eval[0]), float(t_eval[-1])),
                             f"output times inside t_span [{t0}, {tf}] s")
        t_eval = np.clip(t_eval, t0, tf)
    return f, t0, tf, x0, f0, t_eval


def nonfinite_detail(x: np.ndarray, name: str = "x", limit: int = 6) -> str:
    """Describe the non-finite components of ``x`` (e.g. ``x[3]=nan, x[7]=inf``)."""
    x = np.asarray(x)
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size == 0:
        return "all components finite"
    parts = [f"{name}[{i}]={x[i]}" for i in bad[:limit]]
    more = f" and {bad.size - limit} more" if bad.size > limit else ""
    return f"{bad.size} of {x.size} components non-finite: " + ", ".join(parts) + more


def nonfinite_message(t: float, x: np.ndarray, fx: np.ndarray | None = None, what="") -> str:
    """Message for a state (or derivative) that became non-finite at time ``t``."""
    msg = f"non-finite state at t={t:.9g}{what}: "
    if x is not None and not np.isfinite(x).all():
        msg += nonfinite_detail(x, "x")
    elif fx is not None and not np.isfinite(fx).all():
        msg = f"f(t, x) returned non-finite values at t={t:.9g}{what}: " + nonfinite_detail(
            fx, "dx/dt"
        )
    else:
        msg += "(values overflowed)"
    return msg


class Progress:
    """Throttled progress reporting: at most ``n_calls + 1`` callbacks.

    Usage in a step loop (cheap when nothing is reported)::

        p_next = prog.next_t               # +inf when there is no callback
        ...
        if t >= p_next:
            p_next = prog.report(t)
    """

    __slots__ = ("cb", "t0", "span", "n", "last", "next_t")

    def __init__(self, cb: ProgressFn | None, t0: float, tf: float, n_calls: int = 100):
        self.cb = cb
        self.t0 = t0
        self.span = tf - t0
        self.n = n_calls
        self.last = -1.0
        self.next_t = math.inf
        if cb is not None:
            self.next_t = t0 + self.span / n_calls

    def report(self, t: float) -> float:
        frac = min(max((t - self.t0) / self.span, 0.0), 1.0)
        self.cb(frac)
        self.last = frac
        k = math.floor(frac * self.n + 1e-9) + 1
        self.next_t = self.t0 + self.span * k / self.n if k <= self.n else math.inf
        if frac >= 1.0:
            self.next_t = math.inf
        return self.next_t

    def start(self) -> None:
        if self.cb is not None:
            self.cb(0.0)
            self.last = 0.0

    def finish(self) -> None:
        if self.cb is not None and self.last < 1.0:
            self.cb(1.0)
            self.last = 1.0


class DenseOutputs:
    """Collects outputs at user times ``t_eval`` while stepping.

    The step loop keeps ``next_te = out.next_te`` and, when an accepted step
    ends at or beyond it, calls ``next_te = out.fill(t_old, t_new, x_new,
    interp)`` where ``interp(theta) -> (n, m)`` evaluates the step's
    continuous extension at ``theta = (t - t_old) / h`` in ``(0, 1]``.
    Points equal to ``t_new`` get ``x_new`` exactly.
    """

    __slots__ = ("t_eval", "x", "i", "next_te")

    def __init__(self, t_eval: np.ndarray, t0: float, x0: np.ndarray):
        self.t_eval = t_eval
        self.x = np.empty((t_eval.size, x0.size))
        i = 0
        while i < t_eval.size and t_eval[i] <= t0:
            self.x[i] = x0
            i += 1
        self.i = i
        self.next_te = t_eval[i] if i < t_eval.size else math.inf

    def fill(self, t_old: float, t_new: float, x_new: np.ndarray, interp) -> float:
        te = self.t_eval
        i = self.i
        j = int(np.searchsorted(te, t_new, side="right"))
        # points strictly inside the step are interpolated, t == t_new is exact
        k = j
        while k > i and te[k - 1] == t_new:
            k -= 1
        if k > i:
            theta = (te[i:k] - t_old) / (t_new - t_old)
            self.x[i:k] = interp(theta).T
        if j > k:
            self.x[k:j] = x_new
        self.i = j
        self.next_te = te[j] if j < te.size else math.inf
        return self.next_te

    def result(self, success: bool):
        """Outputs reached so far (all of them when ``success``)."""
        return self.t_eval[: self.i].copy(), self.x[: self.i].copy()


def set_step_options(obj, rtol, atol, h0, h_max, max_steps) -> None:
    """Validate and store the options every adaptive solver takes: ``rtol``, ``atol``
    (scalars or per component), first step ``h0`` (None: automatic), ``h_max``,
    ``max_steps``; :class:`~tendoscope.errors.InputError` on a bad value."""
    obj.rtol = as_tol(rtol, None, "rtol", floor=100 * EPS)
    obj.atol = as_tol(atol, None, "atol")
    if h0 is not None and not h0 > 0:
        raise InputError("h0", h0, "a first step > 0 [s] (or None: automatic)")
    if not h_max > 0:
        raise InputError("h_max", h_max, "a largest step > 0 [s]")
    if int(max_steps) < 1:
        raise InputError("max_steps", max_steps, "an integer >= 1")
    obj.h0 = h0
    obj.h_max = float(h_max)
    obj.max_steps = int(max_steps)


class StepOutputs:
    """Where an adaptive solver's outputs go: at the user times ``t_eval`` (``dense``, a
    :class:`DenseOutputs`) or, without ``t_eval``, at every accepted step (``ts``/``xs``
    lists); plus the run's :class:`Progress` (started here)."""

    __slots__ = ("dense", "ts", "xs", "prog")

    def __init__(self, t_eval, t0: float, x0: np.ndarray, progress: ProgressFn | None, tf: float):
        self.dense = DenseOutputs(t_eval, t0, x0) if t_eval is not None else None
        self.ts = [t0] if self.dense is None else None
        self.xs = [x0.copy()] if self.dense is None else None
        self.prog = Progress(progress, t0, tf)
        self.prog.start()

    @property
    def next_te(self) -> float:
        return self.dense.next_te if self.dense is not None else math.inf

    def arrays(self, success: bool):
        """``(t, x)`` reached so far; reports completion when ``success``."""
        if self.dense is not None:
            t_out, x_out = self.dense.result(success)
        else:
            t_out, x_out = np.array(self.ts), np.array(self.xs)
        if success:
            self.prog.finish()
        return t_out, x_out


def rms_norm(v: np.ndarray) -> float:
    """Root-mean-square norm of a 1-D or 2-D array (fast for small arrays)."""
    v = v.ravel()
    return math.sqrt(float(np.dot(v, v)) / v.size)


def initial_step(f: RHS, t0, x0, f0, direction_span, order, rtol, atol) -> tuple[float, int]:
    """Hairer-Norsett-Wanner starting step; returns ``(h, n_f_evals)`` (1 evaluation)."""
    scale = atol + np.abs(x0) * rtol
    d0 = rms_norm(x0 / scale)
    d1 = rms_norm(f0 / scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, direction_span)
    x1 = x0 + h0 * f0
    f1 = f(t0 + h0, x1)
    d2 = rms_norm((f1 - f0) / scale) / h0
    if not math.isfinite(d2):
        return h0 * 1e-3, 1
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100 * h0, h1, direction_span), 1


def as_tol(value, n: int | None, name: str, floor: float = 0.0) -> np.ndarray | float:
    """Validate a scalar or per-component tolerance (must be > 0).

    Values below ``floor`` are raised to it.  With ``n=None`` only the values
    are checked (the shape is checked later, when the state size is known).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        v = float(arr)
        if not (v > 0 and math.isfinite(v)) or (name == "rtol" and v >= 1):
            raise InputError(name, value, "a finite tolerance > 0" + (" and < 1" if name == "rtol" else ""))
        return max(v, floor)
    if arr.ndim != 1 or (n is not None and arr.shape != (n,)):
        want = f"({n},)" if n is not None else "(n,)"
        raise InputError(name, arr.shape, f"a scalar tolerance or one of shape {want}")
    if not (np.all(arr > 0) and np.isfinite(arr).all()):
        raise InputError(name, arr.tolist(), "finite tolerances > 0")
    return np.maximum(arr, floor)
