"""What the Kalman filters (:mod:`~tendoscope.estimation.ekf`, :mod:`~tendoscope.estimation.ukf`)
need of a system, and the shared continuous-discrete machinery.

A *system* for the filters is ``x' = f(x, u) + noise`` (process noise of spectral density
``Qc`` [x-unit^2/s]), sampled ``y_k = h(x_k) + v_k`` (``v_k`` of covariance ``R``). It offers
``nx``, ``ny``, ``f(x, u_a, u_e)``, ``jacobian(x, u_a, u_e)`` (df/dx), ``linear_part(x,
u_a, u_e)`` (a cheaper matrix with the stiff part of ``df/dx``; the UKF uses it only to
step stably), ``h(x)`` and ``H(x)`` (dh/dx).

:class:`GVSSystem` is the GVS model (optionally with the unknown load of
:class:`~tendoscope.estimation.load.LoadAugmentation`); :class:`LinearSystem` is
``x' = A x + B u``, ``y = C x`` (tests, and comparison with textbook filters).

Discretisation between samples (both filters)
----------------------------------------------
Over a sample interval ``h`` the inputs ``u_a``, ``u_e`` are interpolated linearly between
the two samples (first-order hold, as the SDRE observer does) and the state advanced by one
exponential-Euler step with the linearisation ``J``::

    x(t + h) = x + h phi1(h J) f(x, u_{k-1}) + h phi2(h J) (f(x, u_k) - f(x, u_{k-1})),
    phi1(z) = (e^z - 1) / z,   phi2(z) = (e^z - 1 - z) / z^2

exact for linear systems (``f`` is affine in the inputs) and stable for the stiff modes of
the rod at any ``h``; the discrete covariance of the process noise is
``Qd = int_0^h e^{J s} Qc e^{J^T s} ds``. All of them come from
:func:`~tendoscope.estimation._linalg.discretise`: scaling and squaring of the Van Loan
block, stable at any ``h |lambda|`` (a single exponential of the whole interval contains
``e^{+h |lambda|}`` and loses all precision beyond ``h |lambda|`` of about 35, which every
elongation or shear mode exceeds at 100 Hz; ``benchmarks/process_noise.py``).

Covariance on stiff bases: the Jacobian of the step
----------------------------------------------------
The covariance follows the Jacobian of the step the mean takes, not ``e^{h J}`` of the
frozen ``J``: with ``G0 = h phi1(h J)``, the step ``x + G0(J(x)) f(x)`` has the Jacobian
``I + G0 J + (dG0/dx) f``. For a mode with ``h |lambda| >> 1`` the step is a Newton step onto
the quasi-static manifold (``G0 -> -J^-1``) and the last term is of order one: the stiff
coordinates end on the manifold of the *end* of the interval. To first order in the change
of ``J`` along the step (``int_0^h e^{J (h - s)} (J(x(s), u(s)) - J) ds``, weighted at
``s = h`` for the stiff modes), it is ``Phi = I + G0 J_1`` with ``J_1`` the linearisation at
the predicted mean and the present inputs (the augmented states' own rows held, as their
model is over the step). Where ``h`` times the spectral radius of ``J`` is at most
:data:`STIFF_STEP`, ``e^{h J}`` differs from it by ``O(h^2)`` and is kept (one model
linearisation less). ``benchmarks/nees.py``: on ``compliance:ky=5,ex=1`` (``h |lambda|`` up
to 600) the frozen ``e^{h J}`` gave an EKF NEES of about 100 for 17 states, the finite-
difference Jacobian of the step 39, ``I + G0 J_1`` the same. On a stiff step the mean
takes :data:`STIFF_SUBSTEPS` re-linearised substeps (one second-order step over the
interval is off by many stationary standard deviations of the stiff modes: NEES 966 for 16
states without load estimation, 17 with the substeps).

Curvature of a stiff step along the load
-----------------------------------------
With an unknown load the EKF's stiff step also takes the second-order terms of the step
along the load's uncertainty (:meth:`KalmanFilterBase._load_curvature`). The stiff
coordinates sit on the quasi-static manifold of the slow coordinates and the load, which is
curved in the load (load stiffness ``d(Bw w)/dq``, the geometry of the rod), while their
conditional spread is only ``sigma^2 / 2 lambda`` (process noise ``sigma``): with a load
uncertainty of 0.017 N on ``compliance:ky=5,ex=1`` the second-order term of the step,
``F''[e_w, e_w] / 2``, is several conditional standard deviations. It does not shrink with
the process noise, so a linearised covariance (exact to first order: the step's Jacobian
``I + h phi1(h J) J_1`` agrees with the finite-difference Jacobian of the fine reference flow,
and the substeps' mean with it, to well below one conditional standard deviation) is
overconfident along the stiff directions by a fixed amount over ``sigma^2``
(``benchmarks/nees.py``, one seed, 17 states: NEES 35 at ``sigma`` = 1e-4, about 200 at 1e-5).
The terms along the load's regression directions (the spread of the state that the load's
uncertainty carries) are the covariance term of a second-order filter restricted to them,
``dP = d d^T / 2`` from the second difference ``d`` of the step, exact for a quadratic step
(``tests/test_stiff_load_curvature.py``): NEES 20 for 17 states at 1e-4 (the mean term
``d / 2`` as well: 19.7; it is left out, so that the term never moves the estimate, only
widens ``P``, which is positive semi-definite). ``2 n_w`` model linearisations more per
stiff sample with ``n_w`` load components (one on each side of each direction). The UKF's
points carry the curvature themselves, but the default
``"simplex"`` set has the wrong fourth moments along the load (NEES 27.5, seeds 1-3): on a
stiff step with a load it takes the symmetric degree-5 Gauss-Hermite points on the load's
regression directions (:meth:`~tendoscope.estimation.ukf.UKF.load_sigma_points`: one point
more for one component, ``2 n_w^2 - n_w`` more for ``n_w``; NEES 20.6, exact on the toy).

A non-finite or diverged state
------------------------------
A step that gives non-finite numbers, a covariance that is no longer positive definite, or a
state beyond :data:`~tendoscope.limits.MAX_STATE` holds the estimate, restarts the
covariance from ``P0`` and reports the estimator's own status ``diverged`` with a message
naming the filter and the time.
"""

from __future__ import annotations

import warnings

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError
from tendoscope.estimation._linalg import affine_flow, discretise, discretise_flow
from tendoscope.estimation.base import STATUS_DIVERGED, STATUS_OK, Estimate, Estimator
from tendoscope.estimation.filter_systems import GVSSystem, LinearSystem  # noqa: F401 (re-exported)
from tendoscope.estimation.load import LoadAugmentation, filter_load_noise
from tendoscope.model.measurement import TENDON_LENGTH_STD_M, filter_std

DEFAULT_MEASUREMENT_NOISE_M = TENDON_LENGTH_STD_M
"""[m] default standard deviation of an output of a :class:`LinearSystem` (test systems).
On a GVS model the default is the measurement's noise against the model,
:func:`~tendoscope.model.measurement.filter_std`: a declared tendon noise as given, else the
sensor's 3e-4 m with :data:`~tendoscope.model.measurement.TENDON_MODEL_ERROR_M` (2 mm) in
quadrature (docs/estimators.md, "Default noises")."""

STIFF_SUBSTEPS = 4
"""Exponential-Euler substeps of a stiff prediction (:data:`STIFF_STEP`), each re-linearised
at its start: the mean of one second-order step over the whole interval is off by hundreds
of standard deviations of the stiff modes' stationary spread (``compliance:ky=5,ex=1``
without load, ``benchmarks/nees.py``: mean NEES 388 for 16 states with one step, 38 with 2,
17 with 4, 16 with 10 substeps)."""

STEP_CORRECTION_MAX = 1.0
"""Largest size of the first-order step-Jacobian correction ``h phi1(h J) (J_1 - J)`` of a
stiff prediction relative to the step's ``Phi``, both on the spread of the state
(:meth:`KalmanFilterBase._step_correction`): a correction as large as ``Phi`` itself is no
longer a first-order term. On the NEES runs (``benchmarks/nees.py``) the ratio has a median
of 0.02-0.04 and reaches 1.3 only at the first sample; in the first sample of the prototype
from a straight start with the default ``P0`` (``tests/test_tendon_effects.py``) it is 12,
where the UKF's points diverged without the bound."""

CURVATURE_MAX = 1.0
"""Largest size of the second-order term of a stiff step along a load direction relative to
its first-order term (:meth:`KalmanFilterBase._load_curvature`; norms of ``F''[v, v] / 2``
and ``F'[v]`` on the load's spread ``v``): beyond it the step is not near-quadratic along
the load over its spread and the term is left out. From the straight start of the shipped
example on ``compliance:ky=5,ex=1`` with ``--load tip`` and the default ``P0`` (0.5 N on the
load) it reaches 11 in the first samples (median 0.09 over the run); on the NEES runs
(``benchmarks/nees.py``, ``compliance:ky=5,ex=1``) median 0.035, at most 0.62. With a bound
of 0.1 (30 % of the NEES samples left out) the NEES was 25 instead of 20."""

STIFF_STEP = 20.0
"""``h`` times the spectral radius of ``df/dx`` (the largest seen since the last reset,
re-taken every :data:`STIFF_RECHECK` samples while the steps are not stiff) above which a
prediction propagates the covariance with the Jacobian of its step (module docstring,
covariance on stiff bases; one more model linearisation per sample). Below it the
difference is ``O(h^2)``: the step is not stiff. 20: the stiff elongation and shear modes
(``h |lambda|`` 65-830 at 100 Hz) are above, the bending bases of the bench (11 for
``ky=2,kz=2,ex=0`` on the paper's three-tendon robot) below."""

STIFF_RECHECK = 25
"""Samples between two measurements of the spectral radius of ``df/dx`` while the steps are
not stiff (:data:`STIFF_STEP`; one eigenvalue solve of the ``2n`` block, 10-40 us). The
radius moves with the shape and the tension: on the three-tendon circle run with
``ky=2,kz=2,ex=0`` ``h rho`` is 12 at the start and 17.7-18.5 along the run, on the example
with ``compliance:ky=5,ex=1`` 296-2038; once a step is stiff the filter stays on the stiff
path until the next reset."""

DEFAULT_Q_NOISE = 1e-3
"""[q-unit/sqrt(s)] default process-noise intensity on each generalised coordinate."""

DEFAULT_QDOT_NOISE = 3.0
"""[q-unit/s/sqrt(s)] default process-noise intensity on each generalised rate without load
estimation: unmodelled generalised accelerations (basis truncation and the unknown loads,
which it must absorb)."""

DEFAULT_QDOT_NOISE_WITH_LOAD = 0.3
"""[q-unit/s/sqrt(s)] the same with load estimation, where the load state takes up the
unknown forces (a larger value lets the rates absorb them instead, and the load estimate
wanders)."""

DEFAULT_P0_Q = 0.1
"""[q-unit] default initial standard deviation of ``q``. Larger values spread the UKF's
sigma points over strongly bent shapes at the first sample (0.5 rad made it diverge on the
fig. 3 start and on the shipped example); the first correction still removes an initial
error of 0.8 rad (fig. 3)."""
DEFAULT_P0_QDOT = 1.0
"""[q-unit/s] default initial standard deviation of ``qdot``."""
DEFAULT_P0_LOAD = 0.5
"""[N] default initial standard deviation of an unknown force component (moments: times
``L``, [N*m])."""


class _Diverged(Exception):
    """A filter step left the state non-finite or beyond the state bound."""


def ekf_step(J, Qc, f0, df, h):
    """``(dx, Phi, Qd)`` over ``h`` (module docstring): ``dx = h phi1(h J) f0 + h phi2(h J) df``
    (``df = f(x, u_k) - f(x, u_{k-1})``, the first-order hold of the inputs),
    ``Phi = e^{h J}`` and ``Qd``, from :func:`~tendoscope.estimation._linalg.discretise`
    (stable for stiff ``J`` at any ``h``)."""
    Phi, Qd, G0, G1 = discretise(J, Qc, np.ascontiguousarray(np.stack([f0, df], axis=1)), h)
    return G0[:, 0] + G1[:, 1], Phi, Qd


def flow_matrices(J, Qc, h, d):
    """``(Phi, Qd, h phi1(h J), h phi2(h J) d)`` over ``h`` (``d`` (N,): the input change,
    the UKF's shared step and the stiff EKF step), from the smaller block of
    :func:`~tendoscope.estimation._linalg.discretise_flow`."""
    return discretise_flow(np.ascontiguousarray(J), np.ascontiguousarray(Qc),
                           np.ascontiguousarray(d, dtype=float), h)


def covariance(W, size, name, unit):
    """A covariance from a scalar standard deviation, a diagonal of standard deviations or a
    full matrix (checked symmetric positive definite)."""
    W = np.asarray(W, dtype=float)
    if W.ndim <= 1 and not (np.all(np.isfinite(W)) and np.all(W > 0)):
        raise InputError(name, W.tolist(), f"standard deviations > 0 [{unit}]")
    if W.ndim == 0:
        W = float(W) ** 2 * np.eye(size)
    elif W.ndim == 1 and W.shape == (size,):
        W = np.diag(W**2)
    if W.shape != (size, size) or not np.all(np.isfinite(W)):
        raise InputError(name, W.shape, f"a standard deviation [{unit}], {size} of them, or a {size}x{size} covariance")
    W = 0.5 * (W + W.T)
    if np.linalg.eigvalsh(W).min() <= 0:
        raise InputError(name, "not positive definite", "positive standard deviations or an SPD covariance")
    return W


def default_noises(system, process_noise=None, P0=None):
    """``(Qc, P0)`` for a :class:`GVSSystem` from the documented defaults (the load block
    from ``load.noise`` [N/sqrt(s)] (default :func:`~tendoscope.estimation.load.filter_load_noise`) and :data:`DEFAULT_P0_LOAD`)."""
    n = system.n
    load = system.load
    offset = getattr(system, "offset", None)   # load-cell offset drifts (estimation/offset.py)
    if process_noise is None:
        sd = np.r_[np.full(n, DEFAULT_Q_NOISE),
                   np.full(n, DEFAULT_QDOT_NOISE if load is None else DEFAULT_QDOT_NOISE_WITH_LOAD)]
        if load is not None:
            sd = np.r_[sd, load.noise(filter_load_noise(load, system.ny))]
        if offset is not None:
            sd = np.r_[sd, offset.noise()]
        Qc = np.diag(sd**2)
    else:
        Qc = covariance(process_noise, system.nx, "process_noise", "x-unit/sqrt(s)")
    if P0 is None:
        sd = np.r_[np.full(n, DEFAULT_P0_Q), np.full(n, DEFAULT_P0_QDOT)]
        if load is not None:
            sd = np.r_[sd, DEFAULT_P0_LOAD * load.scale]
        if offset is not None:
            sd = np.r_[sd, offset.p0()]
        P = np.diag(sd**2)
    else:
        P = covariance(P0, system.nx, "P0", "x-unit")
    return Qc, P


class KalmanFilterBase(Estimator):
    """Shared sample handling of the EKF and UKF: at each sample ``t_k`` predict from
    ``t_{k-1}`` with the inputs interpolated linearly from ``t_{k-1}`` to ``t_k``, then correct with ``y_a(t_k)`` (the
    first sample only corrects). ``model`` may be a :class:`GVSModel` (the filter builds a
    :class:`GVSSystem`, with ``load``) or, for tests, a :class:`LinearSystem`.

    ``measurement``: what the readings are (:mod:`tendoscope.model.measurement`; default
    the tendon lengths); ``measurement_noise``: standard deviation(s) of the readings, in
    their units, or their covariance (default
    :func:`~tendoscope.model.measurement.filter_std`: about 2 mm per tendon); ``process_noise``: intensities [x-unit/sqrt(s)] of ``x = [q, qdot(, w)]``
    (the spectral density is their square) or a covariance density; ``P0``: initial standard
    deviations or covariance. Defaults: the ``DEFAULT_*`` constants of this module and
    ``load.noise``. A step that gives non-finite numbers, a state beyond
    :data:`~tendoscope.limits.MAX_STATE` or a covariance that is no longer positive definite
    (UKF Cholesky) holds the estimate, restarts the covariance from ``P0`` and reports the
    status ``diverged`` with a warning naming the filter and the time."""

    def __init__(self, model, process_noise=None, measurement_noise=None,
                 P0=None, x0=None, load=None, measurement=None):
        if isinstance(model, LinearSystem):
            self.model = None   # a test system, not a GVSModel: Estimator.__init__'s check does not apply
            self.system = model
            self.Qc = covariance(1.0 if process_noise is None else process_noise, model.nx,
                                 "process_noise", "x-unit/sqrt(s)")
            self.P0 = covariance(1.0 if P0 is None else P0, model.nx, "P0", "x-unit")
        else:
            super().__init__(model, measurement)
            if load is not None and load.model is not model:
                raise InputError("load", "another model", "an augmentation of the estimator's model")
            make = getattr(load, "filter_system", None)   # the offset drifts (estimation/offset.py)
            self.system = GVSSystem(model, load, self.measurement) if make is None else make(self.measurement)
            self.Qc, self.P0 = default_noises(self.system, process_noise, P0)
        self.load = load
        self.nx = self.system.nx
        if measurement_noise is None:  # the readings' noise against the model (about 2 mm per tendon)
            measurement_noise = (DEFAULT_MEASUREMENT_NOISE_M if self.model is None
                                 else filter_std(self.system.measurement))
        self.R = covariance(measurement_noise, self.system.ny, "measurement_noise", "m")
        self.reset(x0)

    def reset(self, x0=None, t0=None):
        nx = self.nx
        nq = nx if self.model is None else 2 * self.model.n
        x0 = np.zeros(nq) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (nq,) or not np.all(np.isfinite(x0)):
            raise InputError("x0", x0.shape, f"a finite initial estimate [q, qdot] of {nq} values")
        self.x = np.concatenate([x0, np.zeros(nx - nq)])
        self.P = self.P0.copy()
        self.t = t0
        self._prev = None
        self._rate = None   # largest spectral radius of df/dx [1/s] seen since the reset (STIFF_STEP)
        self._rate_age = 0  # predictions since it was last measured (STIFF_RECHECK)
        self.innovation = np.zeros(self.system.ny)
        self.S = None

    def warmup(self) -> float:
        import time

        t0 = time.perf_counter()
        x, P = self.x.copy(), self.P.copy()
        ua = np.zeros(self.system.ny if self.model is None else self.model.n_a)
        ue = None if self.model is None else self.model.system.default_u_e
        try:
            self.predict(1e-3, ua, ue, ua, ue)
            self.correct(self.system.h(self.x))
        except (np.linalg.LinAlgError, FloatingPointError, _Diverged, InputError):
            pass   # the same failure in update() is the estimator's status (diverged), not a traceback
        finally:
            self.x, self.P = x, P
            self._rate, self._rate_age = None, 0   # the warm-up's rate is not the run's
        return time.perf_counter() - t0

    def _check_sample(self, t, y_a, u_a, u_e):
        if self.model is not None:
            return super()._check_sample(t, y_a, u_a, u_e)
        y = np.asarray(y_a, dtype=float).reshape(-1)
        u = np.asarray(u_a, dtype=float).reshape(-1)
        if y.shape != (self.system.ny,) or not np.all(np.isfinite(y)):
            raise InputError("y_a", y.tolist(), f"{self.system.ny} finite outputs")
        return float(t), y, u, None

    def update(self, t, y_a, u_a, u_e=None) -> Estimate:
        t, y, u, ue = self._check_sample(t, y_a, u_a, u_e)
        if self._prev is not None and not t > self.t:
            raise InputError("t", t, f"a time later than the previous sample ({self.t} s)")
        status, msg = STATUS_OK, ""
        x_old = self.x.copy()
        why = "non-finite values or a covariance that lost positive definiteness"
        try:
            if not self._sane():   # e.g. a state set from outside: never into the model's calls
                raise _Diverged
            if self._prev is not None:
                self.predict(t - self.t, *self._prev, u, ue)
                if not self._sane():
                    raise _Diverged
            drop = self._slack_mask(u, y)
            if drop is None:
                self.correct(y)
            else:
                self._correct_kept(y, ~drop)
            ok = self._sane() and bool(np.all(np.isfinite(self.P)))
        except (np.linalg.LinAlgError, FloatingPointError, _Diverged, InputError):
            # InputError here: the model refused an intermediate state (a sigma point or a
            # predicted state beyond limits.MAX_STATE), i.e. the filter blew up
            ok = False
        if ok is False and np.all(np.isfinite(self.x)) and not self._sane():
            why = f"a state beyond |x_i| = {limits.MAX_STATE:g} (limits.MAX_STATE)"
        if not ok:
            # hold the estimate; restart the covariance from P0 so that the next samples
            # can pull the filter back (a covariance that lost definiteness would fail again)
            self.x, self.P = x_old, self.P0.copy()
            status = STATUS_DIVERGED
            msg = (f"{self.name} diverged at t = {t:.4f} s ({why}); "
                   "estimate held, covariance restarted from P0")
            warnings.warn(msg, RuntimeWarning, stacklevel=2)
        self.t = t
        self._prev = (u, ue)
        return self._estimate(t, status, msg)

    def _sane(self) -> bool:
        """The state is finite and within :data:`~tendoscope.limits.MAX_STATE` (generalised
        coordinates and rates; the load components likewise)."""
        x = self.x
        return bool(np.all(np.isfinite(x))) and (x.size == 0 or float(np.abs(x).max()) <= limits.MAX_STATE)

    def _estimate(self, t, status, msg) -> Estimate:
        x = self.x
        if self.model is None:
            return Estimate(t, x.copy(), np.zeros(0), status, msg, None, None, self.P.copy(),
                            self.innovation.copy())
        n = self.model.n
        load = None if self.load is None else self.load.estimate(x[2 * n:])
        return Estimate(t, x[:n].copy(), x[n:2 * n].copy(), status, msg, self.model, load,
                        self.P.copy(), self.innovation.copy())

    def _correct_kept(self, y, keep):
        """:meth:`correct` with only the outputs ``keep`` (a boolean mask): the others (slack
        tendons) are left out of this sample, as with an infinite ``R`` for them."""
        innov = np.zeros(len(y))
        if keep.any():
            full = (self.system, self.R)
            self.system, self.R = _KeptOutputs(self.system, keep), self.R[np.ix_(keep, keep)]
            try:
                self.correct(y[keep])
            finally:
                self.system, self.R = full
            innov[keep] = self.innovation
        self.innovation = innov

    def _stiff(self, J, h) -> bool:
        """Whether the step over ``h`` is stiff (:data:`STIFF_STEP`): ``h`` times the largest
        spectral radius of ``J`` seen since the reset, measured again every
        :data:`STIFF_RECHECK` predictions until a step is stiff."""
        if self._rate is None or (h * self._rate <= STIFF_STEP and self._rate_age >= STIFF_RECHECK):
            rho = float(np.abs(np.linalg.eigvals(J)).max())
            self._rate = rho if self._rate is None else max(self._rate, rho)
            self._rate_age = 0
        self._rate_age += 1
        return h * self._rate > STIFF_STEP

    def _relinearise(self, x1, u_a, u_e, u_a1, u_e1, J):
        """``(J_1, f_1, df_1)`` of :meth:`GVSSystem.linearise` at ``x1``, with the rows of the
        augmented states (load, offsets) those of ``J``: their model (the load model's
        decay ``_leak``) is taken once per prediction and held over it (module docstring,
        covariance on stiff bases)."""
        sysm = self.system
        keep = getattr(sysm, "_leak", None)
        try:
            J1, f1, df1 = sysm.linearise(x1, u_a, u_e, u_a1, u_e1)
        finally:
            if keep is not None:
                sysm._leak = keep
        if self.model is not None:
            n2 = 2 * self.model.n
            J1[n2:] = J[n2:]
            f1[n2:] = J[n2:] @ x1
            df1[n2:] = 0.0
        return J1, f1, df1

    def _substeps(self, x, J, f0, df, h, u_a, u_e, u_a1, u_e1):
        """``(x(h), J_1)``: the mean over ``h`` in :data:`STIFF_SUBSTEPS` exponential-Euler
        substeps, each re-linearised at its start (``J``, ``f0``, ``df``: the linearisation
        of the whole interval at ``x``), and the linearisation ``J_1`` at the end with the
        present inputs (:meth:`_relinearise`, the augmented rows held)."""
        m = STIFF_SUBSTEPS
        hold = self._hold
        Jk, fk, dfk = J, f0, df / m   # f is affine in the inputs: the change over a substep
        zero = np.zeros(len(x))
        for j in range(m):
            # the substep's mean alone (affine_flow: no covariance block, 4x cheaper than ekf_step)
            x = x + affine_flow(np.ascontiguousarray(Jk), fk, fk + dfk, h / m, zero)
            a, b = (j + 1) / m, min((j + 2) / m, 1.0)
            Jk, fk, dfk = self._relinearise(x, hold(a, u_a, u_a1), hold(a, u_e, u_e1),
                                            hold(b, u_a, u_a1), hold(b, u_e, u_e1), J)
        return x, Jk

    def _load_states(self):
        """The slice of the estimated load's states in ``x``, or ``None`` without a load
        (:class:`~tendoscope.estimation.load.LoadAugmentation`; a test system names its
        unknown-input states by a slice ``load_states``)."""
        load = self.load
        if self.model is None:
            return getattr(self.system, "load_states", None)
        if isinstance(load, LoadAugmentation) and load.n_w:
            return slice(2 * self.model.n, 2 * self.model.n + load.n_w)
        return None

    def _load_curvature(self, x, P, h, u_a, u_e, u_a1, u_e1, lin=None):
        """``dP``: the covariance term of the second order of a stiff step along the
        estimated load (module docstring, curvature of a stiff step along the load), from the
        second differences ``d_j = F(x + v_j) + F(x - v_j) - 2 F(x)`` of the one-step
        exponential-Euler map ``F`` (each side linearised at its own start) along the load's
        regression directions ``v_j = P_{:,w} L_w^-T e_j`` (``P_ww = L_w L_w^T``: the state's
        spread that the load's uncertainty carries): ``dP = sum_j d_j d_j^T / 2`` (exact for
        a quadratic map and a Gaussian along ``v_j``; the mixed terms between load components
        are left out), over the directions where the term is small against the first-order
        one (:data:`CURVATURE_MAX`); ``lin``: the prediction's ``(J, f0, df)`` at ``x``, if
        taken already. ``None`` without a load or without such a direction
        (load (:class:`~tendoscope.estimation.load.LoadAugmentation`; a test system names its
        unknown-input states by a slice ``load_states``)."""
        sysm = self.system
        w = self._load_states()
        if w is None:
            return None
        keep = getattr(sysm, "_leak", None)
        zero = np.zeros(len(x))

        def step(z, lin=None):
            J, f0, df = sysm.linearise(z, u_a, u_e, u_a1, u_e1) if lin is None else lin
            return affine_flow(np.ascontiguousarray(J), f0, f0 + df, h, zero)

        try:
            Lw = np.linalg.cholesky(P[w, w])
            V = np.linalg.solve(Lw, P[w, :]).T   # columns v_j = P_{:,w} L_w^-T e_j
            F0 = step(x, lin)
            cols = []
            for v in V.T:
                Fp, Fm = step(x + v), step(x - v)
                d = Fp + Fm - 2.0 * F0
                # a second-order term not small against the first-order one (a start far
                # from the stiff manifold with the default P0) is no term of an expansion
                if 0.5 * np.linalg.norm(d) <= CURVATURE_MAX * 0.5 * np.linalg.norm(Fp - Fm):
                    cols.append(d)
        finally:
            if keep is not None:
                sysm._leak = keep   # the load model's decay stays that of the mean (held over the step)
        if not cols:
            return None
        D = np.stack(cols, axis=1)
        D[w] = 0.0   # the load's own model is linear (its rows held over the step)
        return 0.5 * (D @ D.T)

    @staticmethod
    def _step_correction(G0, dJ, Phi, S):
        """``G0 (J_1 - J)``, the first-order change of the step's Jacobian along the step
        (module docstring), or ``None`` where it is not small against the step's own
        ``Phi`` on the spread ``S`` of the state (columns: a square root of ``P``, or the
        sigma points' deviations): ``||C S||_F > STEP_CORRECTION_MAX ||Phi S||_F``, a
        linearisation that changes too much over the interval for a first-order term (a
        violent start-up transient); the frozen ``e^{h J}`` is kept there."""
        C = G0 @ dJ
        return C if np.linalg.norm(C @ S) <= STEP_CORRECTION_MAX * np.linalg.norm(Phi @ S) else None

    def _load_prior(self, J, f0, h):
        """``Qc`` for this prediction: shaped, with the extra decay added to ``J``, ``f0``,
        by the system's detectability-aware load prior where it has one
        (:meth:`GVSSystem.load_prior`), else ``Qc`` as it is."""
        prior = getattr(self.system, "load_prior", None)
        return self.Qc if prior is None else prior(J, f0, self.x, self.Qc, self.R, h)

    @staticmethod
    def _hold(a, u, u1):
        """The input at the fraction ``a`` of the interval (first-order hold)."""
        return None if u is None or u1 is None else (1.0 - a) * np.asarray(u) + a * np.asarray(u1)

    def predict(self, h, u_a, u_e, u_a1, u_e1):  # pragma: no cover - abstract
        """Advance ``x``, ``P`` over ``h`` with the inputs linear from ``(u_a, u_e)`` (the
        previous sample) to ``(u_a1, u_e1)`` (this one)."""
        raise NotImplementedError

    def correct(self, y):  # pragma: no cover - abstract
        raise NotImplementedError


class _KeptOutputs:
    """A view of a system whose output ``h``, ``H`` keep only the rows ``keep`` (the rest of
    the system is the wrapped one's): the filters' correction over the non-slack channels."""

    def __init__(self, system, keep):
        self._s, self._keep = system, keep
        self.ny = int(np.count_nonzero(keep))

    def h(self, x):
        return self._s.h(x)[self._keep]

    def H(self, x):
        return self._s.H(x)[self._keep]

    def h_many(self, X):
        return self._s.h_many(X)[:, self._keep]

    def __getattr__(self, name):
        return getattr(self._s, name)
