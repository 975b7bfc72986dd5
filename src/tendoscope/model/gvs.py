"""The GVS Cosserat-rod model of a tendon-driven soft manipulator (paper Section II).

``GVSModel(robot, basis, loads)`` discretises the rod once (quadrature, basis values,
cross-section matrices, tendon routing at the nodes) and then evaluates, at any state,

    M(q) qdd + (C(q, qd) + D) qd + K q = Ba(q) u_a + Be(q) u_e          (eqs. 8-10)

(``K``, ``D`` depend on ``q`` under the incompressible law, :meth:`GVSModel.stiffness`)
    y_a = Ba(q)^T q + z_a(q)                                            (eqs. 12-13)

with the numeric kernels of :mod:`tendoscope.model._kernels`.

Units: SI. ``q`` as documented in :mod:`tendoscope.model.basis` (angles in rad for angular
modes, dimensionless strains otherwise); ``u_a`` actuator forces [N], negative = pulling
(tension ``T = -u_a``); ``y_a`` tendon length change inside the robot [m], deformed minus
rest, so negative when the tendon is reeled in. Spatial frame: base at the origin, rest
axis along +x.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import numpy as np

from tendoscope import limits
from tendoscope.errors import InputError, TendoscopeError, check_finite
from tendoscope.model import _kernels as kern
from tendoscope.model._batch_kernels import evaluate_packed_disks
from tendoscope.model.basis import XI_STAR, StrainBasis
from tendoscope.model.checks import check_vector
from tendoscope.model.discretisation import (
    KernelArgs,
    Work,
    build_nodes,
    default_n_gauss,
    make_grid,
    pack_kernel_arrays,
)
from tendoscope.model.loads import Loads, PointLoad
from tendoscope.model.robot import Robot
from tendoscope.model.system import System
from tendoscope.model.tendon_kinds import ModelGrid, group_by_kind, kind_of
from tendoscope.model.transmission import ContinuousTendons, TendonTransmission

_F8 = np.dtype(np.float64)

__all__ = ["GVSModel", "Loads", "ModelState", "PointLoad", "check_model", "check_vector",
           "default_n_gauss"]


def check_model(model, field: str = "model"):
    """``model`` if it is a :class:`GVSModel`; :class:`InputError` otherwise (e.g. ``None``)."""
    if not isinstance(model, GVSModel):
        raise InputError(field, type(model).__name__, "a GVSModel (tendoscope.model.gvs.GVSModel(robot, basis))")
    return model


# --------------------------------------------------------------------------- results


@dataclass
class ModelState:
    """Everything the model says at one state ``(q, qdot)``.

    ``M, C, D, K`` (n, n); ``Ba`` (n, n_a) [m or m*rad per unit q]; ``Be`` (n, n_e);
    ``F = Be u_e`` (n,); ``y_a`` (n_a,) [m]; ``z_a = y_a - Ba^T q`` (n_a,) [m].
    """

    q: np.ndarray
    qdot: np.ndarray
    M: np.ndarray
    C: np.ndarray | None
    D: np.ndarray
    K: np.ndarray
    Ba: np.ndarray
    Be: np.ndarray
    F: np.ndarray
    y_a: np.ndarray
    z_a: np.ndarray


# --------------------------------------------------------------------------- model


class GVSModel:
    """Discretised GVS model of ``robot`` with strain ``basis`` under known ``loads``.

    Parameters
    ----------
    robot : Robot
    basis : StrainBasis or str
        e.g. ``"ky=4,ex=4"`` (the paper's 10-DoF model).
    loads : Loads, optional
        Gravity [m/s^2] and point wrenches; their points are inserted into the grid.
    n_gauss : int, optional
        Gauss-Legendre points per basis section (``[0, L]`` for a one-section basis);
        default :func:`default_n_gauss`.
    extra_points : sequence of float
        More arc lengths [m] to insert as zero-weight nodes (e.g. marker positions).
    """

    def __init__(self, robot: Robot, basis: StrainBasis | str, loads: Loads | None = None,
                 n_gauss: int | None = None, extra_points=()):
        if not isinstance(robot, Robot):
            raise InputError("robot", type(robot).__name__, "a tendoscope Robot (e.g. preset('paper-3tendon'))")
        if isinstance(basis, str):
            basis = StrainBasis.parse(basis)
        from tendoscope.model.fitted_basis import FittedBasis

        if not isinstance(basis, StrainBasis | FittedBasis):
            raise InputError("basis", type(basis).__name__,
                             "a StrainBasis, a FittedBasis or a spec such as 'ky=2' or FILE.json")
        if loads is not None and not isinstance(loads, Loads):
            raise InputError("loads", type(loads).__name__, "a Loads (gravity, point loads) or None")
        basis = basis.bind(robot)
        self.robot = robot
        self.basis = basis
        self.loads = loads if loads is not None else Loads()
        rod = robot.rod
        L = rod.L
        self.L = L
        self.n = basis.ndof
        ng = default_n_gauss(basis) if n_gauss is None else limits.check_count("n_gauss", n_gauss, "n_gauss")
        self.n_gauss = ng
        for p in self.loads.points:
            if p.X > L * (1 + 1e-12):
                raise InputError("point_load.X", p.X, f"an arc length in [0, L = {L} m]")
        disks = robot.disks
        disk_X = () if disks is None else disks.X
        nodes = build_nodes(robot, basis, self.loads, ng, tuple(extra_points) + tuple(disk_X))
        Xn = nodes.X
        self.X = Xn
        N = len(Xn)
        self.N = N
        self.W = nodes.W
        self._grid = make_grid(Xn, basis, L)
        self.Phi = np.ascontiguousarray(basis.evaluate(Xn, L))
        self.xi_star = np.tile(XI_STAR, (N, 1))

        # --- cross-section
        r = np.asarray(rod.r(Xn), dtype=float)
        A = np.pi * r**2
        I = np.pi * r**4 / 4.0
        self.area = A
        # structure (per unit material parameter), built once; see with_material
        z = np.zeros_like(A)
        self._Ms1 = np.stack([2 * I, I, I, A, A, A], axis=1)                # rho = 1
        self._ks_E = np.stack([z, I, I, A, z, z], axis=1)                    # E = 1
        self._ks_G = np.stack([2 * I, z, z, z, A, A], axis=1)                # G = 1
        self._ds1 = np.stack([2 * I, 3 * I, 3 * I, 3 * A, A, A], axis=1)     # eta = 1
        self._K_E = self._project(self._ks_E)
        self._K_G = self._project(self._ks_G)
        self._D1 = self._project(self._ds1)
        self._mass1 = float(np.sum(self.W * A))
        # --- spacer disks: rigid bodies at their nodes, diag(J_ax, J_d, J_d, m, m, m) in the
        # cross-section frame (robot.SpacerDisks); lumped into the kernels' inertia below
        self.disk_idx = np.array([self.node_index(x) for x in disk_X], dtype=np.int64)
        self._disk_inertia = np.zeros((0, 6)) if disks is None else disks.inertia()
        self.disk_mass = 0.0 if disks is None else disks.total_mass
        self._set_material(rod)

        # --- tendons: one transmission part per tendon kind; the continuous part is fused
        # into the kernels (tendon_kinds.ContinuousKind)
        cont, others = None, []
        for kind, cols in group_by_kind(robot.tendons):
            grid = ModelGrid(Xn, nodes.tendon_weights(cols), rod, self.Phi, self.xi_star)
            part = kind.transmission(cols, [robot.tendons[k] for k in cols], grid)
            if type(part) is ContinuousTendons and cont is None:
                cont = part
            else:
                others.append(part)
        if cont is None:
            z = np.zeros((N, 0, 3))
            cont = ContinuousTendons((), np.zeros((N, 0)), z, z.copy(), self.Phi, self.xi_star)
        self._cont = list(cont.columns)
        self.transmission = TendonTransmission(self.n, robot.n_tendons, cont, others)

        # --- loads
        self.grav = np.array(self.loads.gravity, dtype=float)
        self.pl_idx = np.array([int(np.argmin(abs(Xn - p.X))) for p in self.loads.points], dtype=np.int64)
        self.pl_wrench = np.array([p.wrench for p in self.loads.points]).reshape(-1, 6)
        self.pl_spatial = np.array([p.frame == "spatial" for p in self.loads.points], dtype=np.bool_)
        self.n_a = robot.n_tendons
        self.n_e = self.loads.n_inputs

        self._new_buffers()

    def __getstate__(self):
        """Pickled without the work buffers (the packed arrays and their views, which a copy
        would no longer share): :meth:`__setstate__` builds new ones."""
        skip = {"_P", "_I", "_R", "_r", "_J", "_Jd", "_kernel_args", "_kernel_work", "_system"}
        return {k: v for k, v in self.__dict__.items() if k not in skip}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._new_buffers()

    def _new_buffers(self):
        """Work buffers of the kernels (one set per model object: never shared)."""
        N = self.N
        nc = len(self._cont)
        n, npl = self.n, len(self.pl_idx)
        self._shapes = ((n,), (n, n), (n, self.n_e), (n, nc), (nc,))   # evaluate's outputs
        self._fused_z = self.transmission._identity
        self._system = None
        self._shape_grids: dict[int, tuple] = {}
        self._ones_e = np.ones(self.n_e)
        self._KD = (np.empty((n, n)), np.empty((n, n)))
        self._no_jac = np.empty((0, 0))
        self._no_z = np.empty(0)
        g = self._grid
        # one float and one int buffer for the packed evaluation kernel; the kinematics and
        # work arrays are views of it, so every kernel writes where the others read
        z6 = np.zeros((N, 6, n))
        self._P, self._I, v = pack_kernel_arrays(
            {"H": g.H, "Phi1": g.Phi1, "Phi2": g.Phi2, "xs1": g.xs1, "xs2": g.xs2,
             "R": np.zeros((N, 3, 3)), "r": np.zeros((N, 3)), "J": z6, "Jd": z6, "W": self._Wm,
             "Ms": self._Msm, "grav": self.grav, "Phi_n": self.Phi, "xsn": self.xi_star,
             "W_t": self.W_t, "td": self.td, "tdd": self.tdd, "l0": self.l0,
             "pl_idx": self.pl_idx, "pl_wrench": self.pl_wrench, "pl_spatial": self.pl_spatial,
             "Fg": np.zeros(n), "Bpl": np.zeros((n, npl))},
            N, n, nc, npl, self.loads.has_gravity, limits.MAX_STATE)
        self._R, self._r, self._J, self._Jd = v["R"], v["r"], v["J"], v["Jd"]
        self._kernel_work = Work(np.empty((n, n)), np.empty((n, n)), v["Fg"], v["Bpl"],
                                 np.empty((n, nc)), np.empty(nc))
        self._kernel_args = KernelArgs(g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, self._R, self._r, self._J,
                                 self._Jd, self._Wm, self._Msm, self.grav, self.Phi, self.xi_star,
                                 self.W_t, self.td, self.tdd, self.l0, self.pl_idx,
                                 self.pl_wrench, self.pl_spatial)

    # ------------------------------------------------------------------ material

    def _project(self, diag):
        """``sum_k W_k Phi_k^T diag_k Phi_k`` (n, n) for per-node diagonal section matrices."""
        return np.einsum("k,kia,ki,kib->ab", self.W, self.Phi, diag, self.Phi)

    def _set_material(self, rod):
        self.Ms = rod.rho * self._Ms1
        #: rest stiffness and damping (n, n): the linear law's ``K``, ``D``; the
        #: incompressible law's at ``q = 0`` (see :meth:`stiffness`)
        self.K = rod.E * self._K_E + rod.G * self._K_G
        self.D = rod.eta * self._D1
        #: total moving mass [kg]: the rod and the spacer disks
        self.mass = rod.rho * self._mass1 + self.disk_mass
        # inertia as the kernels take it, "sum_k W_k J_k^T Ms_k J_k": without disks the rod's
        # weights and section inertia; with disks the lumped per-node inertia W_k Ms_k plus
        # each disk's at its node (weights 1 where any inertia is, 0 elsewhere)
        if len(self.disk_idx):
            lumped = self.W[:, None] * self.Ms
            np.add.at(lumped, self.disk_idx, self._disk_inertia)
            self._Wm = (np.abs(lumped).sum(axis=1) > 0).astype(float)
            self._Msm = np.ascontiguousarray(lumped)
        else:
            self._Wm, self._Msm = self.W, self.Ms
        self.law = rod.law
        self._linear = rod.law == "linear"
        # section diagonals at the nodes (incompressible law, kernels.stretch_stiffness)
        self._ks = np.ascontiguousarray(rod.E * self._ks_E + rod.G * self._ks_G)
        self._ds = np.ascontiguousarray(rod.eta * self._ds1)

    # ------------------------------------------------------------------ constitutive law

    def stiffness(self, q):
        """``(K(q), D(q))`` (n, n) each: the stiffness whose ``K(q) q`` is the elastic force
        and the Kelvin-Voigt damping at ``q`` [generalised force per unit q, per unit qdot
        (s)]. The linear law returns the constant :attr:`K`, :attr:`D`; the incompressible
        law scales each Gauss point's section stiffness and damping by ``e^-3`` (bending,
        torsion) and ``e^-1`` (stretch, shear), ``e = |v|`` the local stretch
        (docs/constitutive-law.md)."""
        q = self._check_q(q)
        if self._linear:
            return self.K, self.D
        return self._stiffness(q, False)[:2]

    def _stiffness(self, q, want_jac, out=None):
        """Unchecked ``(K(q), D(q), (dK/dq) q)`` of the incompressible law, into ``out =
        (K, D)`` if given (the fused paths reuse one pair per model)."""
        n = self.n
        K, D = (np.empty((n, n)), np.empty((n, n))) if out is None else out
        dKq = np.empty((n, n)) if want_jac else self._no_jac
        emin = kern.stretch_stiffness(q, self.W, self.Phi, self.xi_star, self._ks, self._ds,
                                      want_jac, K, D, dKq)
        if not emin > 0.0:
            raise InputError("q", "a state with zero or non-finite stretch |v|",
                             "a configuration with stretch e = |v| > 0 at every Gauss point")
        return K, D, dKq

    def elastic_force(self, q):
        """``K(q) q`` (n,): generalised elastic force of the constitutive law at ``q``."""
        q = self._check_q(q)
        if self._linear:
            return self.K @ q
        out = np.empty(self.n)
        if not kern.stretch_force(q, self.W, self.Phi, self.xi_star, self._ks, out) > 0.0:
            raise InputError("q", "a state with zero or non-finite stretch |v|",
                             "a configuration with stretch e = |v| > 0 at every Gauss point")
        return out

    def elastic_force_jacobian(self, q):
        """``d(K(q) q)/dq`` (n, n), exact: ``K`` for the linear law, ``K(q) + (dK/dq) q``
        for the incompressible one (:func:`~tendoscope.model._kernels.stretch_stiffness`)."""
        q = self._check_q(q)
        if self._linear:
            return self.K
        K, _, dKq = self._stiffness(q, True)
        return K + dKq

    def with_material(self, E=None, rho=None, eta=None, mu=None) -> GVSModel:
        """A new model for the same robot with other material parameters (``E`` [Pa], ``rho``
        [kg/m^3], ``eta`` [Pa*s], disk friction ``mu`` [-]; ``None`` keeps a value; see
        :meth:`Robot.with_material <tendoscope.model.robot.Robot.with_material>`). It shares
        the discretisation (grid, basis values, cross-sections, tendon routing) with this
        model and costs a few matrix scalings; this model is not changed."""
        return self.with_robot(self.robot.with_material(E=E, rho=rho, eta=eta, mu=mu))

    def with_robot(self, robot: Robot) -> GVSModel:
        """A new model of ``robot``, which must differ from this model's robot only in
        material (``E``, ``rho``, ``eta``, disk ``mu``), pre-sliding lengths or reading
        calibration (:meth:`Robot.geometry_key <tendoscope.model.robot.Robot.geometry_key>`),
        sharing this model's discretisation."""
        if not isinstance(robot, Robot) or robot.geometry_key() != self.robot.geometry_key():
            raise InputError("robot", getattr(robot, "name", robot),
                             f"robot '{self.robot.name}' with other E, rho, eta, disk mu, "
                             "pre-sliding or reading calibration only")
        new = copy.copy(self)
        new.robot = robot
        new._set_material(robot.rod)
        if self.transmission.pose_parts:
            new.transmission = self.transmission.with_friction(
                robot.tendons, [kind_of(t).friction(t) for t in robot.tendons])
        new._new_buffers()
        return new

    # ------------------------------------------------------------------ helpers

    @functools.cached_property
    def _what(self) -> dict[str, str]:
        """The validators' messages, built once (``basis.spec`` is not free: the checks run
        on every public call)."""
        return {"q": f"generalised coordinates ({self.basis.spec})",
                "x": f"state [q, qdot] ({self.basis.spec})",
                "u_e": "external-load scales (" + (", ".join(self.loads.names()) or "none") + ")"}

    def check_q(self, q, name: str = "q") -> np.ndarray:
        """``q`` (or ``qdot``) as the ``(n,)`` finite float64 vector the kernels need
        (:func:`check_vector`), each ``|q_i| <=`` :data:`tendoscope.limits.MAX_STATE` (larger
        is a blow-up or a unit mistake, not a shape); :class:`InputError` otherwise."""
        a = check_vector(name, q, self.n, self._what["q"])
        if self.n and max(map(abs, a.tolist())) > limits.MAX_STATE:
            i = int(np.argmax(np.abs(a)))
            raise InputError(f"{name}[{i}]", float(a[i]), f"|value| <= {limits.MAX_STATE:g} (generalised "
                             "coordinate or rate; larger is a blow-up: tendoscope.limits 'state')")
        return a

    _check_q = check_q

    def _check_q_qdot(self, q, qdot):
        """``(q, qdot)`` checked as :meth:`check_q` does, in one fused test for the common case
        (two contiguous float64 vectors of length n, all finite and within
        :data:`~tendoscope.limits.MAX_STATE`: ``max |x| <= MAX_STATE`` fails for inf and for a
        NaN that ``max`` meets first, ``sum(x) == sum(x)`` for any NaN); anything else goes
        through :meth:`check_q` for its one-line error."""
        n = self.n
        if (type(q) is np.ndarray and type(qdot) is np.ndarray and q.dtype == np.float64
                and qdot.dtype == np.float64 and q.shape == (n,) and qdot.shape == (n,)
                and q.flags.c_contiguous and qdot.flags.c_contiguous and n):
            v = q.tolist() + qdot.tolist()
            s = sum(v)
            if max(map(abs, v)) <= limits.MAX_STATE and s == s:
                return q, qdot
        return self._check_q(q), self._check_q(qdot, "qdot")

    def check_state(self, x, name: str = "x") -> np.ndarray:
        """A state ``x = [q, qdot]`` (2n,) (:func:`check_vector`)."""
        return check_vector(name, x, 2 * self.n, self._what["x"])

    def check_u_a(self, u_a, name: str = "u_a") -> np.ndarray:
        """Actuator forces ``u_a`` (n_a,) [N], finite and within the force limit."""
        return check_vector(name, u_a, self.n_a, "actuator forces u_a = -T [N], one per tendon",
                            "force", flatten=True)

    def check_u_e(self, u_e, name: str = "u_e") -> np.ndarray:
        """External-load scales ``u_e`` (n_e,) [-] (``None``: ones)."""
        if u_e is None:
            return self._ones_e
        return check_vector(name, u_e, self.n_e, self._what["u_e"], flatten=True)

    def node_index(self, X: float) -> int:
        """Index of the grid node at arc length ``X`` [m] (must be a node)."""
        X = check_finite("X", X, unit="m")
        i = int(np.argmin(abs(self.X - X)))
        if abs(self.X[i] - X) > 1e-9 * self.L:
            raise InputError("X", X, "an arc length that is a model node (pass it in extra_points)")
        return i

    def _kin(self, q, qd=None, want_J=True, want_Jd=False):
        qd = np.zeros(self.n) if qd is None else qd
        g = self._grid
        kern.kinematics(q, qd, g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, self._R, self._r, self._J,
                        self._Jd, want_J, want_Jd)

    # ------------------------------------------------------------------ kinematics

    def pose(self, q):
        """Rotation ``R`` (N,3,3) and position ``r`` (N,3) [m] of every node's
        cross-section frame in the spatial frame, at arc lengths ``self.X``."""
        q = self._check_q(q)
        self._kin(q, want_J=False)
        return self._R.copy(), self._r.copy()

    def jacobian(self, q, qdot=None):
        """Body Jacobians ``J`` (N,6,n) at the nodes (twist ``eta = J qdot`` in the local
        frame, [rad/s; m/s]) and, if ``qdot`` is given, ``Jdot`` (N,6,n) along ``qdot``."""
        q = self._check_q(q)
        if qdot is None:
            self._kin(q, want_J=True)
            return self._J.copy()
        qdot = self._check_q(qdot, "qdot")
        self._kin(q, qdot, want_J=True, want_Jd=True)
        return self._J.copy(), self._Jd.copy()

    def tip(self, q):
        """Tip position [m] (3,) and rotation (3,3) in the spatial frame."""
        R, r = self.pose(q)
        return r[-1], R[-1]

    def shape(self, q, n_stations: int = 41):
        """Centre line at ``n_stations`` uniform arc lengths: ``(X (n,), r (n, 3))`` [m]."""
        q = self._check_q(q)
        n_stations = limits.check_count("n_stations", n_stations, "shape stations", lo=2)
        g = self._shape_grids.get(n_stations)
        if g is None:  # stations plus the basis's section joints (no step across a jump)
            Xs = np.linspace(0.0, self.L, n_stations)
            Xg = np.union1d(Xs, self.basis.breaks(self.L))
            g = (make_grid(Xg, self.basis, self.L), np.searchsorted(Xg, Xs), Xs)
            self._shape_grids[n_stations] = g
        g, idx, Xs = g
        R = np.zeros((len(g.X), 3, 3))
        r = np.zeros((len(g.X), 3))
        kern.kinematics(q, np.zeros(self.n), g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, R, r,
                        self._J[:0], self._Jd[:0], False, False)
        return Xs.copy(), r[idx]

    def strain(self, q, X):
        """Strain twist ``xi(X) = Phi(X) q + xi_star`` (len(X), 6) [1/m, -]."""
        q = self._check_q(q)
        Xa = np.asarray(X, dtype=float)
        if not np.all(np.isfinite(Xa)) or np.any(Xa < 0) or np.any(Xa > self.L * (1 + 1e-12)):
            raise InputError("X", X, f"arc lengths in [0, L = {self.L} m]")
        return self.basis.evaluate(Xa, self.L) @ q + XI_STAR

    # ------------------------------------------------------------------ actuation

    def tendons(self, q):
        """``(Ba (n, n_a), y_a (n_a,))``: actuation matrix (eq. 11) and tendon length change
        [m] (eq. 12, deformed minus rest path length) at ``q``. Needs the kinematics only
        for disk-guided tendons."""
        q = self._check_q(q)
        return self._tendons(q, kin_done=False)

    def _tendons(self, q, kin_done):
        tr = self.transmission
        if tr.uses_pose and not kin_done:
            self._kin(q, want_J=True)
        return tr.evaluate(q, (self._R, self._r, self._J) if tr.uses_pose else None)

    def tendon_force_jacobian(self, q, u_a):
        """``d(Ba(q) u_a)/dq`` (n, n) for actuator forces ``u_a`` (n_a,) [N], exact: compiled
        for continuous tendons (:meth:`TendonTransmission.force_jacobian`), one backward pass
        over the node wrenches for disk-guided ones (:meth:`_wrench_jacobian`)."""
        q = self._check_q(q)
        u_a = np.asarray(u_a, dtype=float).reshape(self.n_a)
        out = self.transmission.force_jacobian(q, u_a, self._pose_at, skip_wrench_parts=True)
        if self.transmission.wrench_parts and np.any(u_a != 0.0):
            out += self._wrench_jacobian(q, u_a, None)
        return out

    def _wrench_jacobian(self, q, u_a, u_e):
        """Unchecked ``d(Ba_w(q) u_a + Be(q) u_e)/dq`` (n, n): the generalised force of the node
        wrenches of the transmission's wrench parts (disk-guided tendons) at actuator forces
        ``u_a`` (n_a,) [N] and, unless ``u_e`` is ``None``, of the external loads scaled by
        ``u_e`` (n_e,), differentiated exactly in one compiled backward pass
        (:func:`tendoscope.model._wrench_kernels.wrench_stiffness`)."""
        from tendoscope.model._wrench_kernels import load_wrenches, wrench_stiffness

        n, N = self.n, self.N
        self._kin(q, want_J=True)
        F = np.zeros((N, 6))
        dF = np.zeros((N, 6, n))
        if u_a is not None:
            self.transmission.add_node_wrenches(u_a, (self._R, self._r, self._J), F, dF)
        if u_e is not None and self.n_e:
            load_wrenches(u_e, self.loads.has_gravity, self._R, self._J, self._Wm, self._Msm, self.grav,
                          self.pl_idx, self.pl_wrench, self.pl_spatial, F, dF)
        out = np.zeros((n, n))
        g = self._grid
        wrench_stiffness(q, g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, F, dF, out)
        return out

    def tendon_length_jacobian(self, q):
        """Exact ``d y_a/dq`` (n_a, n) at ``q`` [m per unit q]: ``Ba^T`` for continuous and
        frictionless disk tendons, the chord-length gradient for disk tendons with capstan
        friction (where ``Ba^T`` is not a gradient; :mod:`tendoscope.model.disks`)."""
        q = self._check_q(q)
        tr = self.transmission
        if tr.uses_pose:
            self._kin(q, want_J=True)
        return tr.length_jacobian(q, (self._R, self._r, self._J) if tr.uses_pose else None)

    def _pose_at(self, q):
        """Copies of the node poses ``(R, r, J)`` at ``q`` (for finite differences)."""
        self._kin(np.ascontiguousarray(q, dtype=float), want_J=True)
        return self._R.copy(), self._r.copy(), self._J.copy()

    # compatibility views of the transmission (read-only)
    @property
    def _disk_models(self):
        return [dm for p in self.transmission.pose_parts for dm in getattr(p, "routings", ())]

    @property
    def W_t(self):
        return self.transmission.continuous.W_t

    @property
    def td(self):
        return self.transmission.continuous.td

    @property
    def tdd(self):
        return self.transmission.continuous.tdd

    @property
    def l0(self):
        """Rest path lengths [m] of the continuous tendons."""
        return self.transmission.continuous.l0

    def external(self, q, kin_done=False):
        """``Be(q)`` (n, n_e): generalised external forces per unit ``u_e`` (gravity, then
        point loads in the order given)."""
        q = self._check_q(q)
        if not kin_done:
            self._kin(q, want_J=True)
        Be = np.zeros((self.n, self.n_e))
        c = 0
        if self.loads.has_gravity:
            M = np.zeros((self.n, self.n))
            kern.assemble_dynamics(np.zeros(self.n), self._Wm, self._Msm, self._R, self._J, self._Jd,
                                   self.grav, M, np.zeros((0, 0)), Be[:, 0])
            c = 1
        if len(self.pl_idx):
            out = np.zeros((self.n, len(self.pl_idx)))
            kern.point_wrenches(self.pl_idx, self.pl_wrench, self.pl_spatial, self._R, self._J, out)
            Be[:, c:] = out
        return Be

    # ------------------------------------------------------------------ dynamics

    _u_e = check_u_e

    def evaluate(self, q, qdot, u_e=None, want_C: bool = True) -> ModelState:
        """All model terms at ``(q, qdot)``; ``u_e`` (n_e,) scales the external loads
        (default ones). ``C`` is the Coriolis matrix with ``dM/dt - 2C`` skew-symmetric
        (``None`` when ``want_C`` is false)."""
        sn, snn, sne, snc, sc = self._shapes
        qd = qdot
        if not (type(q) is np.ndarray and type(qd) is np.ndarray and q.dtype == _F8
                and qd.dtype == _F8 and q.shape == sn and qd.shape == sn and q.flags.c_contiguous
                and qd.flags.c_contiguous):
            q, qd = self._check_q(q), self._check_q(qdot, "qdot")
        # (the values of q, qdot are checked by the kernel: finite, |x| <= MAX_STATE)
        ue = self._ones_e if u_e is None else self._u_e(u_e)
        M = np.empty(snn)
        C = np.empty(snn) if want_C else self._no_jac
        Be = np.empty(sne)
        F = np.empty(sn)
        Bc = np.empty(snc)
        yc = np.empty(sc)
        fused_z = self._fused_z
        db = None if fused_z else self.transmission.disk_batch()
        if db is not None:   # disk tendons: their columns and z in the same compiled call
            na = self.n_a
            Ba, ya, z = np.empty((sn[0], na)), np.empty(na), np.empty(na)
            ok = evaluate_packed_disks(q, qd, want_C, ue, self._P, self._I, M, C, Be, F, Bc, yc, *db, Ba, ya, z)
        else:
            z = np.empty(sc) if fused_z else self._no_z
            ok = kern.evaluate_packed(q, qd, want_C, ue, self._P, self._I, M, C, Be, F, Bc, yc, z)
        if not ok:
            self._check_q(q)
            self._check_q(qd, "qdot")   # one of them raises
            raise AssertionError("evaluate_packed refused a state check_q accepts")
        if fused_z:
            Ba, ya = Bc, yc
        elif db is None:
            Ba, ya = self.transmission.complete(Bc, yc, (self._R, self._r, self._J))
            z = ya - Ba.T @ q
        K, D = (self.K, self.D) if self._linear else self._stiffness(q, False)[:2]
        return ModelState(q, qd, M, C if want_C else None, D, K, Ba, Be, F, ya, z)

    def forward_dynamics(self, q, qdot, u_a, u_e=None):
        """Generalised accelerations ``qdd`` (eq. 14) for actuator forces ``u_a`` [N]
        (negative = pulling) and external-load scales ``u_e`` (default ones)."""
        q, qd = self._check_q_qdot(q, qdot)
        u_a = self.check_u_a(u_a)
        ue = self._u_e(u_e)
        return self.system._accel(q, qd, u_a, ue)

    @property
    def system(self):
        """The :class:`~tendoscope.model.system.System` contract of this model (``f(t, x, u)``,
        its Jacobian, the SDC form and the statics residual), built on first use."""
        sys_ = self._system
        if sys_ is None:
            sys_ = self._system = System(self)
        return sys_

    def system_with(self, measurement) -> System:
        """A :class:`~tendoscope.model.system.System` of this model whose output is
        ``measurement`` (a :class:`~tendoscope.model.measurement.Measurement` of this model,
        e.g. a :class:`~tendoscope.model.measurement.Stack` of sensors); ``None``: :attr:`system`."""
        return self.system if measurement is None else System(self, measurement)

    def energy(self, q, qdot, u_e=None):
        """``(kinetic, elastic, potential)`` energy [J]: ``qd^T M qd / 2``, ``q^T K q / 2``
        and the potential of gravity and of constant spatial point forces (moments and
        local-frame loads have none and are left out). Linear law only: the incompressible
        law has no stored-energy function (docs/constitutive-law.md)."""
        if not self._linear:
            raise TendoscopeError(f"energy: the '{self.law}' law has no elastic potential "
                                  "(not hyperelastic); energy is defined for law = 'linear'")
        q = self._check_q(q)
        qd = self._check_q(qdot, "qdot")
        s = self.evaluate(q, qd, u_e, want_C=False)
        r = self._r
        ue = self.check_u_e(u_e)
        pot = 0.0
        c = 0
        if self.loads.has_gravity:
            pot -= ue[0] * float(np.sum(self.node_mass() * (r @ self.grav)))
            c = 1
        for j, p in enumerate(self.loads.points):
            if p.frame == "spatial":
                pot -= ue[c + j] * float(np.dot(p.force, r[self.pl_idx[j]]))
        return 0.5 * qd @ s.M @ qd, 0.5 * q @ self.K @ q, pot

    def rod_rhoA(self):
        """Mass per unit length ``rho A`` [kg/m] at the nodes (the rod only)."""
        return self.robot.rod.rho * self.area

    def node_mass(self):
        """Mass [kg] lumped at the nodes: the rod's quadrature share ``W rho A`` plus the
        spacer disks' masses at their nodes (what gravity pulls on; sums to :attr:`mass`)."""
        m = self.W * self.rod_rhoA()
        if len(self.disk_idx):
            np.add.at(m, self.disk_idx, self._disk_inertia[:, 3])
        return m
