"""Calibration of the tendon hardware from one slow loading-unloading sweep (issue 18):
friction ``mu`` and pre-sliding length of hysteretic disk friction, tendon compliance, load-cell
gain and offset (and ``E`` if asked), by least squares over the path-dependent statics
(:func:`~tendoscope.simulation.friction_statics.solve_statics_path`). docs/friction.md,
"Calibration from one sweep", describes the procedure.

The data is an ordinary recording (:mod:`tendoscope.experiment.recording`: ``t``, ``y``,
``u`` or ``T``, markers and/or tip) of a slow sweep with holds, e.g. 0 -> 7 -> 0 -> 4 -> 2 N.

1. **Holds** (:func:`sweep_holds`): runs of samples where every load-cell reading changes by
   less than :data:`HOLD_RATE` (after a :data:`HOLD_WINDOW` moving mean), lasting at least
   :data:`MIN_HOLD`; the last half of each hold is averaged (the rod has settled there). Each
   hold is *loading* when reached by raising the tension, *unloading* when by lowering it.
2. **Model of the readings** at parameters ``theta``: the tension is ``T = max((T_read - o) /
   g, 0)`` (cell ``T_read = g T + o``); the equilibria follow the holds' tensions in order
   (path statics: the friction states are carried from one hold to the next, the tension
   ramping linearly between them); the model reads positions at the markers and the tip and
   the motor-side tendon reading ``y = y_path(q) - c T``.
3. **Fit**: :func:`scipy.optimize.least_squares` on the residuals model minus measured [m]
   (positions and tendon readings, both in metres: a millimetre of either counts the same),
   over ``theta = theta_0 + scale * z`` (:data:`SCALE`) with bounds :data:`LOWER`,
   :data:`UPPER`. Uncertainty: the Gauss-Newton covariance ``s^2 (J^T J)^-1`` scaled by the
   residual variance ``s^2 = |r|^2 / (m - p)`` (model error included), and the correlation.
4. **Collinearity**: the load-cell gain and offset and the compliance all move the readings
   in similar ways; where the correlation of two parameters exceeds
   :data:`CORRELATION_LIMIT` the report says so (:attr:`SweepFit.collinear`) instead of
   presenting both as determined. The shape (markers) is what separates the load cell from
   the tendon: a sweep without positions is refused.

The result's :attr:`SweepFit.robot` is the input robot with the fitted values (and
``friction = "hysteretic"`` when the pre-sliding length was fitted): a robot file every
estimator uses as it is.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.identify import fit_covariance
from tendoscope.model.robot import Robot

PARAMETERS = ("mu", "presliding", "compliance", "load_gain", "load_offset", "E")
"""What a sweep can calibrate: per disk-guided tendon ``mu`` [-] and ``presliding`` [m], per
loaded tendon ``compliance`` [m/N], ``load_gain`` [-], ``load_offset`` [N]; the rod's ``E`` [Pa]."""

DEFAULT_FIT = ("mu", "presliding", "compliance", "load_gain", "load_offset")
"""Fitted unless told otherwise (``E`` only when asked: it trades against the gain)."""

UNITS = {"mu": "-", "presliding": "m", "compliance": "m/N", "load_gain": "-", "load_offset": "N", "E": "Pa"}

SCALE = {"mu": 0.05, "presliding": 5e-4, "compliance": 5e-4, "load_gain": 0.05, "load_offset": 0.05}
"""Typical size of each parameter's correction (``E``: a fifth of its start value): the fit
runs on ``z = (theta - theta_0) / scale`` so that every direction is of order one."""

LOWER = {"mu": 0.0, "presliding": 1e-5, "compliance": 0.0, "load_gain": 0.5, "load_offset": -5.0, "E": 1e3}
UPPER = {"mu": 1.0, "presliding": 0.02, "compliance": 0.01, "load_gain": 2.0, "load_offset": 5.0, "E": 1e10}
"""Bounds of the fit (physical: friction and compliance >= 0; a cell within a factor 2)."""

INITIAL_MU = 0.05
"""[-] start of ``mu`` where the robot file has none (the static identification's guess)."""

INITIAL_PRESLIDING = 1e-3
"""[m] start of the pre-sliding length where the robot file has none (capstan tendon): a
millimetre, the order of the strain of a tendon hole's contact (our choice)."""

HOLD_RATE = 0.2
"""[N/s] a sample is part of a hold when every smoothed load-cell reading changes slower."""

HOLD_WINDOW = 0.1
"""[s] moving-mean window of the load-cell readings before the rate test (load-cell noise)."""

MIN_HOLD = 0.2
"""[s] shortest hold used (its last half is averaged)."""

LEVEL_STEP = 0.05
"""[N] a hold is loading / unloading when its tension differs by more from the previous one."""

MIN_TENSION = 0.5
"""[N] a tendon whose largest tension in the sweep is below this is not calibrated."""

CORRELATION_LIMIT = 0.95
"""|correlation| above which two fitted parameters are reported as not separable."""

MAX_SLIDE_FRACTION = 1e3
"""Largest sliding per path-statics sub-step, in pre-sliding lengths: in effect unlimited, one
sub-step from hold to hold (the statics' default is 1). Between two holds the tension ramps one
way and every disk slides one way, where the Dahl update is exact whatever the length: on the
calibration sweep of docs/friction.md (4-disk prototype, 26 holds) 1, 4, 20 and unlimited agree
to 0.4 um in tip and tendon reading, at 19, 4.9, 2.1 and 1.7 s."""

SWEEP_BASIS = "sections=disks:ky=2,ex=1,sz=1"
"""Default model basis of the sweep fit for a robot with disk-guided tendons (70 DoF on the
10-disk prototype). The rod's internal force is constant in space between two disks and jumps
at each by the tendon's hole force; on a soft rod (nu = 0.5: ``G A = E A / 3``, 19 N at the
prototype's 3 mm tip) that makes shear and axial strains that jump at every disk and vary
along each interval as the section turns. A basis without shear and with one global
elongation polynomial cannot follow them: with the static identification basis
(:data:`~tendoscope.setups.prototype.IDENTIFY_BASIS`, ``ky=5,ex=1``) the tendon reels in
1.3 mm less at 2.2 N than on the converged plant, which a sweep fit reads as tendon stretch
(a compliance 2.3x the truth, docs/friction.md); ``ky=12,ex=10,sz=8`` still 0.6 mm less.
Per disk interval, bending degree 2, elongation and shear degree 1 (a truncation of the
converged reference :data:`~tendoscope.setups.bases.REFERENCE_BASIS_PLANAR_DISKS`, which the
plant converges to at second order) agree with the plant at 80 elements within 0.15 mm at the
tip and 0.1 mm in the tendon length up to 2.2 N (``benchmarks/plant_tendon_convergence.py``),
at about 60 ms per static solve."""

MAX_NFEV = 30
"""Most least-squares iterations' function evaluations (each one path of statics)."""


# --------------------------------------------------------------------------- holds


@dataclass
class SweepHolds:
    """The holds of a sweep: ``t`` (J, 2) start and end [s] of the averaged part, ``u_read``
    (J, n) mean load-cell readings as actuator forces [N] (negative = pulling), ``y`` (J, n)
    mean tendon readings [m], ``X`` (P,) arc lengths [m] of the position rows (markers, then
    the tip), ``positions`` (J, P, 3) mean positions [m] (NaN where none), ``direction`` (J,)
    +1 loading, -1 unloading, 0 the first hold or no change."""

    t: np.ndarray
    u_read: np.ndarray
    y: np.ndarray
    X: np.ndarray
    positions: np.ndarray
    direction: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


def sweep_holds(rec, robot_length: float) -> SweepHolds:
    """The holds of the sweep recording ``rec`` (module docstring, step 1); one-line
    :class:`~tendoscope.errors.InputError` for a recording that is not a usable sweep."""
    t = np.asarray(rec.t, dtype=float)
    Tr = -np.asarray(rec.u_a, dtype=float)
    if len(t) < 3:
        raise InputError("sweep", f"{len(t)} samples", "a recording of a slow sweep with holds")
    X, P = _positions(rec, robot_length)
    dt = float(np.median(np.diff(t)))
    w = max(1, int(round(HOLD_WINDOW / dt)))
    ker = np.ones(w) / w
    sm = np.stack([np.convolve(np.pad(Tr[:, j], (w // 2, w - 1 - w // 2), mode="edge"), ker, "valid")
                   for j in range(Tr.shape[1])], axis=1)
    # the rate: the change of the moving mean over one window (the load-cell noise of a
    # sample-to-sample derivative would hide every hold)
    a_, b_ = np.maximum(np.arange(len(t)) - w // 2, 0), np.minimum(np.arange(len(t)) + w // 2, len(t) - 1)
    span = np.maximum(t[b_] - t[a_], dt)
    rate = np.abs(sm[b_] - sm[a_]) / span[:, None]
    steady = np.all(rate < HOLD_RATE, axis=1)
    runs, k = [], 0
    while k < len(t):
        if not steady[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(t) and steady[j + 1]:
            j += 1
        if t[j] - t[k] >= MIN_HOLD:
            runs.append((k + (j - k + 1) // 2, j))
        k = j + 1
    if len(runs) < 3:
        raise InputError("sweep", f"{len(runs)} holds", f"a sweep with holds (tension steady within "
                         f"{HOLD_RATE:g} N/s for >= {MIN_HOLD:g} s) at >= 3 levels")
    ts, u, y, pos = [], [], [], []
    mt = np.asarray(rec.mocap_t, dtype=float)
    for a, b in runs:
        ts.append((t[a], t[b]))
        u.append(np.mean(rec.u_a[a:b + 1], axis=0))
        y.append(np.mean(rec.y_a[a:b + 1], axis=0))
        sel = (mt >= t[a] - 1e-9) & (mt <= t[b] + 1e-9)
        with warnings.catch_warnings():   # a marker missing over a whole hold: NaN, masked later
            warnings.simplefilter("ignore", RuntimeWarning)
            pos.append(np.nanmean(P[sel], axis=0) if np.any(sel) else np.full((len(X), 3), np.nan))
    u, pos = np.array(u), np.array(pos)
    T = -u
    d = np.zeros(len(T), dtype=int)
    for i in range(1, len(T)):
        diff = T[i] - T[i - 1]
        if np.max(diff) > LEVEL_STEP:
            d[i] = 1
        elif np.min(diff) < -LEVEL_STEP:
            d[i] = -1
    holds = SweepHolds(np.array(ts), u, np.array(y), X, pos, d)
    if not np.any(np.isfinite(pos)):
        raise InputError("sweep", "no positions in the holds", "motion capture (markers and/or tip) during the holds")
    if not np.any(d > 0):
        raise InputError("sweep", "no loading", "a sweep whose tension rises between holds")
    if not np.any(d < 0):
        raise InputError("sweep", "no unloading", "a loading-unloading sweep: no hold is reached by "
                         "lowering the tension (friction and pre-sliding need the way back)")
    return holds


def _positions(rec, L):
    """Arc lengths (P,) and positions (M, P, 3) of the markers and the tip of ``rec``."""
    cols, X = [], []
    nm = len(rec.marker_X)
    if nm and rec.markers is not None and rec.markers.shape[1]:
        cols.append(np.asarray(rec.markers, dtype=float))
        X += [float(x) for x in rec.marker_X]
    tip = np.asarray(rec.tip, dtype=float)
    if tip.size and np.any(np.isfinite(tip)):
        cols.append(tip[:, None, :])
        X.append(float(L))
    if not cols or not any(np.any(np.isfinite(c)) for c in cols):
        raise InputError("sweep", "no markers or tip", "a recording with marker and/or tip positions (the "
                         "shape separates the load cell from the tendon compliance)")
    return np.array(X), np.concatenate(cols, axis=1)


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class _Param:
    key: str
    tendon: int | None   # None: the rod's

    def name(self, several: bool) -> str:
        return self.key if self.tendon is None or not several else f"{self.key}[{self.tendon}]"


def _value(robot, p: _Param) -> float:
    if p.key == "E":
        return float(robot.rod.E)
    return float(getattr(robot.tendons[p.tendon], p.key))


def _with_values(robot: Robot, params, theta, hysteretic: set) -> Robot:
    """``robot`` with the parameter values ``theta`` (and the tendons of ``hysteretic``
    turned hysteretic)."""
    tendons = list(robot.tendons)
    ch: dict[int, dict] = {i: {} for i in range(len(tendons))}
    for i in hysteretic:
        ch[i]["friction"] = "hysteretic"
    E = None
    for p, v in zip(params, theta, strict=True):
        if p.key == "E":
            E = float(v)
        else:
            ch[p.tendon][p.key] = float(v)
    for i, c in ch.items():
        if c:
            tendons[i] = dataclasses.replace(tendons[i], **c)
    r = robot.replace(tendons=tuple(tendons))
    return r.with_material(E=E) if E is not None else r


def _parameters(robot: Robot, fit, holds: SweepHolds):
    """The fitted parameters and what is left out (with the reason)."""
    from tendoscope.model.tendon_kinds import has_friction

    bad = [k for k in fit if k not in PARAMETERS]
    if bad or not fit or len(set(fit)) != len(fit):
        raise InputError("fit", ",".join(fit), "distinct names from: " + ", ".join(PARAMETERS))
    loaded = np.max(-holds.u_read, axis=0) >= MIN_TENSION
    params, skipped = [], []
    for i, t in enumerate(robot.tendons):
        disk = has_friction((t,))
        for k in ("mu", "presliding", "compliance", "load_gain", "load_offset"):
            if k not in fit:
                continue
            if k in ("mu", "presliding") and not disk:
                skipped.append(f"{k}[{i}]: not a disk-guided tendon")
            elif not loaded[i]:
                skipped.append(f"{k}[{i}]: tendon not loaded in the sweep (< {MIN_TENSION:g} N)")
            else:
                params.append(_Param(k, i))
    if "E" in fit:
        params.append(_Param("E", None))
    if not params:
        raise InputError("fit", ",".join(fit), "parameters of a tendon loaded in the sweep")
    return params, skipped


# --------------------------------------------------------------------------- the problem


class _SweepProblem:
    """Predicted readings at the holds for parameter values (one model discretisation; the
    path statics cached by the parameters that change it: not the compliance)."""

    def __init__(self, robot, params, hysteretic, holds, basis, gravity):
        from tendoscope.model.gvs import GVSModel, Loads

        self.robot, self.params, self.hyst, self.holds = robot, params, hysteretic, holds
        L = robot.rod.L
        start = _with_values(robot, params, [_value(robot, p) if p.key != "presliding" or
                                             robot.tendons[p.tendon].friction == "hysteretic"
                                             else INITIAL_PRESLIDING for p in params], hysteretic)
        self.model = GVSModel(start, basis, Loads(gravity=tuple(gravity)),
                              extra_points=tuple(min(float(x), L) for x in holds.X if x < L))
        self.idx = [self.model.node_index(min(float(x), L)) for x in holds.X]
        self.mask = np.isfinite(holds.positions)
        self.cache: dict = {}
        self.failures = 0

    def tensions(self, robot) -> np.ndarray:
        from tendoscope.model.tendons import load_cell

        g, o = load_cell(robot.tendons)
        return np.maximum((-self.holds.u_read - o) / g, 0.0)

    def equilibria(self, robot) -> np.ndarray:
        from tendoscope.model.friction import FrictionStates
        from tendoscope.model.tendons import load_cell
        from tendoscope.simulation.friction_statics import solve_statics_path

        g, o = load_cell(robot.tendons)
        key = (float(robot.rod.E), tuple(g), tuple(o),
               tuple((getattr(t, "mu", 0.0), getattr(t, "presliding", 0.0)) for t in robot.tendons))
        if key in self.cache:
            return self.cache[key]
        m = self.model.with_robot(robot)
        fs = FrictionStates(m)
        ms = MAX_SLIDE_FRACTION * float(np.min(fs.delta)) if fs.n else None
        res = solve_statics_path(m, -self.tensions(robot), s0=np.ones(fs.n), max_slide=ms, raise_on_fail=False)
        if not res.converged:
            self.failures += 1
        if len(self.cache) > 64:
            self.cache.clear()
        self.cache[key] = (m, res.q)
        return m, res.q

    def predict(self, robot):
        """``(positions (J, P, 3), y (J, n))`` [m] of ``robot`` (one of this problem's family)."""
        from tendoscope.model.tendons import tendon_compliance

        m, Q = self.equilibria(robot)
        T = self.tensions(robot)
        c = tendon_compliance(robot.tendons)
        pos = np.empty((len(Q), len(self.idx), 3))
        y = np.empty((len(Q), m.n_a))
        for k, q in enumerate(Q):
            _, r = m.pose(q)
            pos[k] = r[self.idx]
            y[k] = m.tendons(q)[1] - c * T[k]
        return pos, y

    def split(self, robot):
        """Residuals model minus measured of ``robot``: positions (J, P, 3) (NaN where not
        measured), y (J, n) [m]."""
        pos, y = self.predict(robot)
        return pos - self.holds.positions, y - self.holds.y

    def residuals(self, theta):
        try:
            rp, ry = self.split(_with_values(self.robot, self.params, theta, self.hyst))
        except Exception:   # a parameter set without equilibria: a large finite residual
            self.failures += 1
            return np.full(int(self.mask.sum()) + self.holds.y.size, 1.0)
        r = np.concatenate([rp[self.mask], ry.ravel()])
        return np.where(np.isfinite(r), r, 1.0)


# --------------------------------------------------------------------------- result


@dataclass
class SweepFit:
    """A sweep calibration: ``names``, ``values``, ``sigma`` (1-sigma, Gauss-Newton covariance
    scaled by the residual variance), ``initial`` in :data:`UNITS`; ``correlation`` (p, p);
    ``robot`` the input robot with the fitted values; ``residuals`` per kind and branch
    (``{"identified"|"input": {"loading"|"unloading": {"position_rms_m", "y_rms_m"}}}``);
    ``collinear`` the parameter pairs above :data:`CORRELATION_LIMIT`; ``skipped`` parameters
    not fitted and why; ``holds`` the data used."""

    names: tuple[str, ...]
    keys: tuple[str, ...]
    values: np.ndarray
    sigma: np.ndarray
    initial: np.ndarray
    correlation: np.ndarray
    robot: Robot
    residuals: dict
    collinear: list
    skipped: list
    holds: SweepHolds
    nfev: int
    success: bool
    message: str
    wall_time: float
    basis: str
    failures: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def warnings(self) -> list[str]:
        out = []
        if not self.success:
            out.append(f"least squares did not converge: {self.message}")
        if self.failures:
            out.append(f"{self.failures} path statics did not converge (implausible parameters?)")
        if not np.all(np.isfinite(self.sigma)) or np.any(self.sigma <= 0):
            out.append("uncertainties undefined (the residuals do not depend on a parameter)")
        for a, b, c in self.collinear:
            out.append(f"{a} and {b} are not separable from this sweep (correlation {c:+.3f}): "
                       "fix one (--fit) or add positions along the rod / more load levels")
        for n, v, k in zip(self.names, self.values, self.keys, strict=True):
            if np.isclose(v, LOWER[k], rtol=1e-6, atol=1e-12) or np.isclose(v, UPPER[k], rtol=1e-6):
                out.append(f"{n} = {v:.4g} at its bound: the data do not support the model")
        return out

    def as_dict(self) -> dict:
        return {"parameters": {n: {"value": float(v), "sigma": float(s), "initial": float(i), "unit": UNITS[k]}
                               for n, k, v, s, i in zip(self.names, self.keys, self.values, self.sigma,
                                                        self.initial, strict=True)},
                "correlation": self.correlation.tolist(), "names": list(self.names),
                "collinear": [{"a": a, "b": b, "correlation": float(c)} for a, b, c in self.collinear],
                "residuals": self.residuals, "skipped": self.skipped, "holds": len(self.holds),
                "loading_holds": int(np.sum(self.holds.direction > 0)),
                "unloading_holds": int(np.sum(self.holds.direction < 0)),
                "nfev": self.nfev, "success": self.success, "message": self.message,
                "wall_time_s": self.wall_time, "basis": self.basis, "warnings": self.warnings, **self.extra}

    def describe(self) -> str:
        lines = [f"sweep calibration ({len(self.holds)} holds: {int(np.sum(self.holds.direction > 0))} loading, "
                 f"{int(np.sum(self.holds.direction < 0))} unloading; basis {self.basis}; {self.nfev} "
                 f"evaluations, {self.wall_time:.1f} s)"]
        for n, k, v, s in zip(self.names, self.keys, self.values, self.sigma, strict=True):
            lines.append(f"  {n:14s} = {_fmt(v, k)} +- {_fmt(s, k)}")
        for lab in ("input", "identified"):
            r = self.residuals.get(lab)
            if r:
                lines.append(f"  residual rms, {lab + ' robot':16s}: " + "; ".join(
                    f"{br} positions {1e3 * r[br]['position_rms_m']:.2f} mm, y {1e3 * r[br]['y_rms_m']:.2f} mm"
                    for br in ("loading", "unloading")))
        lines += [f"  not fitted: {s}" for s in self.skipped]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def _fmt(v, key):
    if key == "E":
        return f"{v / 1e6:.4g} MPa"
    if key == "presliding":
        return f"{v * 1e3:.4g} mm"
    if key == "compliance":
        return f"{v * 1e3:.4g} mm/N"
    return f"{v:.4g}" + ("" if UNITS[key] == "-" else f" {UNITS[key]}")


def _branch_rms(rp, ry, direction) -> dict:
    out = {}
    for br, sgn in (("loading", 1), ("unloading", -1)):
        sel = direction == sgn
        p, y = rp[sel], ry[sel]
        p = p[np.isfinite(p)]
        out[br] = {"position_rms_m": float(np.sqrt(np.mean(p**2))) if p.size else float("nan"),
                   "y_rms_m": float(np.sqrt(np.mean(y**2))) if y.size else float("nan")}
    return out


# --------------------------------------------------------------------------- the fit


def identify_sweep(robot: Robot, rec, basis=None, gravity=None, fit=DEFAULT_FIT,
                   initial: dict | None = None, max_nfev: int = MAX_NFEV) -> SweepFit:
    """Calibrate ``robot`` from the sweep recording ``rec`` (module docstring). ``basis``:
    the model's strain basis (default :data:`SWEEP_BASIS` for a robot with disk-guided
    tendons, else :data:`~tendoscope.setups.prototype.IDENTIFY_BASIS`);
    ``gravity`` [m/s^2] base frame (default: the recording's, else
    :data:`~tendoscope.setups.observers.DEFAULT_GRAVITY`); ``fit``: names of
    :data:`PARAMETERS`; ``initial``: start values by parameter key (all tendons), else the
    robot's (:data:`INITIAL_MU`, :data:`INITIAL_PRESLIDING` where it has none)."""
    from scipy.optimize import least_squares

    from tendoscope.model.basis import StrainBasis
    from tendoscope.model.tendon_kinds import has_friction
    from tendoscope.setups.observers import DEFAULT_GRAVITY
    from tendoscope.setups.prototype import IDENTIFY_BASIS

    t0 = time.perf_counter()
    if basis is None:
        basis = SWEEP_BASIS if any(has_friction((t,)) for t in robot.tendons) else IDENTIFY_BASIS
    basis = StrainBasis.parse(basis) if isinstance(basis, str) else basis
    if gravity is None:
        gravity = rec.gravity or DEFAULT_GRAVITY
    if rec.n_tendons != robot.n_tendons:
        raise InputError("sweep", f"{rec.n_tendons} tendon(s)", f"the robot's {robot.n_tendons} tendon(s)")
    holds = sweep_holds(rec, robot.rod.L)
    fit = tuple(fit)
    params, skipped = _parameters(robot, fit, holds)
    hyst = {p.tendon for p in params if p.key == "presliding"}
    init = dict(initial or {})
    for k, v in init.items():
        if k not in PARAMETERS or not np.isfinite(v):
            raise InputError(f"initial.{k}", v, "a finite start value of one of " + ", ".join(PARAMETERS))
    x0 = []
    for p in params:
        if p.key in init:
            v = float(init[p.key])
        elif p.key == "presliding" and robot.tendons[p.tendon].friction != "hysteretic":
            v = INITIAL_PRESLIDING
        elif p.key == "mu" and _value(robot, p) <= 0:
            v = INITIAL_MU
        else:
            v = _value(robot, p)
        # a start on a bound (e.g. a rigid tendon, c = 0) would stall the trust region
        # there (its scaling shrinks the steps toward a bound): start a tenth of the scale inside
        sc = SCALE.get(p.key, 0.2 * abs(v))
        x0.append(float(np.clip(v, LOWER[p.key] + 0.1 * sc, UPPER[p.key] - 0.1 * sc)))
    x0 = np.array(x0)
    keys = tuple(p.key for p in params)
    scale = np.array([SCALE.get(k, 0.2 * v) for k, v in zip(keys, x0, strict=True)])
    lo = (np.array([LOWER[k] for k in keys]) - x0) / scale
    hi = (np.array([UPPER[k] for k in keys]) - x0) / scale
    prob = _SweepProblem(robot, params, hyst, holds, basis, gravity)
    count = [0]

    def f(z):
        count[0] += 1
        return prob.residuals(x0 + scale * z)

    res = least_squares(f, np.zeros(len(x0)), bounds=(lo, hi), diff_step=1e-3, x_scale=1.0,
                        max_nfev=max_nfev, method="trf")
    theta = x0 + scale * res.x
    sz, corr = fit_covariance(res)
    p_ = len(sz)
    several = robot.n_tendons > 1
    names = tuple(p.name(several) for p in params)
    collinear = [(names[i], names[j], float(corr[i, j])) for i in range(p_) for j in range(i + 1, p_)
                 if abs(corr[i, j]) > CORRELATION_LIMIT]
    fitted = _with_values(robot, params, theta, hyst)
    rp, ry = prob.split(fitted)
    resid = {"identified": _branch_rms(rp, ry, holds.direction)}
    try:   # the input robot file as it is (e.g. capstan friction, ideal readings)
        same = robot.geometry_key() == prob.model.robot.geometry_key()
        inp = prob if same else _SweepProblem(robot, [], set(), holds, basis, gravity)
        resid["input"] = _branch_rms(*inp.split(robot), holds.direction)
    except Exception:   # noqa: BLE001 -- the input robot has no equilibrium path: not reported
        pass
    return SweepFit(names, keys, theta, scale * sz, x0, corr, fitted, resid, collinear, skipped, holds,
                    count[0], bool(res.success), str(res.message), time.perf_counter() - t0,
                    basis.spec, prob.failures)
