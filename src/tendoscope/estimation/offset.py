"""A slowly drifting load-cell offset as part of the estimated state (issue 18, item 3).

A load cell reads ``T_read = g T + o`` (``load_gain`` g, ``load_offset`` o of a tendon;
:class:`~tendoscope.estimation.tendon_effects.LoadCellCorrection` turns the readings back
into tensions with the robot file's ``o``). When the offset drifts, ``o + d`` with an
unknown ``d`` [N] per tendon, the true actuator force is ``u_a = (u_read + o + d) / g``, so
the drift acts on the dynamics exactly like an input-side bias ``Ba(q) d / g``. The
observer carries ``d`` as a random walk of intensity ``offset_drift`` [N/sqrt(s)]::

    [q; qdot; d]' = [[0, I, 0], [-M^-1 K, -M^-1 (C + D), M^-1 Ba G^-1], [0, 0, 0]] [q; qdot; d]
                    + [0; M^-1 [Ba, Be] u; 0],       y = [C(x), 0] [q; qdot; d] + z

(``G = diag(g)``). This is the structure of the unknown-load augmentation
(:class:`~tendoscope.estimation.load.LoadAugmentation`) with the actuator columns of ``B``
in place of the unit point-load columns, and :class:`OffsetAugmentation` offers the same
interface to the SDRE observer.

Observability: at the eigenvalue 0 of the random walk the PBH vector ``[xi; v]`` solves
``A xi + G_d v = 0``, ``C xi = 0``, i.e. ``O_d v = 0`` with the static map
``O_d = -C A^-1 G_d = Ba^T K^-1 Ba / g`` (the tendon-space compliance [m/N]): with the tendon
length readings every offset is observable wherever the tendons bend the rod
independently. :class:`OffsetAugmentation` runs the PBH test
(:func:`~tendoscope.estimation.pbh.pbh_test`) of the augmented pair at the reference state
(default the rest state), with and without the SDRE's ``alpha`` shift, and refuses
(:class:`~tendoscope.errors.InputError`) a robot where it is not detectable.

How the offset enters is written once, here (:meth:`OffsetAugmentation.true_u_a`,
:meth:`OffsetAugmentation.input_columns`), for every estimator:

- the SDRE observer takes the columns ``M^-1 Ba / g`` into its SDC matrix ``A``
  (:meth:`OffsetAugmentation.sdc`);
- the Kalman filters (:class:`OffsetSystem`, the filter system of
  :meth:`OffsetAugmentation.filter_system`) evaluate the model at the true force
  ``u_a + d / g`` (prediction of every sigma point, the tendon-force stiffness of the
  Jacobian at that force) and take ``M^-1 Ba / g`` as the Jacobian's offset columns; ``d`` is
  a random walk of spectral density ``offset_drift^2`` [N^2/s], initial standard deviation
  :data:`FILTER_P0_OFFSET`. The readings do not depend on ``d`` (zero columns of ``H``).

It does not combine with unknown loads (``--load``): at steady state the readings see the
offsets through ``O_d = Ba^T K^-1 Ba / g`` and a load through ``O_w = Ba^T K^-1 Bw``, both
with one row per tendon reading, so the ``n_a`` readings would have to separate ``n_a``
offsets and at least one load component: the joint static map ``[O_d, O_w]`` always has a
null space (at steady state a tip force and a tension offset that bend the rod the same way
read the same; the load model's own decay, not the data, would decide the split), so the
estimators refuse the combination.

What the state cannot do (measured in docs/friction.md, "A drifting offset"): tell a cell
offset from the model's own static error of the tendon readings against the force, which
acts through the same map. With a model that matches the plant (a slow sweep, the true robot
file) it reads a 0.4 N drift to 0.04 N and does not hurt without drift; on a dynamic run
whose model error reads as -0.2 N it makes the SDRE's estimate worse.
"""

from __future__ import annotations

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.estimation.load import LOAD_STATUS_ESTIMATED, LoadEstimate
from tendoscope.estimation.sdc import SDC, sdc_form, sdc_unchecked
from tendoscope.estimation.tendon_effects import offset_force
from tendoscope.model.gvs import GVSModel, check_vector

OFFSET_PBH_RTOL = 1e-8
"""Relative PBH margin below which the augmented pair counts as not detectable
(:func:`~tendoscope.estimation.pbh.pbh_test`): above round-off of the balanced pair, far
below the margin of a well-posed robot (2.3e-5 on the one-tendon prototype,
``ky=3,ex=1``); two tendons with the same path give about 1e-16 (only the sum of their
offsets is seen)."""


FILTER_P0_OFFSET = 0.05
"""[N] initial standard deviation of each offset drift in the Kalman filters: the drift
starts at zero (the robot file's ``load_offset`` is the calibration), and a cell tared on
the bench is off by a few hundredths of a newton (the issue-18 bench: 0.06 N uncalibrated)."""


class OffsetAugmentation:
    """Augments a model's state with the drift ``d`` [N] of each load cell's offset.

    Parameters
    ----------
    model : GVSModel
        The observer's model (its robot's ``load_gain`` / ``load_offset`` are the calibration
        the drift is added to).
    offset_drift : float
        Random-walk intensity [N/sqrt(s)] of each offset (for the SDRE: its weight in ``Q``,
        ``offset_drift^2``).
    x_ref : array, optional
        Reference state ``[q, qdot]`` of the detectability check (default rest).
    alpha : float
        The observer's decay-rate shift [1/s]: the shifted pair must be detectable too.
    """

    def __init__(self, model: GVSModel, offset_drift: float, x_ref=None, alpha: float = 0.0):
        from tendoscope.model.tendons import load_cell

        self.model = model
        self.offset_drift = check_finite("offset_drift", offset_drift, positive=True, unit="N/sqrt(s)")
        self.n, self.n_a, self.n_e = model.n, model.n_a, model.n_e
        self.n_w = self.n_a
        self.gain, self.base_offset = load_cell(model.robot.tendons)
        self.labels = [f"offset{i + 1}" for i in range(self.n_a)]   # tendon 1..n_a
        self.status = [LOAD_STATUS_ESTIMATED] * self.n_a
        x_ref = np.zeros(2 * self.n) if x_ref is None else np.asarray(x_ref, dtype=float)
        self.pbh = self.check_detectable(x_ref, alpha)

    @property
    def nx(self) -> int:
        """Size of the augmented state ``[q, qdot, d]``."""
        return 2 * self.n + self.n_w

    def noise(self, default=None) -> np.ndarray:
        """Random-walk intensities [N/sqrt(s)] of the offsets (``default`` is not used: the
        intensity is always given)."""
        return np.full(self.n_w, self.offset_drift)

    def p0(self) -> np.ndarray:
        """Initial standard deviations [N] of the drifts in the Kalman filters
        (:data:`FILTER_P0_OFFSET`)."""
        return np.full(self.n_w, FILTER_P0_OFFSET)

    def true_u_a(self, u_a, d) -> np.ndarray:
        """The true actuator forces [N] under the calibrated forces ``u_a`` (n_a,) [N] and the
        drifts ``d`` [N] (n_a,) or (P, n_a): ``u_a + d / g``
        (:func:`~tendoscope.estimation.tendon_effects.offset_force`)."""
        return u_a + offset_force(d, self.gain)

    def input_columns(self, Bu) -> np.ndarray:
        """The offsets' columns of a state matrix whose actuator columns are ``Bu`` (rows, n_a):
        ``Bu / g`` (the derivative of the dynamics with respect to ``d`` [per N]; ``Bu`` times
        :func:`~tendoscope.estimation.tendon_effects.offset_force` of unit drifts)."""
        return Bu * offset_force(np.ones(self.n_a), self.gain)[None, :]

    def filter_system(self, measurement=None):
        """The Kalman filters' system of the augmented state (:class:`OffsetSystem`)."""
        return OffsetSystem(self, measurement)

    def estimate(self, d) -> LoadEstimate:
        """The estimated offsets [N] (calibrated offset plus drift), labelled ``offset<i>`` (tendon ``i`` = 1..n_a)."""
        return LoadEstimate(self.base_offset + np.asarray(d, dtype=float), list(self.status), list(self.labels))

    def weak_projector(self) -> np.ndarray:
        """No weak directions (every offset is detectable, checked at construction): the
        SDRE's ``alpha`` shift applies to all of them (without it, on the plant recording of
        docs/friction.md, the offset hardly moved in 10 s even with ``offset_drift = 1``)."""
        return np.zeros((self.n_w, self.n_w))

    def sdc(self, x, u_a=None, u_e=None, *, checked: bool = True, measurement=None) -> SDC:
        """SDC form of ``x = [q, qdot, d]`` (module docstring); ``u`` stays ``[u_a; u_e]``,
        ``u_a`` corrected with the calibrated offset. ``checked``, ``measurement``: as
        :meth:`LoadAugmentation.sdc <tendoscope.estimation.load.LoadAugmentation.sdc>`."""
        n2 = 2 * self.n
        if checked:
            x = check_vector("x", x, self.nx, "augmented state [q, qdot, offset drifts [N]]")
            ua = np.zeros(self.n_a) if u_a is None else self.model.check_u_a(u_a)
            ue = self.model.check_u_e(u_e)
            s = sdc_form(self.model, x[:n2], ua, ue)
        else:
            ua, ue = u_a, u_e
            s = sdc_unchecked(self.model, x[:n2], ua, ue)
        N = self.nx
        A = np.zeros((N, N))
        A[:n2, :n2] = s.A
        A[:n2, n2:] = self.input_columns(s.B[:, :self.n_a])
        Cx, z = (s.C, s.z) if measurement is None else measurement.sdc(x[:n2])
        B = np.zeros((N, s.B.shape[1]))
        B[:n2] = s.B
        C = np.zeros((Cx.shape[0], N))
        C[:, :n2] = Cx
        return SDC(A, B, C, z, np.concatenate([ua, ue]))

    def output_map(self, x=None) -> np.ndarray:
        """Static offset-to-output map ``O_d = -C A^-1 G_d`` (n_y, n_a) [m/N] at ``x = [q, qdot]``."""
        n2 = 2 * self.n
        x = np.zeros(n2) if x is None else np.asarray(x, dtype=float)[:n2]
        s = self.sdc(np.concatenate([x, np.zeros(self.n_w)]))
        return -s.C[:, :n2] @ np.linalg.solve(s.A[:n2, :n2], s.A[:n2, n2:])

    def check_detectable(self, x_ref, alpha: float = 0.0):
        """The PBH test of the augmented pair at ``x_ref`` (and of the ``alpha``-shifted one);
        an :class:`InputError` when either is not detectable. Returns the shifted result."""
        from tendoscope.estimation.pbh import pbh_test

        s = self.sdc(np.concatenate([np.asarray(x_ref, dtype=float)[:2 * self.n], np.zeros(self.n_w)]))
        res = None
        for a in sorted({0.0, float(alpha)}):
            res = pbh_test(s.A, s.C, alpha=a, rtol=OFFSET_PBH_RTOL)
            if not res.detectable:
                bad = ", ".join(f"{z.real:.3g}{z.imag:+.3g}j" for z in res.unobservable[:3])
                raise InputError("offset_drift", self.offset_drift,
                                 f"a robot whose load-cell offsets are detectable from its readings "
                                 f"(PBH at the reference state, alpha = {a:g}/s: undetectable modes at {bad})")
        return res


class OffsetSystem:
    """The GVS model with the offset drifts ``d`` [N] as a Kalman-filter system
    (:mod:`tendoscope.estimation.filtering`), state ``x = [q, qdot, d]``: ``f = [f_model(q,
    qdot, u_a + d / g); 0]`` and the readings of ``[q, qdot]`` (module docstring). Built by
    :meth:`OffsetAugmentation.filter_system`; ``offset`` is the augmentation, ``load`` is
    ``None`` (no unknown loads)."""

    load = None

    def __init__(self, offset: OffsetAugmentation, measurement=None):
        model = offset.model
        self.offset, self.model = offset, model
        self.n = model.n
        self.nx = offset.nx
        self._msys = model.system_with(measurement)
        self.measurement = self._msys.measurement
        self.ny = self.measurement.ny
        self._sys = model.system

    def _ue(self, u_e):
        return self.model.system.default_u_e if u_e is None else np.asarray(u_e, dtype=float)

    def _u(self, x, u_a):
        return self.offset.true_u_a(np.asarray(u_a, dtype=float), x[2 * self.n:])

    def f(self, x, u_a, u_e=None) -> np.ndarray:
        out = np.zeros(self.nx)
        out[:2 * self.n] = self._sys._rhs(x[:2 * self.n], self._u(x, u_a), self._ue(u_e))
        return out

    def f_many(self, X, u_a, u_e=None) -> np.ndarray:
        """:meth:`f` at every row of ``X`` (P, nx) (the UKF's sigma points). Each row has its
        own true force ``u_a + d_p / g``; the accelerations are affine in ``u_a`` at a fixed
        state (``M^-1 (Ba(q) u_a + ...)``), so they come from ``n_a + 1`` batched model calls
        (at ``u_a`` and at ``u_a + e_j``) combined exactly."""
        n, n2 = self.n, 2 * self.n
        ue = self._ue(u_e)
        ua = np.asarray(u_a, dtype=float)
        P = X.shape[0]
        Q, QD = np.ascontiguousarray(X[:, :n]), np.ascontiguousarray(X[:, n:n2])
        UE = np.ascontiguousarray(np.broadcast_to(ue, (P, ue.size)))
        base = self._sys._accel_many(Q, QD, ua, UE)
        dU = offset_force(X[:, n2:], self.offset.gain)   # (P, n_a): the rows' force corrections [N]
        acc = base.copy()
        for j in range(self.offset.n_a):
            e = ua.copy()
            e[j] += 1.0
            acc += dU[:, j:j + 1] * (self._sys._accel_many(Q, QD, e, UE) - base)
        out = np.zeros((P, self.nx))
        out[:, :n] = X[:, n:n2]
        out[:, n:n2] = acc
        return out

    def _lin(self, x, ua, ue):
        """``(J, s, Minv, qdd)``: the model's linearisation at the true force plus the offset
        columns, and the accelerations at that force."""
        n2 = 2 * self.n
        Jm, s, Minv, qdd = self._sys._linearise(x[:n2], ua, ue)
        J = np.zeros((self.nx, self.nx))
        J[:n2, :n2] = Jm
        J[self.n:n2, n2:] = self.offset.input_columns(Minv @ s.Ba)
        return J, s, Minv, qdd

    def jacobian(self, x, u_a, u_e=None) -> np.ndarray:
        """``df/dx``: the model's linearisation (``System.jacobian``) at the true force and the
        offset columns ``M^-1 Ba / g``."""
        return self._lin(x, self._u(x, u_a), self._ue(u_e))[0]

    linear_part = jacobian

    def linearise(self, x, u_a, u_e, u_a1, u_e1):
        """``(J, f0, df)`` of one prediction from one model evaluation (as
        :meth:`GVSSystem.linearise <tendoscope.estimation.filtering.GVSSystem.linearise>`)."""
        n, n2 = self.n, 2 * self.n
        ua, ue = self._u(x, u_a), self._ue(u_e)
        ua1, ue1 = self._u(x, u_a1), self._ue(u_e1)
        J, s, Minv, qdd = self._lin(x, ua, ue)
        f0 = np.zeros(self.nx)
        f0[:n] = x[n:n2]
        f0[n:n2] = qdd
        df = np.zeros(self.nx)
        df[n:n2] = Minv @ (s.Ba @ (ua1 - ua) + s.Be @ (ue1 - ue))
        return J, f0, df

    def h(self, x) -> np.ndarray:
        return self.measurement.h(x[:2 * self.n])

    def h_many(self, X) -> np.ndarray:
        return self._msys._output_many(X[:, :2 * self.n])

    def H(self, x) -> np.ndarray:
        out = np.zeros((self.ny, self.nx))
        out[:, :2 * self.n] = self.measurement.H(x[:2 * self.n])
        return out
