"""The system contract of a GVS model: ``x' = f(t, x, u)``, its Jacobian, its SDC form and
its statics, in one object (``model.system``).

State ``x = [q; qdot]`` (2n,), inputs ``u_a`` (n_a,) actuator forces [N] (negative = pulling)
and ``u_e`` (n_e,) external-load scales (default ones), output ``y = h(x)`` (ny,) of the
system's :class:`~tendoscope.model.measurement.Measurement` (default
:class:`~tendoscope.model.measurement.TendonLengths`: ``y_a(q)`` (n_a,) tendon length changes
[m]; ``GVSModel.system_with(measurement)`` for other sensors). Units and frames as in
:mod:`tendoscope.model.gvs`.

Statics (:mod:`tendoscope.simulation.statics`), simulation
(:mod:`tendoscope.simulation.simulate`), the observers (:mod:`tendoscope.estimation`) and
identification use only this object. The public methods validate their arguments; the
``_rhs`` / ``_sdc`` methods are the stable private fast paths (no checks, contiguous float
arrays of the right shapes), as python-control's ``_rhs`` is for ``dynamics()``. Which
tendons are fused into the compiled kernels and which need the node poses is decided here
and in :class:`~tendoscope.model.transmission.TendonTransmission`, nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from tendoscope.errors import InputError
from tendoscope.model import _kernels as kern
from tendoscope.model._batch_kernels import (
    accelerations_disks,
    accelerations_many,
    tendon_lengths_disks,
    tendon_lengths_many,
)
from tendoscope.model._inertial_wrench_kernels import inertial_wrench_terms
from tendoscope.model._wrench_kernels import load_stiffness, wrench_stiffness
from tendoscope.model.checks import check_vector
from tendoscope.model.measurement import Measurement, TendonLengths, is_tendon_lengths

if TYPE_CHECKING:
    from tendoscope.model.gvs import GVSModel


@dataclass
class SDC:
    """SDC matrices (paper eq. 15) at one state and the input ``u`` they were asked for:
    ``x' = A x + B u``, ``y = C x + z``."""

    A: np.ndarray   # (2n, 2n)
    B: np.ndarray   # (2n, n_a + n_e)
    C: np.ndarray   # (ny, 2n) output rows of the measurement (paper: [Ba^T, 0])
    z: np.ndarray   # (ny,)
    u: np.ndarray   # (n_a + n_e,) the input [u_a; u_e]

    @property
    def drift(self) -> np.ndarray:
        """``B u`` (2n,)."""
        return self.B @ self.u


class System:
    """``x' = f(t, x, u)`` of one :class:`~tendoscope.model.gvs.GVSModel` (time-invariant: ``t``
    is accepted for the integrator interface and ignored)."""

    def __init__(self, model: GVSModel, measurement: Measurement | None = None):
        self.model = model
        #: the output ``y = h(x)`` (default the tendon length changes, paper eq. 12)
        self.measurement = TendonLengths(model) if measurement is None else measurement
        if not isinstance(self.measurement, Measurement) or self.measurement.model is not model:
            raise InputError("measurement", type(self.measurement).__name__,
                             "a Measurement of this model (tendoscope.model.measurement)")
        self.ny = self.measurement.ny
        self._tendons_only = is_tendon_lengths(self.measurement)
        self._y_what = ("tendon length changes [m], one per tendon" if self._tendons_only
                        else "readings " + self.measurement.describe())
        self.n = model.n
        self.n_x = 2 * model.n
        self.n_a = model.n_a
        self.n_e = model.n_e
        #: the default external-load scales, ones (n_e,): shared, do not modify (kept writable
        #: so the compiled kernels see one array type and compile once)
        self.default_u_e = model._ones_e
        self._fused = not model.transmission.uses_pose
        self._load_work = None   # (N, 6), (N, 6, n) work arrays of load_jacobian, made on first use
        self._inertial_work = None   # work arrays of _residual_jacobian, made on first use

    # ------------------------------------------------------------------ validation

    def _x(self, x):
        return self.model.check_state(x)

    def _ua(self, u_a):
        return np.zeros(self.n_a) if u_a is None else self.model.check_u_a(u_a)

    def _ue(self, u_e):
        return self.model.check_u_e(u_e)

    # ------------------------------------------------------------------ dynamics

    def dynamics(self, t, x, u_a=None, u_e=None) -> np.ndarray:
        """``x' = [qdot; qdd]`` (2n,) with ``qdd`` from eq. (14)."""
        return self._rhs(self._x(x), self._ua(u_a), self._ue(u_e))

    def _rhs(self, x, u_a, u_e) -> np.ndarray:
        n = self.n
        out = np.empty(2 * n)
        out[:n] = x[n:]
        out[n:] = self._accel(np.ascontiguousarray(x[:n]), np.ascontiguousarray(x[n:]), u_a, u_e)
        return out

    def _accel(self, q, qd, u_a, u_e):
        """``qdd`` (eq. 14) without checks: one fused kernel when no tendon needs node poses."""
        m = self.model
        if self._fused:
            K, D = (m.K, m.D) if m._linear else m._stiffness(q, False, m._KD)[:2]
            w = m._kernel_work
            return kern.accelerations_packed(q, qd, u_a, u_e, m._P, m._I, K, D, w.M, w.C, w.Ba, w.ya)
        s = m.evaluate(q, qd, u_e)
        return np.linalg.solve(s.M, s.Ba @ u_a + s.F - (s.C + s.D) @ qd - s.K @ q)

    def _accel_many(self, Q, QD, u_a, UE):
        """``qdd`` (P, n) of :meth:`_accel` for the rows of ``Q``, ``QD`` (P, n) under the
        same ``u_a`` and per-row external scales ``UE`` (P, n_e), unchecked: one compiled call
        for the fused linear-law models (:mod:`tendoscope.model._batch_kernels`), else row by
        row."""
        m = self.model
        if self._fused and m._linear:
            out = np.empty(Q.shape)
            accelerations_many(np.ascontiguousarray(Q), np.ascontiguousarray(QD), u_a,
                               np.ascontiguousarray(UE), m.loads.has_gravity, tuple(m._kernel_args),
                               m.K, m.D, tuple(m._kernel_work), out)
            return out
        if m._linear and (db := m.transmission.disk_batch()) is not None:   # disk tendons
            return accelerations_disks(m, Q, QD, u_a, UE, db)
        return np.array([self._accel(np.ascontiguousarray(Q[p]), np.ascontiguousarray(QD[p]), u_a, UE[p])
                         for p in range(Q.shape[0])]).reshape(Q.shape)

    def _output_many(self, X):
        """``h`` (P, ny) of the :attr:`measurement` at the rows of ``X`` (P, 2n), unchecked: one
        compiled call for the tendon lengths of continuous-only models, else row by row."""
        tr = self.model.transmission
        if self._tendons_only and tr._identity:
            c = tr.continuous
            out = np.empty((X.shape[0], self.ny))
            tendon_lengths_many(np.ascontiguousarray(X[:, :self.n]), c.W_t, c.Phi, c.xi_star, c.td, c.tdd,
                                c.l0, np.zeros((self.n, self.ny)), np.zeros(self.ny), out)
            return out
        if self._tendons_only and (db := tr.disk_batch()) is not None:   # disk tendons
            return tendon_lengths_disks(self.model, X[:, :self.n], db)
        return np.array([self.measurement.h(x) for x in X]).reshape(X.shape[0], self.ny)

    def jacobian(self, t, x, u_a=None, u_e=None) -> np.ndarray:
        """The exact linearisation ``df/dx`` (2n, 2n) of :meth:`dynamics`,
        ``[[0, I], [-M^-1 d rho/dq, -M^-1 d rho/dqdot]]`` with the derivatives of the residual
        ``rho = M(q) qdd + C(q, qdot) qdot + D(q) qdot + K(q) q - Ba(q) u_a - Be(q) u_e`` at
        fixed ``qdd`` (:meth:`_residual_jacobian`): the inertial terms (``dM/dq qdd``,
        ``d(C qdot)/dq``, ``d(C qdot)/dqdot``) analytic, the ones the base-wrench Jacobian
        takes (:mod:`tendoscope.model._inertial_wrench_kernels`). The external loads
        (gravity, point loads) carry stiffness (a 1 N tip load moves the softest eigenvalue by
        about half), and so does the incompressible law's stretch-dependent damping
        (``d(D(q) qdot)/dq``); both are in."""
        return self._linearise(self._x(x), self._ua(u_a), self._ue(u_e))[0]

    def _linearise(self, x, ua, ue):
        """:meth:`jacobian` without checks, with the model evaluation it was built from:
        ``(Jm, s, Minv, qdd)``, ``s`` the :meth:`GVSModel.evaluate` result at ``x`` under
        ``ue``, ``Minv = s.M^-1`` and ``qdd`` the accelerations under ``ua`` (the filters
        reuse them for ``f`` and the load columns)."""
        n = self.n
        m = self.model
        q = np.ascontiguousarray(x[:n])
        qd = np.ascontiguousarray(x[n:])
        s = m.evaluate(q, qd, ue)
        Minv = np.linalg.inv(s.M)
        qdd = Minv @ (s.Ba @ ua + s.F - (s.C + s.D) @ qd - s.K @ q)
        rq, rv, _ = self._residual_jacobian(q, qd, qdd, ua, ue)
        Jm = np.zeros((2 * n, 2 * n))
        Jm[:n, n:] = np.eye(n)
        Jm[n:, :n] = -Minv @ rq
        Jm[n:, n:] = -Minv @ rv
        return Jm, s, Minv, qdd

    def _inertial_arrays(self):
        """The work arrays ``(R, r, J, Jd, Jdd, F, dF, Hx, Wa, M, Cv, Wb)`` of
        :func:`~tendoscope.model._inertial_wrench_kernels.inertial_wrench_terms`, made on first
        use and reused (their contents are the last call's)."""
        if self._inertial_work is None:
            N, n = self.model.N, self.n
            self._inertial_work = (np.zeros((N, 3, 3)), np.zeros((N, 3)), np.zeros((N, 6, n)),
                                   np.zeros((N, 6, n)), np.zeros((N, 6, n)), np.zeros((N, 6)),
                                   np.zeros((N, 6, n)), np.zeros((6, 2 * n)), np.zeros((6, n)),
                                   np.zeros((n, n)), np.zeros((n, n)), np.zeros(6))
        return self._inertial_work

    def _residual_jacobian(self, q, qd, qdd, ua, ue):
        """Unchecked ``(d rho/dq, d rho/dqdot, work)`` of the forward dynamics' residual
        ``rho = M(q) qdd + C(q, qdot) qdot + D(q) qdot + K(q) q - Ba(q) u_a - Be(q) u_e`` at
        fixed accelerations ``qdd`` (n, n each), exact for the discrete model: ``d(K q)/dq``,
        ``(dD/dq) qdot`` (the incompressible law,
        :func:`~tendoscope.model._kernels.stretch_damping_jacobian`), the continuous tendons'
        compiled ``d(Ba u_a)/dq``, and one backward pass
        (:func:`~tendoscope.model._wrench_kernels.wrench_stiffness`) over the node wrenches of
        the loads, the inertia (``M qdd + C qdot = -sum J^T w`` of the inertial wrenches, with
        their analytic ``d/dq`` and ``d/dqdot``:
        :func:`~tendoscope.model._inertial_wrench_kernels.inertial_wrench_terms`) and the
        disk tendons. ``work`` is :meth:`_inertial_arrays` with that kernel's outputs
        (:meth:`BaseWrench.H <tendoscope.model.measurement_wrench.BaseWrench.H>` reads ``Hx``,
        ``Wa``, ``M``); ``dF`` is overwritten by the backward pass."""
        m = self.model
        n = self.n
        work = self._inertial_arrays()
        R, r, J, Jd, Jdd, F, dF, Hx, Wa, M, Cv, Wb = work
        g = m._grid
        inertial_wrench_terms(True, q, qd, qdd, ue, m.loads.has_gravity, g.H, g.Phi1, g.Phi2, g.xs1,
                              g.xs2, R, r, J, Jd, Jdd, m._Wm, m._Msm, m.grav, m.pl_idx, m.pl_wrench,
                              m.pl_spatial, F, dF, Hx, Wa, M, Cv, Wb)
        if m._linear:
            rq = m.K.copy()
            rv = m.D + Cv
        else:
            K, D, rq = m._stiffness(q, True)
            rq += K
            dDq = np.empty((n, n))
            kern.stretch_damping_jacobian(q, qd, m.W, m.Phi, m.xi_star, m._ds, dDq)
            rq += dDq
            rv = D + Cv
        tr = m.transmission
        if np.any(ua != 0.0):
            rq -= tr.force_jacobian(q, ua, m._pose_at, skip_wrench_parts=True)
            if tr.wrench_parts:
                tr.add_node_wrenches(ua, (R, r, J), F, dF)
        ws = np.zeros((n, n))
        wrench_stiffness(q, g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, F, dF, ws)   # d(sum J^T w)/dq
        rq -= ws
        return rq, rv, work

    def output(self, x) -> np.ndarray:
        """``y = h(x)`` (ny,) of the :attr:`measurement` (default ``y_a(q)`` [m])."""
        return self.measurement.h(self._x(x))

    def output_jacobian(self, x) -> np.ndarray:
        """Exact ``dh/dx`` (ny, 2n) of the :attr:`measurement`."""
        return self.measurement.H(self._x(x))

    def check_output(self, y, name: str = "y_a") -> np.ndarray:
        """A reading ``y`` (ny,) of the :attr:`measurement`: finite, one per output."""
        return check_vector(name, y, self.ny, self._y_what, flatten=True)

    # ------------------------------------------------------------------ SDC

    def sdc(self, x, u_a=None, u_e=None) -> SDC:
        """The SDC matrices of eq. (15) at ``x = [q, qdot]`` (see :mod:`tendoscope.estimation.sdc`)."""
        x = self._x(x)
        return self._sdc(x, self._ua(u_a), self._ue(u_e))

    def _sdc(self, x, ua, ue) -> SDC:
        m, n, na, ne = self.model, self.n, self.n_a, self.n_e
        q, qd = np.ascontiguousarray(x[:n]), np.ascontiguousarray(x[n:])
        u = np.concatenate([ua, ue])
        if self._fused:
            A = np.empty((2 * n, 2 * n))
            B = np.empty((2 * n, na + ne))
            Cy = np.empty((na, 2 * n))
            z = np.empty(na)
            K, D = (m.K, m.D) if m._linear else m._stiffness(q, False, m._KD)[:2]
            kern.sdc_matrices(q, qd, *m._kernel_args, K, D, m.loads.has_gravity, *m._kernel_work, A, B, Cy, z)
            if not self._tendons_only:
                Cy, z = self.measurement.sdc(x)
            return SDC(A, B, Cy, z, u)
        s = m.evaluate(q, qd, ue)
        sol = np.linalg.solve(s.M, np.concatenate([s.K, s.C + s.D, s.Ba, s.Be], axis=1))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -sol[:, :n]
        A[n:, n:] = -sol[:, n:2 * n]
        B = np.zeros((2 * n, na + ne))
        B[n:] = sol[:, 2 * n:]
        if not self._tendons_only:
            return SDC(A, B, *self.measurement.sdc(x), u)
        Cy = np.zeros((na, 2 * n))
        Cy[:, :n] = s.Ba.T
        return SDC(A, B, Cy, s.z_a, u)

    # ------------------------------------------------------------------ statics

    def static_residual(self, q, u_a, u_e=None):
        """``r(q) = K(q) q - Ba(q) u_a - Be(q) u_e`` [generalised force] and its scale
        ``max(|K q|, |Ba u_a|, |Be u_e|, tiny)``."""
        m = self.model
        q = m.check_q(q)
        Ba, _ = m.tendons(q)
        Be = m.external(q)
        ue = self._ue(u_e)
        Kq = m.elastic_force(q)
        act = Ba @ self._ua(u_a)
        F = Be @ ue
        scale = max(np.linalg.norm(Kq), np.linalg.norm(act), np.linalg.norm(F), 1e-300)
        return Kq - act - F, scale

    def static_jacobian(self, q, u_a, u_e=None):
        """Exact ``dr/dq = d(K q)/dq - d(Ba u_a)/dq - d(Be u_e)/dq`` (``d(K q)/dq = K`` for the
        linear law): the continuous tendons' compiled term, and the disk tendons' and the
        external loads' together in one backward pass over their node wrenches
        (:meth:`GVSModel._wrench_jacobian <tendoscope.model.gvs.GVSModel._wrench_jacobian>`)."""
        m = self.model
        q = m.check_q(q)
        return m.elastic_force_jacobian(q) - self._force_jacobian(q, self._ua(u_a), self._ue(u_e))

    def _force_jacobian(self, q, ua, ue):
        """Unchecked ``d(Ba(q) u_a + Be(q) u_e)/dq`` (n, n): the continuous tendons' compiled
        term plus one backward pass over the node wrenches of the disk tendons and the loads
        (the loads alone take :meth:`load_jacobian`'s cached work arrays)."""
        m = self.model
        Jt = m.transmission.force_jacobian(q, ua, m._pose_at, skip_wrench_parts=True)
        loads = bool(self.n_e) and np.any(ue != 0.0)
        if m.transmission.wrench_parts and np.any(ua != 0.0):
            Jt = Jt + m._wrench_jacobian(q, ua, ue if loads else None)
        elif loads:
            Jt = Jt + self.load_jacobian(q, ue)
        return Jt

    def load_jacobian(self, q, u_e=None):
        """``d(Be(q) u_e)/dq`` (n, n), exact for the discrete model, in one compiled call
        (:func:`tendoscope.model._wrench_kernels.load_stiffness`: the loads' node wrenches,
        with ``d(R^T x)/dq_i = -[omega_i]x R^T x`` for spatial-frame loads, through one
        backward pass, the one :meth:`static_jacobian` takes). Zero without external loads."""
        m = self.model
        n = m.n
        ue = self._ue(u_e)
        q = np.ascontiguousarray(q, dtype=float)
        out = np.zeros((n, n))
        if not self.n_e or not np.any(ue != 0.0):
            return out
        if self._load_work is None:
            self._load_work = (np.empty((m.N, 6)), np.empty((m.N, 6, n)))
        g = m._grid
        load_stiffness(q, ue, m.loads.has_gravity, g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, m._R, m._r,
                       m._J, m._Jd, m._Wm, m._Msm, m.grav, m.pl_idx, m.pl_wrench, m.pl_spatial,
                       *self._load_work, out)
        return out
