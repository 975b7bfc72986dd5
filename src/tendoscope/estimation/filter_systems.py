"""The filters' systems (:mod:`tendoscope.estimation.filtering` describes what a system
offers): :class:`GVSSystem`, the GVS model with optional unknown load and any readings, and
:class:`LinearSystem`, ``x' = A x + B u``, ``y = C x`` (tests, and comparison with textbook
filters). Both are re-exported by :mod:`~tendoscope.estimation.filtering`."""

from __future__ import annotations

import numpy as np

from tendoscope.errors import InputError
from tendoscope.estimation.load import LoadAugmentation
from tendoscope.model.gvs import GVSModel
from tendoscope.model.measurement import TendonLengths


class GVSSystem:
    """The GVS model as a filter system, state ``[q, qdot]`` or ``[q, qdot, w]`` with
    ``load`` (units: :mod:`tendoscope.model.basis`; ``w`` in N, N*m, spatial frame).
    Uses the model's system contract (:mod:`tendoscope.model.system`): ``f`` from its
    unchecked fast path ``_rhs`` (the inputs are checked once per sample by the estimator),
    ``df/dx`` from :meth:`~tendoscope.model.system.System.jacobian` (with the stiffness of
    the known and unknown loads) plus the load columns
    ``M^-1 Bw`` of the SDC form, ``h = y_a`` and ``H = [Ba^T, 0]`` from
    :meth:`GVSModel.tendons`. With a load, the system is that of
    :attr:`LoadAugmentation.load_model` (the unit loads appended to the known ones)."""

    def __init__(self, model: GVSModel, load: LoadAugmentation | None = None, measurement=None):
        if load is not None and load.model is not model:
            raise InputError("load", "another model", "a LoadAugmentation of the estimator's model")
        self.model = model
        self.load = load
        self.n = model.n
        self.nx = 2 * model.n if load is None else load.nx
        #: the readings (:mod:`tendoscope.model.measurement`; default the tendon lengths)
        self._msys = model.system_with(measurement)   # the model's system with these readings
        self.measurement = self._msys.measurement
        self.ny = self.measurement.ny
        self._sys = (model if load is None else load.load_model).system
        #: the load model's decay matrix (LoadAugmentation.leak_matrix), taken at the mean by
        #: :meth:`jacobian` once per prediction and held over the step (sigma points too)
        self._leak = None if load is None else load.leak * np.eye(load.n_w)
        #: the rows of the tendon-length readings among the outputs (load_prior), or None
        self._tendon_rows = None
        i = 0
        for p in getattr(self.measurement, "parts", (self.measurement,)):
            if isinstance(p, TendonLengths):
                self._tendon_rows = slice(i, i + p.ny)
                break
            i += p.ny

    def _inputs(self, x, u_a, u_e):
        ue = self.model.system.default_u_e if u_e is None else np.asarray(u_e, dtype=float)
        ua = np.asarray(u_a, dtype=float)
        return ua, ue, (ue if self.load is None else self.load.u_e(ue, x[2 * self.n:]))

    def f(self, x, u_a, u_e=None) -> np.ndarray:
        ua, _, ue = self._inputs(x, u_a, u_e)
        out = np.zeros(self.nx)
        out[:2 * self.n] = self._sys._rhs(x[:2 * self.n], ua, ue)
        if self.load is not None:
            out[2 * self.n:] = -self._leak @ x[2 * self.n:]
        return out

    def f_many(self, X, u_a, u_e=None) -> np.ndarray:
        """:meth:`f` at every row of ``X`` (P, nx) (the UKF's sigma points), in one compiled
        call where the model allows (:meth:`~tendoscope.model.system.System._accel_many`)."""
        n, n2 = self.n, 2 * self.n
        ua, ue_known, _ = self._inputs(X[0], u_a, u_e)
        P = X.shape[0]
        if self.load is None:
            UE = np.broadcast_to(ue_known, (P, ue_known.size))
        else:
            ue_known = self.model.check_u_e(ue_known)
            UE = np.zeros((P, ue_known.size + self.load.n_all))
            UE[:, :ue_known.size] = ue_known
            UE[:, ue_known.size + self.load.keep] = X[:, n2:]
        out = np.zeros((P, self.nx))
        out[:, :n] = X[:, n:n2]
        out[:, n:n2] = self._sys._accel_many(X[:, :n], X[:, n:n2], ua, UE)
        if self.load is not None:
            out[:, n2:] = -X[:, n2:] @ self._leak.T
        return out

    def linear_part(self, x, u_a, u_e=None) -> np.ndarray:
        """SDC matrix ``A(x)`` (with the load columns) plus the stiffness of the external
        loads, ``M^-1 d(Be u_e)/dq`` (the unknown load at its estimate): a cheap stiff linear
        part (the tendon-force derivative is left out)."""
        ua, ue, ue_all = self._inputs(x, u_a, u_e)
        A = self._sys.sdc(x[:2 * self.n], ua, ue).A if self.load is None else self.load.sdc(x, ua, ue).A
        n = self.n
        if self._sys.n_e and np.any(ue_all != 0.0):
            q = np.ascontiguousarray(x[:n])
            M = self._sys.model.evaluate(q, x[n:2 * n], ue_all, want_C=False).M
            A[n:2 * n, :n] += np.linalg.solve(M, self._sys.load_jacobian(q, ue_all))
        return A

    def jacobian(self, x, u_a, u_e=None) -> np.ndarray:
        """``df/dx``: the model's linearisation (``System.jacobian``: stiffness, tendon
        force and damping terms) plus the exact load columns ``M^-1 Bw``."""
        ua, _, ue = self._inputs(x, u_a, u_e)
        n2 = 2 * self.n
        J = np.zeros((self.nx, self.nx))
        J[:n2, :n2] = self._sys.jacobian(0.0, x[:n2], ua, ue)
        if self.load is not None:
            J[:, n2:] = self.load.sdc(x, ua, self._inputs(x, u_a, u_e)[1]).A[:, n2:]
            self._leak = -J[n2:, n2:]
        return J

    def linearise(self, x, u_a, u_e, u_a1, u_e1):
        """``(J, f0, df)`` of one prediction from a single model evaluation at ``x``:
        ``J`` = :meth:`jacobian` at ``(u_a, u_e)``, ``f0`` = :meth:`f` there and
        ``df = f(x, u_a1, u_e1) - f0``. ``f`` is affine in the inputs, ``qdd = M^-1 (Ba u_a +
        Be u_e - (C + D) qdot - K q)`` (the model's general path), so both come from the same
        ``M^-1``, ``Ba``, ``Be`` as ``J``; the load columns ``M^-1 Bw`` and the load model's
        decay matrix too (as :meth:`LoadAugmentation.sdc`, from the SDC matrix
        ``[[0, I], [-M^-1 K, -M^-1 (C + D)]]`` and ``[Ba^T, 0]``). Equal to the separate
        calls to round-off; one evaluation (and kinematics) instead of four."""
        ua, ue_known, ue = self._inputs(x, u_a, u_e)
        ua1, _, ue1 = self._inputs(x, u_a1, u_e1)
        n, n2 = self.n, 2 * self.n
        Jm, s, Minv, qdd = self._sys._linearise(x[:n2], ua, ue)
        J = np.zeros((self.nx, self.nx))
        J[:n2, :n2] = Jm
        f0 = np.zeros(self.nx)
        f0[:n] = x[n:n2]
        f0[n:n2] = qdd
        df = np.zeros(self.nx)
        df[n:n2] = Minv @ (s.Ba @ (ua1 - ua) + s.Be @ (ue1 - ue))
        if self.load is not None:
            ld = self.load
            G = J[:n2, n2:]
            G[n:] = Minv @ s.Be[:, ld.n_e + ld.keep]
            A = Jm.copy()
            A[n:, :n] = -Minv @ s.K
            C = np.zeros((self.model.n_a, n2))
            C[:, :n] = s.Ba.T
            self._leak = ld._leak_from(A, G, C)
            J[n2:, n2:] = -self._leak
            f0[n2:] = -self._leak @ x[n2:]
        return J, f0, df

    def load_prior(self, J, f0, x, Qc, R, h):
        """The filters' detectability-aware load prior for one prediction over ``h`` [s]
        (:meth:`LoadAugmentation.filter_prior`), after :meth:`linearise` at ``x``: returns
        ``Qc`` with its load rows shaped (``D``) and adds the extra decay ``Lambda_f`` of
        the directions the tendons barely see to the load rows of ``J`` and ``f0`` (in place)
        and to the held decay matrix (the sigma points' and the substeps'). ``R``: the
        readings' covariance (the tendon rows give ``r = R h``). Without a load: ``Qc``."""
        ld = self.load
        if ld is None or ld.n_w == 0:
            return Qc
        n2 = 2 * self.n
        rows = self._tendon_rows
        r = None if rows is None else float(np.mean(np.diag(R)[rows])) * h
        out = ld.filter_prior(Qc[n2:, n2:], r)
        if out is None:   # every direction seen alike: nothing changes
            return Qc
        D, lam = out
        self._leak = self._leak + lam
        J[n2:, n2:] -= lam
        f0[n2:] -= lam @ x[n2:]
        Qs = Qc.copy()
        Qs[n2:, n2:] = D @ Qc[n2:, n2:] @ D.T
        Qs[:n2, n2:] = Qc[:n2, n2:] @ D.T
        Qs[n2:, :n2] = D @ Qc[n2:, :n2]
        return Qs

    def h(self, x) -> np.ndarray:
        """The measurement's ``h`` at ``[q, qdot]`` (default ``y_a(q)`` [m]), plus the
        estimated load's share for a sensor that reads it (the base wrench,
        :meth:`~tendoscope.model.measurement.MeasurementBase.load_terms`)."""
        y = self.measurement.h(x[:2 * self.n])
        t = self._load_terms(x)
        return y if t is None else y + t[0]

    def h_many(self, X) -> np.ndarray:
        """:meth:`h` at every row of ``X`` (P, nx), in one compiled call where the model allows
        (:meth:`~tendoscope.model.system.System._output_many`); row by row where the sensor
        reads the estimated load (its share is not in the batched call)."""
        if self._load_terms_on:
            return np.array([self.h(x) for x in X])
        return self._msys._output_many(X[:, :2 * self.n])

    def H(self, x) -> np.ndarray:
        """The measurement's exact Jacobian ``dh/dx``: for tendon lengths ``[dy_a/dq, 0]``,
        which is ``Ba^T`` except for disk tendons with friction; the load columns are zero
        unless the sensor reads the load (its ``load_terms``)."""
        n2 = 2 * self.n
        out = np.zeros((self.ny, self.nx))
        out[:, :n2] = self.measurement.H(x[:n2])
        t = self._load_terms(x)
        if t is not None:
            out[:, :self.n] += t[1]
            out[:, n2:] = t[2][:, self.load.keep]
        return out

    @property
    def _load_terms_on(self) -> bool:
        """Whether the sensor reads the estimated load (its ``load_terms``)."""
        return self.load is not None and getattr(self.measurement, "has_load_terms", False)

    def _load_terms(self, x):
        if not self._load_terms_on:
            return None
        return self.load.measurement_load_terms(self.measurement, x)


class LinearSystem:
    """``x' = A x + B u``, ``y = C x`` (``u = u_a``; ``u_e`` ignored)."""

    def __init__(self, A, B, C):
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        self.C = np.asarray(C, dtype=float)
        self.nx = self.A.shape[0]
        self.ny = self.C.shape[0]

    def f(self, x, u_a, u_e=None):
        return self.A @ x + self.B @ np.asarray(u_a, dtype=float)

    def f_many(self, X, u_a, u_e=None):
        return X @ self.A.T + self.B @ np.asarray(u_a, dtype=float)

    def jacobian(self, x, u_a, u_e=None):
        return self.A

    linear_part = jacobian

    def linearise(self, x, u_a, u_e, u_a1, u_e1):
        f0 = self.f(x, u_a)
        return self.jacobian(x, u_a), f0, self.f(x, u_a1) - f0

    def h(self, x):
        return self.C @ x

    def h_many(self, X):
        return X @ self.C.T

    def H(self, x):
        return self.C
