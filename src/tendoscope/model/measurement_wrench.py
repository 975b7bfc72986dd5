"""A base force/torque sensor: the clamp's reaction wrench from the state (``model.measurement_wrench``).

:class:`BaseWrench` predicts the six readings ``[F; M]`` of a force/torque sensor under the
base plate: force [N] and moment [N m] **about the base origin** (the spatial frame's origin,
the centre of the clamped cross-section at ``X = 0``), **axes of the base (spatial) frame**.
Sign (``sign = +1``, default): the wrench the rod exerts **on** the base; ``sign = -1``: the
wrench the mount exerts on the rod (what some sensors report, e.g. the CRL bench's).

The prediction is the rod's exact momentum balance over the discretised body (the node
quadrature of the model), not the constitutive wrench at ``X = 0`` (which a reduced strain
basis does not keep in balance)::

    F =  sum_k m_k (u_g g - a_k)             + sum_j F_j             + phi sum_i T_i e
    M =  sum_k r_k x m_k (u_g g - a_k)
       - sum_k R_k (I_k w'_k + w_k x I_k w_k) + sum_j (r_j x F_j + M_j) + phi sum_i T_i p_i x e

with ``m_k`` and ``I_k`` (the cross-section's rotary inertia, local axes) the node's mass
[kg] and rotary inertia [kg m^2] (quadrature weight times ``rho A``, ``rho diag(2I, I, I)``,
plus the spacer disks' mass and inertia at their nodes: the model's lumped inertia, the one
the forward dynamics take, :meth:`BaseWrench.node_inertia`), ``a_k = R_k (v'_k + w_k x v_k)`` the spatial
acceleration of the centre line, ``[w; v] = J qdot`` and ``[w'; v'] = J qdd + Jdot qdot``
the body twist and its rate, ``qdd`` the model's forward dynamics at the state and the
current input (:meth:`BaseWrench.set_input`; ``inertia = False``: the quasi-static
balance, ``qdd = qdot = 0`` in the inertial terms), ``F_j``, ``M_j`` the known point loads
(scaled by ``u_e``) at ``r_j``.

Tendons: the tension of a tendon is internal to the system rod + tendons + actuators when
the actuators are carried by the sensed base (``feedthrough = 0``, default): it does not
reach the sensor. When the actuators sit on the frame beyond the sensor and the tendons
leave the base plate straight along ``e = exit_direction`` (default ``-x``, back through
the plate), the sensor also carries each tendon's pull ``T_i e`` at its base hole ``p_i``
(``feedthrough = 1``). A bench in between (pulleys or guides on the sensed part) has a
fraction ``0 < phi < 1``, identified from the axial force against the tension (the rod's
static axial reaction is its weight whatever its shape, so the fraction is the only
tension-dependent term there). A bench whose tendons reach the sensor unequally takes a
calibration matrix ``G`` (6, n_a) instead: ``[F; M] += G T``.

The sensor's offset is a constant ``bias`` (6,) added to the prediction, estimated at rest by
:func:`estimate_bias` (mean of the first readings minus the prediction at the initial
state). The Jacobian ``H = dh/dx`` is exact for the discrete model, in compiled code
(:mod:`tendoscope.model._inertial_wrench_kernels`; :meth:`BaseWrench.H`): with the inertial
terms it includes the accelerations' dependence on the state through the forward dynamics,
``dqdd/dx``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tendoscope.errors import InputError
from tendoscope.model._inertial_wrench_kernels import inertial_wrench_terms
from tendoscope.model.measurement import MeasurementBase

if TYPE_CHECKING:
    from tendoscope.model.gvs import GVSModel

WRENCH_COLUMNS = ("Fb_x", "Fb_y", "Fb_z", "Mb_x", "Mb_y", "Mb_z")
"""Recording columns of a base wrench (:mod:`tendoscope.experiment.recording`)."""

_FORCE_FIRST = np.array([3, 4, 5, 0, 1, 2])
"""Rows of a ``[moment; force]`` wrench (the kernels' order) in the reading's ``[F; M]``."""


def _cross(a, b):
    """Row-wise ``a x b`` for (N, 3) arrays (np.cross's axis handling costs more than the
    arithmetic at these sizes)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


class BaseWrench(MeasurementBase):
    """The base force/torque sensor of ``model`` (module docstring for frames, signs and the
    balance). ``std``: noise (6,) or a pair ``(force [N], moment [N m])``; ``sign`` +1 (the
    rod on the base) or -1 (the mount on the rod); ``feedthrough`` the fraction ``phi`` in
    [0, 1] of each tendon's pull that reaches the sensor, along ``exit_direction`` (3,)
    (unit vector, base frame), or a bench calibration: the wrench (6, n_a) [N/N, N m/N] on
    the base per unit tension of each tendon (rod-on-base sign); ``inertia``: include the inertial terms; ``bias`` (6,) [N, N m]
    the sensor offset added to every prediction."""

    def __init__(self, model: GVSModel, std=(0.05, 0.005), *, sign: int = 1, feedthrough: float = 0.0,
                 exit_direction=(-1.0, 0.0, 0.0), inertia: bool = True, bias=None):
        s = np.asarray(std, dtype=float).reshape(-1)
        if s.size == 2:
            s = np.repeat(s, 3)
        super().__init__(model, WRENCH_COLUMNS, ("N",) * 3 + ("N m",) * 3, s)
        if sign not in (1, -1):
            raise InputError("base_wrench.sign", sign, "+1 (rod on base) or -1 (mount on rod)")
        G = np.asarray(feedthrough, dtype=float)
        if G.ndim == 0:
            if not (np.isfinite(G) and 0.0 <= G <= 1.0):
                raise InputError("base_wrench.feedthrough", feedthrough, "a fraction in [0, 1] or a (6, n_a) matrix")
        elif G.shape != (6, model.n_a) or not np.all(np.isfinite(G)):
            raise InputError("base_wrench.feedthrough", G.shape,
                             f"a fraction in [0, 1] or a finite (6, {model.n_a}) matrix [N/N, N m/N]")
        e = np.asarray(exit_direction, dtype=float).reshape(-1)
        if e.shape != (3,) or not np.all(np.isfinite(e)) or abs(np.linalg.norm(e) - 1) > 1e-6:
            raise InputError("base_wrench.exit_direction", exit_direction, "a unit vector (3,) in the base frame")
        self.sign = int(sign)
        self.exit_direction = e
        self.feedthrough = G.copy() if G.ndim else float(G)
        self.inertia = bool(inertia)
        self.bias = np.zeros(6) if bias is None else self._check_bias(bias)
        self._ua = np.zeros(model.n_a)
        self._ue = model.check_u_e(None).copy()
        self.mass, self.rot_inertia = self.node_inertia(model)
        if G.ndim:            # a bench calibration: the wrench per unit tension
            self._G = G.copy()
        else:                 # geometry: phi T e at each base hole p
            holes = self._base_holes(model) if G > 0 else np.zeros((model.n_a, 3))
            self._G = float(G) * np.vstack([np.repeat(e[:, None], model.n_a, axis=1),
                                            np.cross(holes, e[None, :]).T])

    # ------------------------------------------------------------------ set-up

    @staticmethod
    def node_inertia(model: GVSModel) -> tuple[np.ndarray, np.ndarray]:
        """``(m (N,) [kg], I (N, 3) [kg m^2])``: mass and rotary inertia (local axes, diagonal)
        lumped at the model's nodes: the rod's quadrature ``W rho A``, ``W rho (2I, I, I)``
        plus the spacer disks' ``m``, ``(J_ax, J_d, J_d)`` at their nodes -- the same lumped
        inertia the model's mass matrix and gravity take (``GVSModel._Wm``, ``_Msm``), so the
        balance and the forward dynamics share one source. Node 0 is the clamped base: a disk
        there is the base plate, part of the mount (its weight is in the sensor's offset)."""
        m = model._Wm * model._Msm[:, 3]
        Irot = model._Wm[:, None] * model._Msm[:, :3]
        m[0], Irot[0] = 0.0, 0.0
        return m, Irot

    @staticmethod
    def _base_holes(model):
        from tendoscope.model.tendon_kinds import kind_of

        out = np.zeros((model.n_a, 3))
        rod = model.robot.rod
        for i, t in enumerate(model.robot.tendons):
            g = kind_of(t).guides(t, np.asarray(model.X), rod)
            if g.base is None:
                raise InputError(f"tendon[{i}]", "no base-plate hole",
                                 "a tendon leaving through the base plate (for base_wrench.feedthrough > 0)")
            out[i, 1:] = g.base
        return out

    def _check_bias(self, b):
        b = np.asarray(b, dtype=float).reshape(-1)
        if b.shape != (6,) or not np.all(np.isfinite(b)):
            raise InputError("base_wrench.bias", b.tolist(), "6 finite offsets [N, N, N, N m, N m, N m]")
        return b

    def set_input(self, u_a, u_e=None):
        """The input the next predictions use: actuator forces ``u_a`` (n_a,) [N] (tension
        ``-u_a``: the feed-through and the forward dynamics) and load scales ``u_e``."""
        self._ua = np.ascontiguousarray(self.model.check_u_a(u_a), dtype=float).copy()
        self._ue = self.model.check_u_e(u_e).copy() if u_e is not None else self.model.check_u_e(None).copy()

    # ------------------------------------------------------------------ prediction

    def wrench(self, x, u_a=None, u_e=None, qdd=None) -> np.ndarray:
        """``[F; M]`` (6,) [N, N m] the rod exerts on the base (``sign`` and ``bias`` not
        applied) at ``x`` under ``u_a``/``u_e`` (default the :meth:`set_input` ones);
        ``qdd`` overrides the forward dynamics."""
        m = self.model
        n = m.n
        ua = self._ua if u_a is None else np.ascontiguousarray(u_a, dtype=float)
        ue = self._ue if u_e is None else m.check_u_e(u_e)
        q = np.ascontiguousarray(x[:n], dtype=float)
        qd = np.ascontiguousarray(x[n:], dtype=float) if self.inertia else np.zeros(n)
        if self.inertia and qdd is None:
            qdd = m.system._accel(q, qd, ua, ue)
        m._kin(q, qd, want_J=True, want_Jd=self.inertia)
        R, r, J = m._R, m._r, m._J
        mass, Irot = self.mass, self.rot_inertia
        f = np.zeros((len(mass), 3))          # spatial force per node [N]
        Mo = np.zeros(3)
        if m.loads.has_gravity:
            f += (ue[0] * mass)[:, None] * m.grav[None, :]
        if self.inertia:
            eta = J @ qd                       # (N, 6) body twist [w; v]
            etad = J @ qdd + m._Jd @ qd        # (N, 6) its rate
            w, v = eta[:, :3], eta[:, 3:]
            acc = np.matmul(R, (etad[:, 3:] + _cross(w, v))[:, :, None])[:, :, 0]
            f -= mass[:, None] * acc
            hdot = Irot * etad[:, :3] + _cross(w, Irot * w)
            Mo -= np.matmul(R, hdot[:, :, None]).sum(axis=0)[:, 0]
        F = f.sum(axis=0)
        Mo += _cross(r, f).sum(axis=0)
        c = 1 if m.loads.has_gravity else 0
        for j, p in enumerate(m.loads.points):
            k = m.pl_idx[j]
            s = ue[c + j]
            fo, mo = np.asarray(p.force, float) * s, np.asarray(p.moment, float) * s
            if p.frame == "local":
                fo, mo = R[k] @ fo, R[k] @ mo
            F += fo
            Mo += np.cross(r[k], fo) + mo
        return np.concatenate([F, Mo]) + self._G @ (-ua)

    def h(self, x):
        """The reading ``sign W(x) + bias`` (6,) [N, N m], sensor frame (:meth:`wrench`)."""
        return self.sign * self.wrench(x) + self.bias

    has_load_terms = True

    def load_terms(self, x, load_model, first, scales):
        """The estimated point loads' share of the reading (see
        :meth:`~tendoscope.model.measurement.MeasurementBase.load_terms`): each load ``j``
        (force ``f_j``, moment ``m_j`` per unit scale, at node ``k_j`` of ``load_model``, the
        same basis as this model) adds ``s_j [f_j; r_j x f_j + m_j]`` (in the
        spatial frame) to the balance, exactly as a known load; ``d/dq`` of the moment
        is ``-[F_j]x dr_j/dq``. With the
        inertial terms, the loads' effect on the forward dynamics is not included (the
        quasi-static balance is the default)."""
        m = load_model
        n = m.n
        pts = m.loads.points[first:]
        s = np.asarray(scales, dtype=float).reshape(-1)
        if len(pts) != len(s):
            raise InputError("base_wrench.load_scales", s.shape, f"{len(pts)} scales, one per load point")
        m._kin(np.ascontiguousarray(x[:n], dtype=float), want_J=True)
        R, r, J = m._R, m._r, m._J
        dh = np.zeros(6)
        Hq = np.zeros((6, n))
        Hw = np.zeros((6, len(s)))
        for j, p in enumerate(pts):
            k = m.pl_idx[first + j]
            f, mo = np.asarray(p.force, float), np.asarray(p.moment, float)
            dr = R[k] @ J[k, 3:]                     # (3, n) spatial dr/dq of the point
            if p.frame != "spatial":
                raise InputError("load frame", p.frame, "spatial-frame estimated loads (as LoadAugmentation's)")
            fs, ms = f, mo
            Hq[3:, :] -= s[j] * np.cross(fs[:, None], dr, axis=0)
            col = np.concatenate([fs, np.cross(r[k], fs) + ms])
            Hw[:, j] = col
            dh += s[j] * col
        return self.sign * dh, self.sign * Hq, self.sign * Hw

    def H(self, x):
        """Exact ``dh/dx`` (6, 2n) in compiled code
        (:mod:`tendoscope.model._inertial_wrench_kernels`): the balance's partial derivatives
        at fixed ``qdd`` plus ``dW/dqdd dqdd/dx``, with the forward dynamics' exact derivative
        ``dqdd/dx = -M^-1 [d rho/dq, d rho/dqdot]`` of the residual ``rho = M qdd + C qdot +
        D(q) qdot + K(q) q - Ba(q) u_a - Be(q) u_e``: ``d(K q)/dq``, ``(dD/dq) qdot`` (the
        incompressible law), the continuous tendons' compiled ``d(Ba u_a)/dq``, and one
        backward pass (:func:`~tendoscope.model._wrench_kernels.wrench_stiffness`) over the
        node wrenches (loads, inertia, disk tendons). Quasi-static (``inertia = False``):
        ``qdot = qdd = 0`` and only the loads' part. ``x`` is not checked here: the filters
        call it on their own predictions, whose failure is their status (diverged), not an
        input error; :meth:`System.output_jacobian` checks a caller's state."""
        x = np.asarray(x, dtype=float)
        if x.shape != (2 * self.model.n,):
            raise ValueError(f"BaseWrench.H: x has shape {x.shape}, expected ({2 * self.model.n},)")
        m = self.model
        n = m.n
        q = np.ascontiguousarray(x[:n], dtype=float)
        ua, ue = self._ua, self._ue
        if self.inertia:   # the forward dynamics' residual derivatives, shared with System.jacobian
            qd = np.ascontiguousarray(x[n:], dtype=float)
            qdd = m.system._accel(q, qd, ua, ue)
            rq, rv, work = m.system._residual_jacobian(q, qd, qdd, ua, ue)
            Hx, Wa, M = work[7], work[8], work[9]
            dqdd = np.linalg.solve(M, np.concatenate([rq, rv], axis=1))
            return self.sign * (Hx - Wa @ dqdd)[_FORCE_FIRST]
        work = m.system._inertial_arrays()
        z = np.zeros(n)
        g = m._grid
        inertial_wrench_terms(False, q, z, z, ue, m.loads.has_gravity, g.H, g.Phi1, g.Phi2, g.xs1,
                              g.xs2, *work[:5], m._Wm, m._Msm, m.grav, m.pl_idx, m.pl_wrench,
                              m.pl_spatial, *work[5:])
        return self.sign * work[7][_FORCE_FIRST]


def estimate_bias(measurement: BaseWrench, readings, x0, u_a0=None, u_e=None, n: int = 20) -> np.ndarray:
    """The sensor offset (6,) [N, N m]: the mean of the first ``n`` rows of ``readings``
    (K, 6) (the robot at rest, near ``x0``) minus the prediction at ``x0`` under ``u_a0``
    (the first actuator sample; default zero), sign applied. Sets
    ``measurement.bias`` and returns it."""
    W = np.asarray(readings, dtype=float)
    if W.ndim != 2 or W.shape[1] != 6:
        raise InputError("base_wrench readings", W.shape, "(K, 6) rows [Fb_x .. Mb_z]")
    if not isinstance(n, int) or n < 1:
        raise InputError("bias_samples", n, "a count >= 1")
    rows = W[:n]
    rows = rows[np.all(np.isfinite(rows), axis=1)]
    if not len(rows):
        raise InputError("base_wrench readings", "no finite row", f"finite readings in the first {n} samples")
    ua = np.zeros(measurement.model.n_a) if u_a0 is None else u_a0
    pred = measurement.sign * measurement.wrench(np.asarray(x0, dtype=float), ua, u_e,
                                                 qdd=np.zeros(measurement.model.n))
    measurement.bias = rows.mean(axis=0) - pred
    return measurement.bias.copy()
