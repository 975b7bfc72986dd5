"""The estimator interface shared by all observers (SDRE now; EKF/UKF later).

An estimator is fed one sample at a time, at the sensor rate::

    est = observer.update(t, y_a, u_a[, u_e])      # -> Estimate

``t`` [s] increasing; ``y_a`` tendon length changes [m] (deformed minus rest, negative when
reeled in); ``u_a`` actuator forces [N] (negative = pulling, ``u_a = -T``); ``u_e`` scales
of the known external loads (default ones). The batch path :meth:`Estimator.run` feeds a
whole recording through the same :meth:`update`.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.limits import MAX_STATE
from tendoscope.model.gvs import GVSModel, check_model
from tendoscope.status import Status

# estimator outcomes (members of the one Status vocabulary, tendoscope.status)
STATUS_OK = Status.OK
STATUS_FALLBACK = Status.GAIN_FALLBACK  # Riccati failed: last valid gain kept
STATUS_NO_GAIN = Status.NO_GAIN         # Riccati failed and no valid gain yet: open-loop prediction
STATUS_DIVERGED = Status.DIVERGED       # propagation gave non-finite numbers: estimate held
STATUSES = (STATUS_OK, STATUS_FALLBACK, STATUS_NO_GAIN, STATUS_DIVERGED)


@dataclass
class Estimate:
    """One estimate at time ``t`` [s]: ``q``, ``qdot`` (generalised coordinates and rates,
    units as in :mod:`tendoscope.model.basis`), ``status`` (one of :data:`STATUSES`) and a
    ``message`` explaining a non-ok status. ``model`` gives the shape on demand. With
    load estimation (:mod:`tendoscope.estimation.load`), ``load`` is the estimated load
    (a :class:`~tendoscope.estimation.load.LoadEstimate`: values, per-component status);
    filters (EKF, UKF) also give the state covariance ``P`` and the ``innovation``
    ``y_a - y_hat`` [m] of this sample."""

    t: float
    q: np.ndarray
    qdot: np.ndarray
    status: Status
    message: str
    model: GVSModel
    load: object = None
    P: np.ndarray | None = None
    innovation: np.ndarray | None = None

    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.q, self.qdot])

    def tip_position(self) -> np.ndarray:
        """Estimated tip position [m], spatial frame (``NaN`` when the estimate is not finite,
        e.g. a diverged custom estimator, or beyond :data:`tendoscope.limits.MAX_STATE`, a
        blow-up: no tip is invented)."""
        return _tip_or_nan(self.model, self.q)

    def tip_pose(self):
        """Estimated tip ``(position [m], rotation)`` in the spatial frame."""
        return self.model.tip(self.q)

    def shape(self, n_stations: int = 41):
        """Estimated centre line ``(X (n,), r (n, 3))`` [m]."""
        return self.model.shape(self.q, n_stations)


def _with_friction(fn, is_update: bool):
    """``fn`` (an estimator's ``update`` or ``reset``) followed by the friction-state step
    (or reset) of the estimator's :class:`~tendoscope.estimation.tendon_effects.FrictionTracking`;
    only at the outermost call when a subclass's method calls its parent's."""
    import functools

    @functools.wraps(fn)
    def wrapped(self, *args, **kwargs):
        tr = getattr(self, "friction", None)
        if tr is None or getattr(self, "_friction_depth", 0):
            return fn(self, *args, **kwargs)
        self._friction_depth = 1
        try:
            out = fn(self, *args, **kwargs)
        finally:
            self._friction_depth = 0
        if is_update:
            tr.advance(out.q, self._path_y)   # the sample's corrected reading (_check_sample)
        else:
            tr.reset()
        return out

    return wrapped


@dataclass
class EstimationRun:
    """Estimates over a recording: ``t`` (K,), ``q``/``qdot`` (K, n), ``status`` (K,) and
    ``wall_time`` [s] of the estimation alone (one-off JIT compilation excluded). With
    load estimation: ``load`` (K, n_w) [N, N*m; spatial frame], its ``load_labels`` and
    ``load_status`` per component (see :mod:`tendoscope.estimation.load`)."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    status: np.ndarray
    messages: list
    wall_time: float
    model: GVSModel
    load: np.ndarray | None = None
    load_labels: list | None = None
    load_status: list | None = None

    @property
    def real_time_ratio(self) -> float:
        d = self.t[-1] - self.t[0]
        return self.wall_time / d if d > 0 else float("nan")

    def tip(self) -> np.ndarray:
        """Estimated tip positions (K, 3) [m] (``NaN`` where ``q`` is not finite or beyond
        :data:`tendoscope.limits.MAX_STATE`)."""
        out = np.empty((len(self.q), 3))   # filled in place: no per-sample objects kept
        for k, q in enumerate(self.q):
            out[k] = _tip_or_nan(self.model, q)
        return out


def _tip_or_nan(model: GVSModel, q) -> np.ndarray:
    """The tip position [m] of ``q``, ``NaN`` for a non-finite or blown-up ``q``."""
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)) or (q.size and float(np.max(np.abs(q))) > MAX_STATE):
        return np.full(3, np.nan)
    return model.tip(q)[0]


class Estimator(abc.ABC):
    """Abstract online state estimator for a :class:`~tendoscope.model.gvs.GVSModel`.

    Every subclass's :meth:`update` and :meth:`reset` are wrapped (``__init_subclass__``) so
    that the tendon effects of :mod:`tendoscope.estimation.tendon_effects` apply to every
    estimator from this one place: with hysteretic disk friction the friction states are
    advanced after each update from the sliding of the estimate and reset with it; readings
    of elastic tendons are corrected in :meth:`_check_sample`."""

    name = "estimator"

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        for name in ("update", "reset"):
            if name in cls.__dict__:
                setattr(cls, name, _with_friction(cls.__dict__[name], name == "update"))

    def __init__(self, model: GVSModel, measurement=None):
        self.model = check_model(model)
        #: the system whose output the estimator reads (``model.system_with(measurement)``)
        self.output_system = model.system_with(measurement)
        #: the composed :class:`~tendoscope.model.measurement.Measurement` (default tendon lengths)
        self.measurement = self.output_system.measurement
        from tendoscope.estimation.tendon_effects import (
            ComplianceCorrection,
            FrictionTracking,
            LoadCellCorrection,
        )

        #: hysteretic disk friction: the friction states carried (``None`` without)
        self.friction = FrictionTracking.of(model, self.measurement)
        #: elastic tendons: motor-side readings to path readings (``None`` without)
        self.compliance = ComplianceCorrection.of(model, self.measurement)
        #: load cells with a gain/offset: readings to tensions (``None`` for ideal cells)
        self.load_cell = LoadCellCorrection.of(model)

    @abc.abstractmethod
    def reset(self, x0=None, t0: float | None = None) -> None:
        """Restart from the initial estimate ``x0 = [q, qdot]`` (default straight, at rest)."""

    @abc.abstractmethod
    def update(self, t: float, y_a, u_a, u_e=None) -> Estimate:
        """Take one sample and return the estimate at ``t``."""

    #: slack threshold [N]: a tendon whose tension ``T = -u_a`` is at or below it in a sample
    #: is slack (``None``: off; :data:`tendoscope.setups.SLACK_TENSION` is the usual value;
    #: docs/estimators.md). A slack tendon's length reading bounds its path from one side only:
    #: the motor may have let out more than the path needs (``y >= h(x)``), never less. Its
    #: channel leaves the sample's correction where the reading agrees with slack
    #: (``y_k >= h_k(x)`` at the estimate before the correction), and stays where the estimate
    #: would need a longer path than the motor let out (``y_k < h_k(x)``: it pulls back).
    slack_tension: float | None = None

    def _slack_mask(self, u, y=None) -> np.ndarray | None:
        """Boolean ``(ny,)`` mask of the outputs to drop in this sample (the length channels
        of slack tendons whose reading ``y`` (the path reading of the sample) is at or above
        the estimate's path, :attr:`slack_tension`; every slack channel when ``y`` is not
        given), ``None`` when nothing is dropped."""
        thr = self.slack_tension
        if thr is None:
            return None
        slack = -np.asarray(u, dtype=float) <= thr
        if not slack.any():
            return None
        from tendoscope.model.measurement import tendon_channels

        ch = tendon_channels(self.measurement)
        if ch is None:
            return None
        if y is not None:
            nx = self.output_system.n_x
            yhat = self.output_system.output(np.asarray(self.x, dtype=float)[:nx])
            slack = slack & (np.asarray(y, dtype=float)[ch] >= yhat[ch])
            if not slack.any():
                return None
        mask = np.zeros(self.output_system.ny, dtype=bool)
        mask[ch[slack]] = True
        return mask

    def warmup(self) -> float:
        """Compile / load the numeric kernels without changing the estimate; returns the
        time it took [s]. :meth:`run` calls it before timing, so that ``wall_time`` and
        the real-time ratio do not include one-off JIT compilation."""
        return 0.0

    def _check_sample(self, t, y_a, u_a, u_e):
        m = self.model
        y = self.output_system.check_output(y_a)
        u = m.check_u_a(u_a)
        if getattr(self, "load_cell", None) is not None:
            u = self.load_cell(u)       # calibrated load cells: u = (u_read + offset) / gain
        if getattr(self, "compliance", None) is not None:
            y = self.compliance(y, u)   # elastic tendons: y_path = y_motor + c T
        self._path_y = y
        t = check_finite("t", t, unit="s")
        ue = m.check_u_e(u_e)
        hook = getattr(getattr(self, "measurement", None), "set_input", None)
        if hook is not None:   # sensors whose reading depends on the input (base wrench)
            hook(u, ue)
        return t, y, u, ue

    def run(self, t, y_a, u_a, u_e=None, progress=None) -> EstimationRun:
        """Estimate over a whole recording (arrays over samples: ``t`` (K,), ``y_a`` and
        ``u_a`` (K, n_a), ``u_e`` (K, n_e) or None). Feeds :meth:`update` sample by sample;
        ``wall_time`` counts the estimation alone."""
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or len(t) == 0:
            raise InputError("t", t.shape, "a 1-D array of one or more sample times [s]")
        K = len(t)
        na = self.model.n_a
        ny = self.output_system.ny if hasattr(self, "output_system") else na
        y_a, u_a = np.asarray(y_a, dtype=float), np.asarray(u_a, dtype=float)
        for name, a, m, what in (("y_a", y_a, ny, "output"), ("u_a", u_a, na, "tendon")):
            if a.size != K * m:
                raise InputError(name, a.shape, f"({K}, {m}) values: one row per sample time, one column per {what}")
        y_a, u_a = y_a.reshape(K, ny), u_a.reshape(K, na)
        if u_e is not None:
            u_e = np.asarray(u_e, dtype=float).reshape(K, -1)
        n = self.model.n
        Q = np.empty((K, n))
        Qd = np.empty((K, n))
        st = np.empty(K, dtype=object)
        msgs = []
        every = max(1, K // 100)
        self.jit_time = self.warmup()
        wall = 0.0
        loads = []
        last = None
        for k in range(K):
            ue = None if u_e is None else u_e[k]
            t0 = time.perf_counter()
            e = self.update(t[k], y_a[k], u_a[k], ue)
            wall += time.perf_counter() - t0
            Q[k], Qd[k], st[k] = e.q, e.qdot, e.status
            if e.load is not None:
                loads.append(e.load.values)
                last = e.load
            if e.status != STATUS_OK and (not msgs or msgs[-1][1] != e.message):
                msgs.append((e.t, e.message))
            if progress is not None and (k % every == 0 or k == K - 1):
                progress((k + 1) / K)
        run = EstimationRun(t, Q, Qd, st.astype(str), msgs, wall, self.model)
        if last is not None:
            run.load, run.load_labels, run.load_status = np.array(loads), last.labels, last.status
        return run
