"""Identification of the model parameters from simple experiments (paper Section V.B).

Three steps, in the paper's order, each a :func:`scipy.optimize.least_squares` fit of the
GVS model to marker positions:

(a) :func:`fit_stiffness_density` -- Young's modulus ``E`` and density ``rho`` from static
    tests with weights hung at the tip, unactuated. The equilibrium is
    ``K(E) q = F_gravity(q; rho) + F_tip(q; m)``: the gravity load is proportional to
    ``rho`` and the stiffness to ``E``, so one mass determines only ``rho / E``; with
    several tip masses (including none) the known tip loads fix the scale of ``E`` and both
    are identifiable.
(b) :func:`fit_friction` -- the capstan friction coefficient ``mu`` from static tests at
    several tendon tensions (no weight), with ``E`` and ``rho`` from (a).
(c) :func:`fit_damping` -- the Kelvin-Voigt damping ``eta`` from the free response after
    a tip load is released: the model starts at rest in its static equilibrium under
    gravity and the load, the load is removed at ``t = 0`` and the simulated tip is compared
    with the measured one (``E``, ``rho`` from (a)).

:func:`identify` runs whichever steps have data and returns a robot with the fitted values.

Each fit reports the fitted values, 1-sigma uncertainties from the Jacobian at the solution
(``cov = s^2 (J^T J)^-1`` with ``s^2 = sum(res^2) / (m - p)``: the residual variance, so the
uncertainties include model error as well as noise), the residuals [m], and the
parameter correlation. The parameters are fitted as ratios to their starting values (so
the problem is well scaled) with positivity bounds; the equilibria are warm-started from the
previous evaluation. The model is built once per fit and re-parametrised for each
evaluation (:class:`ModelFamily`: ``K`` scales with ``E``, ``D`` with ``eta``, the mass with
``rho``; the disk friction is set per tendon), not rebuilt. Default model bases: :data:`~tendoscope.experiment.synthetic.IDENTIFY_BASIS`
(``ky=5,ex=1``, 7 DoF) for the static fits, where the strongly bent tip at high tension
needs high-order curvature, and :data:`~tendoscope.experiment.synthetic.IDENTIFY_DYNAMIC_BASIS`
(``ky=3,ex=0``, 5 DoF) for the free-response fit, where every evaluation is a simulation.
Starting values :data:`INITIAL_GUESS` (generic soft-silicone values,
deliberately not the prototype's).

File formats
============
Both are comma-separated text with ``#`` comments (as :mod:`tendoscope.experiment.recording`);
``# key: value`` comments before the header are metadata; line numbers in errors are
1-based physical lines.

Static tests (one row per test)::

    # tendoscope static tests v1
    # markers: 0.125, 0.1875, 0.25
    # gravity: 0, 0, -9.81
    mass_kg,tension_N,m1_x,m1_z,m2_x,m2_z,m3_x,m3_z
    0.000,0.00,0.12462,-0.00912,0.18611,-0.01985,0.24719,-0.03340
    0.010,0.00,0.12361,-0.01571,0.18170,-0.03862,0.23170,-0.07580

- ``# markers:`` (required): arc lengths ``X_i`` [m] of markers ``m1``, ``m2``, ... on the
  undeformed centre line (paper: L/2, 3L/4, L).
- ``# gravity:`` (optional): ``gx, gy, gz`` [m/s^2], base frame; default
  :data:`~tendoscope.experiment.synthetic.PROTOTYPE_GRAVITY` ``(0, 0, -9.81)``.
- ``mass_kg`` [kg] ``>= 0``: weight hung at the tip (a point force ``m g`` at ``X = L``).
- ``tension_N`` [N] ``>= 0``: the tendon tension of a one-tendon robot, or ``T1``..``Tn`` for
  ``n`` tendons (``u_a = -T``). Omitted: 0 (unactuated).
- ``m<i>_x``, ``m<i>_z`` [m] (required), ``m<i>_y`` (optional): marker positions, base frame
  (origin at the clamped base centre, rest axis +x). An empty cell is a marker not seen; it
  is left out of the fit.

Free response::

    # tendoscope free response v1
    # release_mass_kg: 0.01
    # gravity: 0, 0, -9.81
    t,tip_x,tip_y,tip_z
    0.00000,0.23168,0.00003,-0.07577

- ``# release_mass_kg: m`` -- a weight ``m`` [kg] hung at the tip is released at ``t = 0``;
  or ``# release_force_N: fx, fy, fz`` -- a point force [N] at the tip (base frame) removed
  at ``t = 0``. Exactly one of them. Before ``t = 0`` the robot rests in static equilibrium
  under gravity and that load, tendons slack.
- ``t`` [s] from the release, strictly increasing (rows with ``t < 0`` are ignored);
  ``tip_x, tip_y, tip_z`` [m] the measured tip (base frame); empty cells = dropout.

Bad files raise :class:`~tendoscope.errors.InputError` naming line and column (missing or
duplicated columns, non-numeric cells, negative masses or tensions, time not increasing,
coordinates that look like millimetres). The table reading (comments, metadata, header,
short rows, number cells) and the millimetre check are those of
:mod:`tendoscope.experiment.recording`: a coordinate larger than ``3 L`` (1 m without a robot length,
:func:`~tendoscope.experiment.recording.position_limit`) is rejected.
"""

from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording import (
    _where,
    atomic_write_text,
    check_position,
    header_columns,
    number_cell,
    pad_row,
    parse_vector,
    position_limit,
    read_table,
)
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import DiskTendon, Robot
from tendoscope.status import Status

INITIAL_GUESS = {"E": 1.0e6, "rho": 1000.0, "mu": 0.05, "eta": 1000.0}
"""Default starting values: E [Pa], rho [kg/m^3], mu [-], eta [Pa*s]."""

PARAMETER_UNITS = {"E": "Pa", "rho": "kg/m^3", "mu": "-", "eta": "Pa*s"}

LARGE_RESIDUAL = 5e-3
"""[m] a fit whose rms residual exceeds this is flagged (motion capture is sub-millimetre)."""


def _default_gravity():
    from tendoscope.setups.prototype import PROTOTYPE_GRAVITY

    return PROTOTYPE_GRAVITY


def _spec(basis) -> str:
    """The spec text of a basis given as a :class:`~tendoscope.model.basis.StrainBasis` or a string."""
    return basis.spec if hasattr(basis, "spec") else str(basis)


def _default_basis(dynamic: bool = False):
    from tendoscope.setups.prototype import IDENTIFY_BASIS, IDENTIFY_DYNAMIC_BASIS

    return IDENTIFY_DYNAMIC_BASIS if dynamic else IDENTIFY_BASIS


# --------------------------------------------------------------------------- data


@dataclass
class StaticTests:
    """Static tests: ``masses`` (N,) [kg] at the tip, ``tensions`` (N, n_tendons) [N],
    measured ``markers`` (N, n_markers, 3) [m] (``NaN`` = not measured; the y column is
    ``NaN`` when the file has none), ``marker_X`` [m], ``gravity`` [m/s^2]."""

    masses: np.ndarray
    tensions: np.ndarray
    markers: np.ndarray
    marker_X: tuple[float, ...]
    gravity: tuple[float, float, float]
    lines: np.ndarray | None = None
    path: str | None = None

    def __len__(self):
        return len(self.masses)

    def subset(self, mask) -> StaticTests:
        mask = np.asarray(mask, dtype=bool)
        return StaticTests(self.masses[mask], self.tensions[mask], self.markers[mask],
                           self.marker_X, self.gravity,
                           None if self.lines is None else self.lines[mask], self.path)


@dataclass
class FreeResponse:
    """A free response: times ``t`` (M,) [s] after the release, measured ``tip`` (M, 3)
    [m] (``NaN`` = dropout), the released tip ``release_force`` (3,) [N] and ``gravity``."""

    t: np.ndarray
    tip: np.ndarray
    release_force: tuple[float, float, float]
    gravity: tuple[float, float, float]
    path: str | None = None


def _position(path, lineno, col, text, limit):
    """A position cell [m]: ``NaN`` when empty (not seen), else a finite number within
    ``limit`` (the millimetre check of :mod:`tendoscope.experiment.recording`)."""
    if text == "":
        return math.nan
    return check_position(path, lineno, col, number_cell(path, lineno, col, text, "m"), limit)


def load_static_tests(path, n_tendons: int = 1, robot_length: float | None = None) -> StaticTests:
    """Read a static-tests CSV (format in the module docstring); ``robot_length`` [m] sets
    the millimetre check (coordinates within ``3 L``; 1 m without it)."""
    p = os.fspath(path)
    pmax = position_limit(robot_length)
    meta, header, hl, rows = read_table(p, "static tests")
    if header is None:
        raise InputError(_where(p), "no header line", "a header mass_kg,tension_N,m1_x,m1_z,...")
    cols = header_columns(p, header, hl)
    if "markers" not in meta:
        raise InputError(_where(p), "no '# markers:' comment",
                         "a '# markers: X1, X2, ...' comment line [m] before the header")
    nm_cols = sorted({int(mt.group(1)) for c in cols if (mt := re.match(r"^m(\d+)_[xyz]$", c))})
    if not nm_cols or nm_cols != list(range(1, len(nm_cols) + 1)):
        raise InputError(_where(p, hl, "m1_x"), nm_cols or "missing",
                         "marker columns m1_x, m1_z, m2_x, ... numbered 1, 2, ... consecutively")
    nm = len(nm_cols)
    mX = parse_vector("markers", meta["markers"], nm, "m", p)
    for i in range(1, nm + 1):
        for a in ("x", "z"):
            if f"m{i}_{a}" not in cols:
                raise InputError(_where(p, hl, f"m{i}_{a}"), "missing", f"columns m{i}_x and m{i}_z [m]")
    if "mass_kg" not in cols:
        raise InputError(_where(p, hl, "mass_kg"), "missing", "a tip mass column mass_kg [kg] (0 for none)")
    tcols = []
    if "tension_N" in cols:
        if n_tendons != 1:
            raise InputError(_where(p, hl, "tension_N"), "tension_N",
                             f"tension columns T1..T{n_tendons} [N] for {n_tendons} tendons")
        tcols = ["tension_N"]
    elif any(re.match(r"^T\d+$", c) for c in cols):
        tcols = [f"T{k}" for k in range(1, n_tendons + 1)]
        for c in tcols:
            if c not in cols:
                raise InputError(_where(p, hl, c), "missing", f"tension columns T1..T{n_tendons} [N]")
    g = parse_vector("gravity", meta["gravity"], 3, "m/s^2", p) if "gravity" in meta else _default_gravity()
    masses, tens, mk, lines = [], [], [], []
    for lineno, cells in rows:
        cells = pad_row(p, lineno, cells, len(header))
        masses.append(number_cell(p, lineno, "mass_kg", cells[cols["mass_kg"]], "kg", nonneg=True))
        tens.append([number_cell(p, lineno, c, cells[cols[c]], "N", nonneg=True) for c in tcols]
                    or [0.0] * n_tendons)
        pos = np.full((nm, 3), np.nan)
        for i in range(nm):
            for k, a in enumerate("xyz"):
                c = f"m{i + 1}_{a}"
                if c in cols:
                    pos[i, k] = _position(p, lineno, c, cells[cols[c]], pmax)
            if np.isnan(pos[i, 0]) != np.isnan(pos[i, 2]):
                c = f"m{i + 1}_x" if np.isnan(pos[i, 0]) else f"m{i + 1}_z"
                raise InputError(_where(p, lineno, c), "", "both x and z of a marker (or neither)")
        mk.append(pos)
        lines.append(lineno)
    if not masses:
        raise InputError(_where(p), "no tests", "one row per static test")
    return StaticTests(np.array(masses), np.array(tens).reshape(-1, n_tendons), np.array(mk), mX,
                       tuple(g), np.array(lines), p)


def load_free_response(path, robot_length: float | None = None) -> FreeResponse:
    """Read a free-response CSV (format in the module docstring); ``robot_length`` [m] as
    for :func:`load_static_tests`."""
    p = os.fspath(path)
    pmax = position_limit(robot_length)
    meta, header, hl, rows = read_table(p, "free response")
    if header is None:
        raise InputError(_where(p), "no header line", "a header t,tip_x,tip_y,tip_z")
    cols = header_columns(p, header, hl)
    for c in ("t", "tip_x", "tip_z"):
        if c not in cols:
            raise InputError(_where(p, hl, c), "missing", "columns t [s], tip_x, tip_y, tip_z [m]")
    g = parse_vector("gravity", meta["gravity"], 3, "m/s^2", p) if "gravity" in meta else _default_gravity()
    has_m, has_f = "release_mass_kg" in meta, "release_force_n" in meta
    if has_m == has_f:
        raise InputError(_where(p), "both" if has_m else "neither",
                         "exactly one of '# release_mass_kg: m' or '# release_force_N: fx, fy, fz'")
    if has_m:
        (m,) = parse_vector("release_mass_kg", meta["release_mass_kg"], 1, "kg", p)
        if m <= 0:
            raise InputError(_where(p) + " '# release_mass_kg:'", m, "a mass > 0 [kg]")
        F = tuple(m * gi for gi in g)
    else:
        F = parse_vector("release_force_N", meta["release_force_n"], 3, "N", p)
    t, tip = [], []
    t_prev, l_prev = -math.inf, None
    for lineno, cells in rows:
        cells = pad_row(p, lineno, cells, len(header))
        tv = number_cell(p, lineno, "t", cells[cols["t"]], "s")
        if not tv > t_prev:
            raise InputError(_where(p, lineno, "t"), tv,
                             f"a time later than {t_prev:.9g} s (line {l_prev}): strictly increasing")
        t_prev, l_prev = tv, lineno
        if tv < 0:
            continue
        v = [(_position(p, lineno, c, cells[cols[c]], pmax) if c in cols else math.nan)
             for c in ("tip_x", "tip_y", "tip_z")]
        if np.isnan(v[0]) != np.isnan(v[2]):
            raise InputError(_where(p, lineno, "tip_x" if np.isnan(v[0]) else "tip_z"), "",
                             "both tip_x and tip_z (or neither)")
        t.append(tv)
        tip.append(v)
    if sum(1 for v in tip if not math.isnan(v[0])) < 3:
        raise InputError(_where(p), f"{len(tip)} samples", "at least 3 tip samples at t >= 0")
    return FreeResponse(np.array(t), np.array(tip), tuple(F), tuple(g), p)


def load_identification(robot: Robot, weights=None, tensions=None, free=None):
    """``(weights, tensions, free)``: the identification files given (``None`` for the
    others) read for ``robot`` (its tendon count and its length for the millimetre check)."""
    n, L = max(robot.n_tendons, 1), robot.rod.L
    w = load_static_tests(weights, n, robot_length=L) if weights else None
    t = load_static_tests(tensions, n, robot_length=L) if tensions else None
    f = load_free_response(free, robot_length=L) if free else None
    return w, t, f


def save_static_tests(path, masses, tensions, marker_X, positions, gravity=None,
                      comment: str | None = None, with_y: bool = False, decimals: int = 5) -> None:
    """Write static tests (format in the module docstring) atomically. ``tensions``: one
    per test (one tendon) or (N, n) arrays; ``positions`` (N, n_markers, 3) [m]."""
    g = _default_gravity() if gravity is None else gravity
    tens = np.asarray(tensions, dtype=float)
    tens = tens.reshape(len(masses), -1)
    nm = len(marker_X)
    out = ["# tendoscope static tests v1"]
    if comment:
        out.append(f"# {comment}")
    out.append("# markers: " + ", ".join(f"{x:.10g}" for x in marker_X))
    out.append("# gravity: " + ", ".join(f"{v:g}" for v in g))
    tc = ["tension_N"] if tens.shape[1] == 1 else [f"T{k + 1}" for k in range(tens.shape[1])]
    axes = ("x", "y", "z") if with_y else ("x", "z")
    head = ["mass_kg"] + tc + [f"m{i + 1}_{a}" for i in range(nm) for a in axes]
    out.append(",".join(head))
    idx = [{"x": 0, "y": 1, "z": 2}[a] for a in axes]
    P = np.asarray(positions, dtype=float)
    for k, m in enumerate(masses):
        cells = [f"{m:.4f}"] + [f"{v:.3f}" for v in tens[k]]
        for i in range(nm):
            cells += ["" if not np.isfinite(P[k, i, j]) else f"{P[k, i, j]:.{decimals}f}" for j in idx]
        out.append(",".join(cells))
    atomic_write_text(path, "\n".join(out) + "\n")


def save_free_response(path, t, tip, release_mass: float | None = None, release_force=None,
                       gravity=None, comment: str | None = None, decimals: int = 5) -> None:
    """Write a free response (format in the module docstring) atomically."""
    g = _default_gravity() if gravity is None else gravity
    if (release_mass is None) == (release_force is None):
        raise InputError("release", (release_mass, release_force), "exactly one of release_mass, release_force")
    out = ["# tendoscope free response v1"]
    if comment:
        out.append(f"# {comment}")
    if release_mass is not None:
        out.append(f"# release_mass_kg: {release_mass:g}")
    else:
        out.append("# release_force_N: " + ", ".join(f"{v:g}" for v in release_force))
    out.append("# gravity: " + ", ".join(f"{v:g}" for v in g))
    out.append("t,tip_x,tip_y,tip_z")
    for tv, p in zip(t, np.asarray(tip), strict=True):
        cells = [f"{tv:.5f}"] + ["" if not np.isfinite(v) else f"{v:.{decimals}f}" for v in p]
        out.append(",".join(cells))
    atomic_write_text(path, "\n".join(out) + "\n")


# --------------------------------------------------------------------------- results


@dataclass
class FitResult:
    """One least-squares fit.

    ``names``/``values``/``sigma`` (1-sigma) in :data:`PARAMETER_UNITS`; ``initial`` the
    starting values; ``residuals`` (m,) model minus measured [m] at the solution;
    ``correlation`` (p, p); ``nfev`` model evaluations (one statics sweep or simulation each).
    """

    step: str
    names: tuple[str, ...]
    values: np.ndarray
    sigma: np.ndarray
    initial: np.ndarray
    residuals: np.ndarray
    correlation: np.ndarray
    nfev: int
    success: bool
    message: str
    wall_time: float
    basis: str
    extra: dict = field(default_factory=dict)

    @property
    @property
    def status(self) -> Status:
        """:class:`~tendoscope.status.Status` ``OK`` or ``NOT_CONVERGED`` (= ``success``)."""
        return Status.of(self.success)

    def warnings(self) -> list[str]:
        """Reasons to distrust the fit (empty when none)."""
        out = []
        if not self.success:
            out.append(f"least squares did not converge: {self.message}")
        nf = self.extra.get("statics_failures", 0)
        if nf:
            out.append(f"{nf} static equilibria did not converge (implausible parameters or "
                       "starting values?)")
        if not np.all(np.isfinite(self.sigma)) or np.any(self.sigma <= 0):
            out.append("uncertainties undefined (the residuals do not depend on a parameter)")
        if self.rms_residual > LARGE_RESIDUAL:
            out.append(f"large residuals (rms {self.rms_residual * 1e3:.1f} mm > "
                       f"{LARGE_RESIDUAL * 1e3:g} mm): the model does not fit the data")
        p = len(self.names)
        if p > 1 and np.max(np.abs(self.correlation - np.eye(p))) > 0.999:
            out.append("parameters almost perfectly correlated: not separately identifiable")
        return out

    @property
    def rms_residual(self) -> float:
        return float(np.sqrt(np.mean(self.residuals**2))) if len(self.residuals) else float("nan")

    @property
    def max_residual(self) -> float:
        return float(np.max(np.abs(self.residuals))) if len(self.residuals) else float("nan")

    def value(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def as_dict(self) -> dict:
        return {
            "step": self.step,
            "parameters": {n: {"value": float(v), "sigma": float(s), "initial": float(i),
                               "unit": PARAMETER_UNITS[n]}
                           for n, v, s, i in zip(self.names, self.values, self.sigma, self.initial, strict=True)},
            "rms_residual_m": self.rms_residual, "max_residual_m": self.max_residual,
            "n_residuals": int(len(self.residuals)), "correlation": self.correlation.tolist(),
            "nfev": self.nfev, "success": self.success, "message": self.message,
            "wall_time_s": self.wall_time, "basis": self.basis, "warnings": self.warnings,
            **self.extra,
        }

    def describe(self) -> str:
        parts = [f"{n} = {_fmt(v, n)} +- {_fmt(s, n)}" for n, v, s in zip(self.names, self.values, self.sigma, strict=True)]
        return (f"{self.step}: " + ", ".join(parts)
                + f"  (residual rms {self.rms_residual * 1e3:.3f} mm, max {self.max_residual * 1e3:.3f} mm, "
                  f"{len(self.residuals)} residuals, {self.nfev} evaluations, {self.wall_time:.2f} s)"
                + "".join(f"\n    warning: {w}" for w in self.warnings))


def _fmt(v, name):
    u = PARAMETER_UNITS[name]
    if name == "E":
        return f"{v / 1e6:.4g} MPa"
    if name == "eta":
        return f"{v / 1e3:.4g} kPa*s"
    return f"{v:.4g}" + ("" if u == "-" else f" {u}")


def _least_squares(fun, names, x0, step, basis, lower=None, diff_step=1e-5, max_nfev=60):
    """Fit ``fun(theta) -> residuals`` over ``theta = x0 * z`` (``z`` starts at ones)."""
    from scipy.optimize import least_squares

    x0 = np.asarray(x0, dtype=float)
    lo = np.full(len(x0), 1e-3) if lower is None else np.asarray(lower, dtype=float) / x0
    t0 = time.perf_counter()
    count = [0]

    def f(z):
        count[0] += 1
        return fun(x0 * z)

    res = least_squares(f, np.ones(len(x0)), bounds=(lo, np.inf), diff_step=diff_step,
                        x_scale="jac", max_nfev=max_nfev, method="trf")
    wall = time.perf_counter() - t0
    theta = x0 * res.x
    J = res.jac
    m, p = J.shape
    r = res.fun
    s2 = float(r @ r) / max(m - p, 1)
    cov = s2 * np.linalg.pinv(J.T @ J)
    sig_z = np.sqrt(np.maximum(np.diag(cov), 0.0))
    d = np.where(sig_z > 0, sig_z, 1.0)
    corr = cov / np.outer(d, d)
    return FitResult(step, tuple(names), theta, x0 * sig_z, x0, r, corr, count[0],
                     bool(res.success), str(res.message), wall, basis)


# --------------------------------------------------------------------------- model helpers


def with_parameters(robot: Robot, E=None, rho=None, eta=None, mu=None) -> Robot:
    """A copy of ``robot`` with some rod parameters and the friction of every disk-guided
    tendon changed (:meth:`Robot.with_material <tendoscope.model.robot.Robot.with_material>`)."""
    return robot.with_material(E=E, rho=rho, eta=eta, mu=mu)


class ModelFamily:
    """One discretisation for every parameter value of a fit.

    The model is built once (grid, basis, cross-sections, disk geometry) from ``robot``;
    :meth:`at` returns a cheap new model (:meth:`GVSModel.with_robot
    <tendoscope.model.gvs.GVSModel.with_robot>`) for a robot that differs only in ``E``,
    ``rho``, ``eta`` and the disk friction ``mu``. No model is changed in place.
    """

    def __init__(self, robot: Robot, basis, loads: Loads | None = None, extra_points=()):
        self.model = GVSModel(robot, basis, loads, extra_points=extra_points)

    def at(self, robot: Robot) -> GVSModel:
        """The model of ``robot`` (same geometry as the family's; :class:`InputError` else)."""
        return self.model.with_robot(robot)


class _StaticsProblem:
    """Residuals of static tests for a robot built from parameters (warm-started; one
    :class:`ModelFamily` per problem)."""

    def __init__(self, tests: StaticTests, make_robot, basis):
        from tendoscope.model.basis import StrainBasis

        self.tests = tests
        self.make_robot = make_robot
        self.basis = StrainBasis.parse(basis) if isinstance(basis, str) else basis
        self.cache: dict[int, np.ndarray] = {}
        self.mask = np.isfinite(tests.markers)
        self.failures = 0
        self.family: ModelFamily | None = None

    def model(self, robot):
        if self.family is None:
            L = robot.rod.L
            for X in self.tests.marker_X:
                if X > L * (1 + 1e-9):
                    raise InputError("markers", X, f"marker arc lengths within the robot length L = {L} m")
            loads = Loads(gravity=self.tests.gravity, points=(PointLoad(L, tuple(self.tests.gravity)),))
            self.family = ModelFamily(robot, self.basis, loads,
                                      extra_points=tuple(min(X, L) for X in self.tests.marker_X))
        return self.family.at(robot)

    def predict(self, theta):
        from tendoscope.simulation.statics import solve_statics

        robot = self.make_robot(theta)
        m = self.model(robot)
        idx = [m.node_index(min(X, m.L)) for X in self.tests.marker_X]
        out = np.empty_like(self.tests.markers)
        for k in range(len(self.tests)):
            ua = -self.tests.tensions[k]
            st = solve_statics(m, ua, u_e=[1.0, self.tests.masses[k]], q0=self.cache.get(k))
            if not st.converged:
                st = solve_statics(m, ua, u_e=[1.0, self.tests.masses[k]])
                self.failures += not st.converged
            self.cache[k] = st.q
            _, r = m.pose(st.q)
            out[k] = r[idx]
        return out

    def residuals(self, theta):
        return (self.predict(theta) - self.tests.markers)[self.mask]


def fit_stiffness_density(tests: StaticTests, robot: Robot, basis=None, E0: float | None = None,
                          rho0: float | None = None) -> FitResult:
    """Step (a): fit ``E`` [Pa] and ``rho`` [kg/m^3] to static tip-weight tests (see the
    module docstring). The robot gives the geometry and the other parameters."""
    basis = _default_basis() if basis is None else basis
    if len(np.unique(tests.masses)) < 2:
        raise InputError("static tests.mass_kg", tests.masses.tolist(),
                         "at least two different tip masses (one mass fixes only rho/E)")
    prob = _StaticsProblem(tests, lambda th: with_parameters(robot, E=th[0], rho=th[1]), basis)
    x0 = [INITIAL_GUESS["E"] if E0 is None else E0, INITIAL_GUESS["rho"] if rho0 is None else rho0]
    res = _least_squares(prob.residuals, ("E", "rho"), x0, "stiffness and density", _spec(basis))
    res.extra["statics_failures"] = prob.failures
    return res


def fit_friction(tests: StaticTests, robot: Robot, basis=None, mu0: float | None = None) -> FitResult:
    """Step (b): fit the capstan friction ``mu`` [-] of the disk-guided tendons to static
    tension tests; ``E``, ``rho`` from ``robot`` (fit them first)."""
    basis = _default_basis() if basis is None else basis
    if not any(isinstance(t, DiskTendon) for t in robot.tendons):
        raise InputError("robot", robot.name, "a robot with disk-guided tendons (mu is their friction)")
    if not np.any(tests.tensions > 0):
        raise InputError("static tests.tension_N", tests.tensions.ravel().tolist(), "tests with tensions > 0 [N]")
    prob = _StaticsProblem(tests, lambda th: with_parameters(robot, mu=th[0]), basis)
    x0 = [INITIAL_GUESS["mu"] if mu0 is None else mu0]
    res = _least_squares(prob.residuals, ("mu",), x0, "friction", _spec(basis), lower=[0.0])
    res.extra["statics_failures"] = prob.failures
    return res


def free_response_model(robot: Robot, release_force, gravity, basis=None) -> GVSModel:
    """The model of a free-response test: slack tendons left out (no actuation), gravity and
    the released tip force as ``u_e = [1, 1]`` before and ``[1, 0]`` after the release
    (``[1]`` and ``[0]`` without gravity: :func:`release_inputs`)."""
    basis = _default_basis(dynamic=True) if basis is None else basis
    return GVSModel(robot.replace(tendons=()), basis, _free_response_loads(robot, release_force, gravity))


def release_inputs(model: GVSModel) -> tuple[np.ndarray, np.ndarray]:
    """External-load scales ``u_e`` of a :func:`free_response_model` before and after the
    release (gravity, if any, stays on; the tip force goes)."""
    if model.loads.has_gravity:
        return np.array([1.0, 1.0]), np.array([1.0, 0.0])
    return np.array([1.0]), np.array([0.0])


def _free_response_loads(robot: Robot, release_force, gravity) -> Loads:
    return Loads(gravity=tuple(gravity), points=(PointLoad(robot.rod.L, tuple(release_force)),))


def simulate_free_response(robot: Robot, release_force, gravity, t_eval, basis=None,
                           rtol: float = 1e-6, q0=None, model: GVSModel | None = None):
    """Tip positions (len(t_eval), 3) [m] of the model after releasing the tip force at
    ``t = 0`` from its static equilibrium; returns ``(tip, q_equilibrium)``. ``model``: a
    prepared :func:`free_response_model` of ``robot`` (built here when ``None``)."""
    from tendoscope.simulation.integrators import RECOMMENDED, get_integrator
    from tendoscope.simulation.simulate import dynamics_function
    from tendoscope.simulation.statics import solve_statics

    m = free_response_model(robot, release_force, gravity, basis) if model is None else model
    before, after = release_inputs(m)
    st = solve_statics(m, np.zeros(0), u_e=before, q0=q0, raise_on_fail=True)
    x0 = np.concatenate([st.q, np.zeros(m.n)])
    f, jac = dynamics_function(m, None, after)
    t_eval = np.asarray(t_eval, dtype=float)
    integ = get_integrator(RECOMMENDED, rtol=rtol, atol=rtol * 1e-3)
    sol = integ.integrate(f, (0.0, float(t_eval[-1])), x0, t_eval=t_eval, jac=jac)
    if not sol.success or len(sol.t) != len(t_eval):
        from tendoscope.errors import ConvergenceError

        raise ConvergenceError(f"free-response simulation failed: {sol.message}")
    tip = np.array([m.tip(x[: m.n])[0] for x in sol.x])
    return tip, st.q


def fit_damping(free: FreeResponse, robot: Robot, basis=None, eta0: float | None = None) -> FitResult:
    """Step (c): fit the damping ``eta`` [Pa*s] to a free response (``E``, ``rho`` from
    ``robot``; fit them first). Residuals: measured minus simulated tip, all coordinates
    present in the file."""
    basis = _default_basis(dynamic=True) if basis is None else basis
    mask = np.isfinite(free.tip)
    if free.t[0] > 0:
        t_eval = free.t
    else:
        t_eval = free.t.copy()
        t_eval[0] = 0.0
    q_eq = [None]
    base = robot.replace(tendons=())
    family = ModelFamily(base, basis, _free_response_loads(base, free.release_force, free.gravity))

    def fun(theta):
        r = with_parameters(base, eta=theta[0])
        tip, q_eq[0] = simulate_free_response(r, free.release_force, free.gravity, t_eval, basis,
                                              q0=q_eq[0], model=family.at(r))
        return (tip - free.tip)[mask]

    x0 = [INITIAL_GUESS["eta"] if eta0 is None else eta0]
    return _least_squares(fun, ("eta",), x0, "damping", _spec(basis), diff_step=1e-3, max_nfev=30)


# --------------------------------------------------------------------------- all steps


@dataclass
class IdentificationReport:
    """The fits that were run (``None`` when their data was not given) and ``robot``: the
    input robot with every fitted value substituted."""

    robot: Robot
    stiffness: FitResult | None
    friction: FitResult | None
    damping: FitResult | None
    wall_time: float

    def fits(self) -> list[FitResult]:
        return [f for f in (self.stiffness, self.friction, self.damping) if f is not None]

    def as_dict(self) -> dict:
        rod = self.robot.rod
        out = {"robot": self.robot.name,
               "fitted": {"E_Pa": rod.E, "rho_kg_m3": rod.rho, "eta_Pa_s": rod.eta,
                          "mu": [t.mu for t in self.robot.tendons if isinstance(t, DiskTendon)]},
               "wall_time_s": self.wall_time}
        for f in self.fits():
            out[f.step.replace(" ", "_")] = f.as_dict()
        return out


def identify(robot: Robot, weights: StaticTests | None = None, tensions: StaticTests | None = None,
             free: FreeResponse | None = None, basis=None, dynamic_basis=None,
             initial: dict | None = None, progress=None) -> IdentificationReport:
    """Run steps (a), (b), (c) in order on the data given; each later step uses the values
    fitted before it (or the robot's own when a step is skipped). ``basis``: model of the
    static fits, ``dynamic_basis``: of the free-response fit (defaults in the module
    docstring). ``initial`` overrides :data:`INITIAL_GUESS` entries; ``progress(fraction)``
    after each step."""
    init = {**INITIAL_GUESS, **(initial or {})}
    t0 = time.perf_counter()
    stiff = fric = damp = None
    r = robot
    steps = [s for s in (weights, tensions, free) if s is not None]
    done = 0
    if weights is not None:
        stiff = fit_stiffness_density(weights, r, basis, init["E"], init["rho"])
        r = with_parameters(r, E=stiff.value("E"), rho=stiff.value("rho"))
        done += 1
        if progress:
            progress(done / len(steps))
    if tensions is not None:
        fric = fit_friction(tensions, r, basis, init["mu"])
        r = with_parameters(r, mu=fric.value("mu"))
        done += 1
        if progress:
            progress(done / len(steps))
    if free is not None:
        damp = fit_damping(free, r, dynamic_basis, init["eta"])
        r = with_parameters(r, eta=damp.value("eta"))
        done += 1
        if progress:
            progress(done / len(steps))
    return IdentificationReport(r, stiff, fric, damp, time.perf_counter() - t0)
