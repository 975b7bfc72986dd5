"""SDRE observer (paper Section III.B, eqs. 16-18).

    xhat' = A(xhat) xhat + B(xhat) u + K(xhat) (y - C(xhat) xhat - z(xhat))
    K = P C^T R^-1,   0 = (A + alpha I) P + P (A + alpha I)^T - P C^T R^-1 C P + Q

Discretisation between samples (documented choice)
--------------------------------------------------
At each new sample ``t_k`` the interval ``[t_{k-1}, t_k]`` is split into ``substeps``
equal parts. On each part the SDC matrices, the Riccati solution and the gain are frozen at
the current estimate, and the resulting *linear* observer ODE

    xhat' = (A - K C) xhat + B u(s) + K (y(s) - z)

is solved exactly with one matrix exponential, with ``u`` and ``y`` interpolated linearly
between the two samples (first-order hold). The exponential is exact for the stiff linear
part, so the update is stable for any sample period; the only approximation is freezing the
state dependence over one part (first order in the step). The test
``test_observer_discretisation_matches_continuous`` compares this with a tight-tolerance
integration of the continuous observer (Riccati solved at every right-hand-side call).

Variant ``riccati="differential"`` (the paper's Section III.B title): instead of solving the
algebraic equation (18) at every sample, ``P`` is carried along as a state of the observer
and advanced by the differential Riccati equation
``P' = (A + alpha I) P + P (A + alpha I)^T - P C^T R^-1 C P + Q`` with the same frozen
coefficients, solved exactly over each part through the exponential of the Hamiltonian
``[[F, Q], [C^T R^-1 C, -F^T]]`` (``P = X Y^-1``). It starts from the algebraic solution at
the initial estimate. ``P`` then lags the state-dependent algebraic solution by the
Riccati dynamics' own time scale instead of following it instantly; both converge on the
same scenarios (``test_differential_riccati_variant``).

When the Riccati equation has no stabilising solution at the current estimate (the pair
``(C, A + alpha I)`` is not detectable there) the observer keeps the last valid gain
(status ``gain_fallback``), or, before any valid gain exists, uses no correction (status
``no_gain``); a :class:`RuntimeWarning` names the time and the cause once per episode.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.linalg

from tendoscope import limits
from tendoscope.errors import InputError
from tendoscope.estimation._linalg import expm, observer_flow
from tendoscope.estimation.base import (
    STATUS_DIVERGED,
    STATUS_FALLBACK,
    STATUS_NO_GAIN,
    STATUS_OK,
    Estimate,
    Estimator,
)
from tendoscope.estimation.load import (
    LOAD_SHIFT_GAIN,
    SDRE_LOAD_NOISE,
    SDRE_LOAD_NOISE_FEW_READINGS,
    LoadAugmentation,
)
from tendoscope.estimation.riccati import RiccatiSolver
from tendoscope.model.gvs import GVSModel, check_model
from tendoscope.model.measurement import TENDON_LENGTH_STD_M
from tendoscope.setups.observers import (  # noqa: E402
    SDRE_ALPHA,
    SDRE_LOAD_ALPHA,
    SDRE_LOAD_WEAK_DECAY,
    SDRE_Q,
    SDRE_R,
    SDRE_SUBSTEPS,
)


def default_R(measurement) -> np.ndarray:
    """The default output weight (diagonal, ny): the paper's ``R = 0.1`` for a tendon reading,
    and for every output ``0.1 (std_i / std_t)^2``: each sensor weighted by its noise variance
    relative to the tendon readings' (the paper's weights for tendons alone). ``std_t`` is the
    RMS noise of the measurement's tendon readings (:data:`~tendoscope.model.measurement.TENDON_LENGTH_STD_M`
    by default, or without any), so a bench that declares its tendons' error against the
    model (``# tendon_std:``) weights the other sensors against that error."""
    from tendoscope.model.measurement import is_tendon_lengths, tendon_length_rows

    std = np.asarray(measurement.std, dtype=float)
    if is_tendon_lengths(measurement):   # the tendons alone, whatever their declared noise
        return np.full(measurement.ny, SDRE_R)
    rows, _ = tendon_length_rows(measurement)
    ref = float(np.sqrt(np.mean(std[rows] ** 2))) if len(rows) else TENDON_LENGTH_STD_M
    return SDRE_R * (std / ref) ** 2


def _weight(W, size, name):
    W = np.asarray(W, dtype=float)
    if W.ndim == 0:
        W = float(W) * np.eye(size)
    elif W.ndim == 1:
        W = np.diag(W)
    if W.shape != (size, size) or not np.all(np.isfinite(W)):
        raise InputError(name, W.shape, f"a scalar, a diagonal of {size} or a {size}x{size} matrix")
    if np.linalg.eigvalsh(0.5 * (W + W.T)).min() <= 0:
        raise InputError(name, "not positive definite", "a symmetric positive definite weight")
    return W


class SDREObserver(Estimator):
    """Online SDRE observer for ``model``.

    Parameters
    ----------
    model : GVSModel
        The observer's model (its loads are the known external forces).
    Q, R : float, array
        Weights (paper: ``Q = 10 I``, ``R = 0.1 I``), in the units of ``x = [q, qdot]`` and
        of the outputs (``y_a`` [m]). ``R`` default :func:`default_R` (the paper's for tendon
        readings, each other sensor weighted by its noise).
    alpha : float
        Prescribed decay rate shift [1/s] (paper: 1).
    x0 : array, optional
        Initial estimate ``[q, qdot]`` (default straight at rest).
    substeps : int
        Frozen-coefficient parts per sample interval (default 1).
    riccati : {"algebraic", "differential"}
        Solve eq. (18) at every sample (default), or integrate the differential Riccati
        equation alongside the estimate (see the module docstring).
    load : LoadAugmentation, optional
        Estimate unknown loads too (:mod:`tendoscope.estimation.load`): the state becomes
        ``[q, qdot, w]`` and ``Q`` gets the block ``load_noise^2 I`` for ``w`` (default
        :data:`~tendoscope.estimation.load.SDRE_LOAD_NOISE` where the readings outnumber the
        load components, else :data:`~tendoscope.estimation.load.SDRE_LOAD_NOISE_FEW_READINGS`).
    measurement : Measurement, optional
        What the readings ``y`` are (:mod:`tendoscope.model.measurement`; default the tendon
        length changes): its SDC rows are the output matrix ``C``, its ``ny`` the size of ``y``.
    load_alpha : float, optional
        Decay shift [1/s] along the well-observed directions of ``load`` (attribute
        ``load_alpha``; default
        :data:`~tendoscope.setups.observers.SDRE_LOAD_ALPHA` where the readings outnumber the
        load components, else 0: the load's rate is then set by its weight; ``alpha`` for the
        load-cell offset).
    """

    name = "sdre"

    def __init__(self, model: GVSModel, Q=SDRE_Q, R=None, alpha=SDRE_ALPHA, x0=None,
                 substeps: int = SDRE_SUBSTEPS, riccati: str = "algebraic", load=None, measurement=None,
                 load_alpha=None):
        super().__init__(model, measurement)
        if load is not None and load.model is not model:
            raise InputError("load", "another model", "a LoadAugmentation of the observer's model")
        self.load = load
        if riccati not in ("algebraic", "differential"):
            raise InputError("riccati", riccati, "'algebraic' or 'differential'")
        self.riccati_mode = riccati
        n2 = 2 * model.n
        self.Q = _weight(Q, n2, "Q")
        self.ny = self.output_system.ny
        if load is not None:
            self.Q = scipy.linalg.block_diag(self.Q, np.diag(load.noise(self._load_weight()) ** 2))
            n2 = load.nx
        self.nx = n2
        self.R = _weight(default_R(self.measurement) if R is None else R, self.ny, "R")
        self.alpha = float(alpha)  # validated (InputError) by the RiccatiSolver below
        self.load_alpha = self._load_shift(load_alpha)
        # where the load's shift exceeds alpha, its switch moves up by (load_alpha / alpha)^(1/4)
        # (psi ~ s^4 for small s): along a weak direction the shifted growth rate is then what
        # alpha alone gave, for which LOAD_SHIFT_GAIN was chosen (see _design). The ratio is
        # taken against SDRE_ALPHA at least, the alpha LOAD_SHIFT_GAIN was chosen for: a smaller
        # alpha (0 is valid) would move the switch without bound and the shift never applied
        self._shift_gain = LOAD_SHIFT_GAIN * max(1.0, self.load_alpha / max(self.alpha, SDRE_ALPHA)) ** 0.25
        self._weak_decay = SDRE_LOAD_WEAK_DECAY if isinstance(load, LoadAugmentation) else 0.0
        self.substeps = limits.check_count("substeps", substeps, "substeps")
        self._Rinv = np.linalg.inv(self.R)
        self.riccati = RiccatiSolver(n2, self.ny, self.Q, self.R, self.alpha)
        self._load_meas = None if self.output_system._tendons_only else self.measurement
        self.reset(x0)

    def reset(self, x0=None, t0=None):
        n2 = 2 * self.model.n
        x0 = np.zeros(n2) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (n2,) or not np.all(np.isfinite(x0)):
            raise InputError("x0", x0.shape, f"a finite initial estimate [q, qdot] of {n2} values")
        self.x = np.concatenate([x0, np.zeros(self.nx - n2)])  # unknown loads start at zero
        self.t = t0
        self._prev = None  # (y, u_a, u_e) of the previous sample
        self.K = None      # last valid gain
        self._episode = False
        self.riccati.reset()
        self.last_riccati = None
        self.P = None  # differential mode: the Riccati state

    def warmup(self) -> float:
        """Run every kernel of :meth:`update` once at the current estimate, leaving the
        estimate unchanged; returns the time taken [s] (the JIT compile on first use)."""
        import time

        t0 = time.perf_counter()
        na = self.model.n_a
        w = np.concatenate([np.zeros(na), self.model.system.default_u_e])
        for _ in range(2):  # cold then warm-started Riccati paths
            K, s, _res = self.gain(self.x, w[:na], w[na:])
        if K is None:
            K = np.zeros((self.nx, self.ny))
        y = np.zeros(self.ny)
        observer_flow(s.A, s.B, s.C, s.z, K, w, w, y, y, 1e-3, self.x)
        self.riccati.reset()
        return time.perf_counter() - t0

    def gain(self, x, u_a=None, u_e=None):
        """``(K, sdc, riccati_result)`` at ``x``: the observer gain ``K = P C^T R^-1``
        (``None`` if the Riccati equation has no stabilising solution there)."""
        if self.load is None:
            check_model(self.model)
            x = self.model.check_state(x)
            ua = np.zeros(self.model.n_a) if u_a is None else self.model.check_u_a(u_a)
            return self._gain(self.output_system._sdc(x, ua, self.model.check_u_e(u_e)))
        return self._gain(self._load_decay(self.load.sdc(x, u_a, u_e, measurement=self._load_meas)))

    def _load_decay(self, s):
        """``s`` (the SDC matrices of the last ``load.sdc`` call, changed in place) with the
        load's extra decay :data:`~tendoscope.setups.observers.SDRE_LOAD_WEAK_DECAY` along the
        load directions the readings see only weakly at that state
        (:meth:`~tendoscope.estimation.load.LoadAugmentation.weak_projector`): the observer
        propagates and designs its gain with it, so a persistent tendon-length error of the
        model does not build up into a phantom load there, and a weak direction is a stable
        mode of the design even where part of the load's shift reaches it (issue 19 item 5).
        The load-cell offset and other augmentations are left alone."""
        if self._weak_decay > 0.0:
            n2 = 2 * self.model.n
            s.A[n2:, n2:] -= self._weak_decay * self.load.weak_projector()
        return s

    def _gain(self, s):
        """:meth:`gain` from the SDC matrices ``s``."""
        if self.riccati_mode == "differential" and self.P is not None:
            return self.P @ (s.C.T @ self._Rinv), s, None
        res = self.riccati.solve(self._design(s.A), s.C)
        K = res.P @ (s.C.T @ self._Rinv) if res.ok else None
        if K is not None and self.riccati_mode == "differential":
            self.P = res.P.copy()
        return K, s, res

    def _spare_readings(self) -> bool:
        """Whether ``load`` is a :class:`~tendoscope.estimation.load.LoadAugmentation` whose
        components the readings outnumber (``ny > n_w``): then a load is not the only
        explanation of every reading, and it gets the fast shift and weight
        (:func:`~tendoscope.estimation.load.spare_readings`)."""
        from tendoscope.estimation.load import spare_readings

        return spare_readings(self.load, self.ny)

    def _load_weight(self) -> float:
        """Default load weight (``load_noise`` [N/sqrt(s)]) when the augmentation gives none:
        :data:`~tendoscope.estimation.load.SDRE_LOAD_NOISE` with spare readings, else
        :data:`~tendoscope.estimation.load.SDRE_LOAD_NOISE_FEW_READINGS` (other augmentations,
        the load-cell offset, set their own)."""
        from tendoscope.estimation.load import LoadAugmentation

        if isinstance(self.load, LoadAugmentation) and not self._spare_readings():
            return SDRE_LOAD_NOISE_FEW_READINGS
        return SDRE_LOAD_NOISE

    def _load_shift(self, load_alpha):
        """[1/s] the decay shift along the well-observed load directions: ``load_alpha`` if
        given, else ``max(alpha, SDRE_LOAD_ALPHA)`` for a :class:`~tendoscope.estimation.load.LoadAugmentation`
        whose components the readings outnumber (``ny > n_w``), else 0 for a load (one reading per
        load component: the load then explains every reading exactly, and a shifted load
        converges at ``2 alpha`` or faster whatever its weight, so it follows the model's own
        error; unshifted, its rate is set by its weight,
        :data:`~tendoscope.estimation.load.SDRE_LOAD_NOISE_FEW_READINGS`, and its own decay:
        :data:`~tendoscope.setups.observers.SDRE_LOAD_ALPHA`).
        Other augmentations (the load-cell offset) keep ``alpha``."""
        if load_alpha is not None:
            if not (math.isfinite(float(load_alpha)) and float(load_alpha) >= 0.0):
                raise InputError("load_alpha", load_alpha, "a finite decay shift >= 0 [1/s]")
            return float(load_alpha)
        from tendoscope.estimation.load import LoadAugmentation

        if self._spare_readings():
            return max(self.alpha, SDRE_LOAD_ALPHA)
        if isinstance(self.load, LoadAugmentation):
            return 0.0
        return self.alpha

    def _design(self, A):
        """The matrix whose ``alpha``-shift the Riccati equation uses: ``A`` (the SDC matrix of
        the last ``load.sdc`` call) with the shift taken back out of the weakly observable
        load directions (:meth:`~tendoscope.estimation.load.LoadAugmentation.weak_projector`):
        the prescribed decay ``alpha`` applies to ``[q, qdot]``, ``load_alpha`` to the load
        directions the tendons see well (so a constant load
        there converges at that rate or faster: its bias is about
        ``1 / (1 + load_alpha tau_observed)``, 3 % or less); a direction they barely see keeps
        only its own decay ``1 / tau`` and stays detectable
        (:data:`~tendoscope.estimation.load.LOAD_CORRELATION_TIME`). A shift ``load_alpha``
        above ``alpha`` switches on at a static gain ``(load_alpha / max(alpha,
        SDRE_ALPHA))^(1/4)`` times higher (the switch ``psi`` grows as ``s^4``; ``SDRE_ALPHA``
        the ``alpha`` :data:`~tendoscope.estimation.load.LOAD_SHIFT_GAIN` was chosen for, so
        that ``alpha`` = 0 keeps the load's shift), so along a weak direction it adds no more
        growth than ``alpha`` (or ``SDRE_ALPHA``) did; with :meth:`_load_decay` a weak direction is then a stable
        mode of the design (on main with ``SDRE_LOAD_ALPHA`` = 10/s it grew at up to 1.1/s at
        bent states while barely observable: 150 gain fallbacks on the disk-guided circle run
        with ``--basis ky=4,ex=4 --load tip``)."""
        if self.load is None:
            return A
        n2 = 2 * self.model.n
        A = A.copy()
        W = self.load.weak_projector()
        A[n2:, n2:] -= self.alpha * W   # the solver adds alpha I to all of A
        if self.load_alpha != self.alpha:
            if self.load_alpha > self.alpha and isinstance(self.load, LoadAugmentation):
                W = self.load.weak_projector(self._shift_gain)
            A[n2:, n2:] += (self.load_alpha - self.alpha) * (np.eye(W.shape[0]) - W)
        return A

    def _advance_P(self, s, h):
        """Differential mode: ``P(h)`` of the frozen-coefficient Riccati ODE, exactly."""
        N = self.P.shape[0]
        F = self._design(s.A) + self.alpha * np.eye(N)
        G = s.C.T @ self._Rinv @ s.C
        Ham = np.block([[F, self.Q], [G, -F.T]])
        E = expm(h * Ham)
        X = E[:N, :N] @ self.P + E[:N, N:]
        Y = E[N:, :N] @ self.P + E[N:, N:]
        P = np.linalg.solve(Y.T, X.T).T
        P = 0.5 * (P + P.T)
        if np.all(np.isfinite(P)):
            self.P = P

    def update(self, t, y_a, u_a, u_e=None) -> Estimate:
        t, y, u, ue = self._check_sample(t, y_a, u_a, u_e)
        if self._prev is None:
            self.t = t
            self._prev = (y, u, ue)
            return self._estimate(t, self.x, STATUS_OK, "")
        if not t > self.t:
            raise InputError("t", t, f"a time later than the previous sample ({self.t} s)")
        y0, u0, ue0 = self._prev
        w0 = np.concatenate([u0, ue0])
        w1 = np.concatenate([u, ue])
        m = self.substeps
        h = (t - self.t) / m
        status, msg = STATUS_OK, ""
        x = self.x
        na = self.model.n_a
        drop = self._slack_mask(u, y)
        for j in range(m):
            # first-order hold of inputs and outputs over this part of the interval
            if m == 1:
                wa, wb, ya, yb = w0, w1, y0, y
            else:
                a0, a1 = j / m, (j + 1) / m
                wa, wb = w0 + a0 * (w1 - w0), w0 + a1 * (w1 - w0)
                ya, yb = y0 + a0 * (y - y0), y0 + a1 * (y - y0)
            # x, wa: the observer's own state and the sample checked above
            try:
                if self.load is None:
                    K, s, res = self._gain(self.output_system._sdc(x, wa[:na], wa[na:]))
                else:
                    K, s, res = self._gain(self._load_decay(self.load.sdc(
                        x, wa[:na], wa[na:], checked=False, measurement=self._load_meas)))
            except (np.linalg.LinAlgError, FloatingPointError) as e:   # e.g. a singular mass matrix
                status = STATUS_DIVERGED
                msg = f"sdre diverged at t = {t:.4f} s (model terms at the estimate: {e}); estimate held"
                warnings.warn(msg, RuntimeWarning, stacklevel=2)
                x = self.x
                break
            self.last_riccati = res
            if K is None:
                if self.K is not None:
                    K, status = self.K, STATUS_FALLBACK
                    msg = f"t = {t:.4f} s: Riccati failed ({res.status}: {res.message}); keeping the last valid gain"
                else:
                    K, status = np.zeros((self.nx, self.ny)), STATUS_NO_GAIN
                    msg = f"t = {t:.4f} s: Riccati failed ({res.status}: {res.message}); no valid gain yet, open-loop prediction"
                if not self._episode:
                    warnings.warn(msg, RuntimeWarning, stacklevel=2)
                    self._episode = True
            else:
                self.K = K
                self._episode = False
            if drop is not None:   # slack tendons: their channels get no gain (R -> infinity)
                K = K.copy()
                K[:, drop] = 0.0
            xn = observer_flow(s.A, s.B, s.C, s.z, K, wa, wb, ya, yb, h, x)
            if self.P is not None and self.riccati_mode == "differential":
                self._advance_P(s, h)
            if not math.isfinite(float(xn @ xn)) or float(np.abs(xn).max()) > limits.MAX_STATE:
                status = STATUS_DIVERGED
                why = ("non-finite values" if not math.isfinite(float(xn @ xn)) else
                       f"a state beyond |x_i| = {limits.MAX_STATE:g} (limits.MAX_STATE)")
                msg = f"sdre diverged at t = {t:.4f} s (propagation gave {why}); estimate held"
                warnings.warn(msg, RuntimeWarning, stacklevel=2)
                break
            x = xn
        self.x = x
        self.t = t
        self._prev = (y, u, ue)
        return self._estimate(t, x, status, msg)

    def _estimate(self, t, x, status, msg) -> Estimate:
        n = self.model.n
        load = None if self.load is None else self.load.estimate(x[2 * n:])
        return Estimate(t, x[:n].copy(), x[n:2 * n].copy(), status, msg, self.model, load)

    def continuous_rhs(self, y_fun, u_fun, ue_fun=None):
        """Right-hand side ``f(t, xhat)`` of the continuous observer (eq. 16) with the
        Riccati equation solved at every call, for reference integrations."""

        def f(t, x):
            ua = u_fun(t)
            ue = None if ue_fun is None else ue_fun(t)
            K, s, res = self.gain(x, ua, ue)
            if K is None:
                K = self.K
            return s.A @ x + s.drift + K @ (y_fun(t) - s.C @ x - s.z)

        return f
