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
previous evaluation. The model is built once per fit and each evaluation takes a cheap new
model sharing its discretisation (:meth:`GVSModel.with_robot
<tendoscope.model.gvs.GVSModel.with_robot>` through :class:`ModelFamily`: ``K`` scales with
``E``, ``D`` with ``eta``, the mass with ``rho``, the disk friction per tendon); no model is
rebuilt or changed in place. Default model bases: :data:`~tendoscope.experiment.synthetic.IDENTIFY_BASIS`
(``ky=5,ex=1``, 7 DoF) for the static fits, where the strongly bent tip at high tension
needs high-order curvature, and :data:`~tendoscope.experiment.synthetic.IDENTIFY_DYNAMIC_BASIS`
(``ky=3,ex=0``, 5 DoF) for the free-response fit, where every evaluation is a simulation.
Starting values :data:`INITIAL_GUESS` (generic soft-silicone values,
deliberately not the prototype's).

The data files (static tests, free response) and their readers and writers are in
:mod:`tendoscope.experiment.identify_data`; their names are re-exported here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.identify_data import (  # noqa: F401 (re-exported)
    FreeResponse,
    StaticTests,
    load_free_response,
    load_identification,
    load_static_tests,
    save_free_response,
    save_static_tests,
)
from tendoscope.model.gvs import GVSModel, Loads, PointLoad
from tendoscope.model.robot import Robot
from tendoscope.model.tendon_kinds import has_friction, kind_of
from tendoscope.status import Status

INITIAL_GUESS = {"E": 1.0e6, "rho": 1000.0, "mu": 0.05, "eta": 1000.0}
"""Default starting values: E [Pa], rho [kg/m^3], mu [-], eta [Pa*s]."""

PARAMETER_UNITS = {"E": "Pa", "rho": "kg/m^3", "mu": "-", "eta": "Pa*s"}

LARGE_RESIDUAL = 5e-3
"""[m] a fit whose rms residual exceeds this is flagged (motion capture is sub-millimetre)."""


def _spec(basis) -> str:
    """The spec text of a basis given as a :class:`~tendoscope.model.basis.StrainBasis` or a string."""
    return basis.spec if hasattr(basis, "spec") else str(basis)


def _default_basis(dynamic: bool = False):
    from tendoscope.setups.prototype import IDENTIFY_BASIS, IDENTIFY_DYNAMIC_BASIS

    return IDENTIFY_DYNAMIC_BASIS if dynamic else IDENTIFY_BASIS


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
    def status(self) -> Status:
        """:class:`~tendoscope.status.Status` ``OK`` or ``NOT_CONVERGED`` (= ``success``)."""
        return Status.of(self.success)

    @property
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
    r = res.fun
    sig_z, corr = fit_covariance(res)
    return FitResult(step, tuple(names), theta, x0 * sig_z, x0, r, corr, count[0],
                     bool(res.success), str(res.message), wall, basis)


def fit_covariance(res):
    """The standard deviations (p,) and the correlation matrix (p, p) of the fitted variables
    of a ``scipy.optimize.least_squares`` result: ``s^2 (J^T J)^+`` with the residual variance
    ``s^2 = |r|^2 / (m - p)`` (Gauss-Newton at the optimum)."""
    J, r = res.jac, res.fun
    m, p = J.shape
    s2 = float(r @ r) / max(m - p, 1)
    cov = s2 * np.linalg.pinv(J.T @ J)
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    d = np.where(sig > 0, sig, 1.0)
    return sig, cov / np.outer(d, d)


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
    if not has_friction(robot.tendons):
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
                          "mu": [mu for t in self.robot.tendons if (mu := kind_of(t).friction(t)) is not None]},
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
