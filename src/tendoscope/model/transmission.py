"""Tendon transmissions: how tendon forces enter the rod and how tendon lengths follow it.

Every tendon kind answers the same three questions about its tendons (the *columns*, indices
into ``robot.tendons``) at a configuration ``q``:

``evaluate(q, pose) -> (Ba, y_a)``
    the moment (actuation) matrix ``Ba`` (n, k) [m or m*rad per unit q] -- generalised force
    ``Ba u_a`` for actuator forces ``u_a`` [N] (negative = pulling) -- and the tendon length
    change ``y_a`` (k,) [m] (deformed minus rest, negative when reeled in);
``force_jacobian(q, u, pose_at) -> (n, n)``
    ``d(Ba(q) u)/dq`` for the forces ``u`` (k,) [N] of these tendons (a part that has
    ``add_node_wrenches(u, pose, F, dF)`` -- its body wrenches at the nodes and their exact
    ``d/dq`` -- gets the exact derivative from the model instead, in one backward pass,
    :mod:`tendoscope.model._wrench_kernels`);
``length_jacobian(q, pose) -> (k, n)``
    the exact ``d y_a / dq`` of these tendons (the measurement Jacobian: ``Ba^T`` when the
    tension is uniform along the tendon, not with capstan friction);
``uses_pose``
    whether ``evaluate`` needs the node poses (``pose = (R, r, J)`` from the model's
    kinematics at ``q``: rotations (N,3,3), positions (N,3) [m], body Jacobians (N,6,n)).

:class:`ContinuousTendons` (tendons glued along the rod, paper eqs. 11-13: ``Ba`` from the
local strain only) and :class:`DiskTendons` (chords between guide disks with capstan friction,
Section V.A, :mod:`tendoscope.model.disks`: ``Ba`` from the node poses) implement it;
:class:`TendonTransmission` joins them into the ``n_a`` columns of a robot, in tendon order.
This plays the part of soromox's ``Transmission`` (coordinates / moment matrix / force
Jacobian). The model (:class:`~tendoscope.model.gvs.GVSModel`) builds one from its grid and
fuses the continuous part into its compiled dynamics kernels.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from tendoscope.model import _kernels as kern

#: Central-difference step on ``q`` of :meth:`DiskTendons.force_jacobian` (the independent check
#: of the exact derivative the model takes from :meth:`DiskTendons.add_node_wrenches`). 1e-7
#: balances truncation (h^2 ~ 1e-14) and round-off (eps / h ~ 1e-9) for the O(1) generalised
#: coordinates of the paper's models.
DISK_FD_STEP = 1e-7

Pose = tuple  # (R (N,3,3), r (N,3), J (N,6,n)) of the model's nodes


@runtime_checkable
class Transmission(Protocol):
    """What a tendon kind provides (see the module docstring for units and frames)."""

    columns: tuple[int, ...]
    uses_pose: bool

    def evaluate(self, q: np.ndarray, pose: Pose | None) -> tuple[np.ndarray, np.ndarray]:
        ...

    def force_jacobian(self, q: np.ndarray, u: np.ndarray,
                       pose_at: Callable[[np.ndarray], Pose]) -> np.ndarray:
        ...

    def length_jacobian(self, q: np.ndarray, pose: Pose | None) -> np.ndarray:
        ...


class ContinuousTendons:
    """Continuous tendons at the model nodes (compiled kernels of :mod:`tendoscope.model._kernels`).

    ``W_t`` (N, k) tendon quadrature weights [m]; ``td``/``tdd`` (N, k, 3) hole offset ``d`` [m]
    and ``dd/dX`` [-] in the local frame; ``Phi`` (N, 6, n) basis at the nodes; ``xi_star``
    (N, 6) reference strain. The rest path lengths ``l0`` [m] are computed here.
    """

    uses_pose = False

    def __init__(self, columns: Sequence[int], W_t, td, tdd, Phi, xi_star):
        self.columns = tuple(int(c) for c in columns)
        self.W_t, self.td, self.tdd = W_t, td, tdd
        self.Phi, self.xi_star = Phi, xi_star
        n = Phi.shape[2]
        k = len(self.columns)
        self.l0 = np.zeros(k)
        Ba0, ya0 = np.zeros((n, k)), np.zeros(k)
        kern.tendon_terms(np.zeros(n), W_t, Phi, xi_star, td, tdd, self.l0, Ba0, ya0)
        self.l0 = ya0.copy()  # rest path lengths [m]

    def evaluate(self, q, pose=None):
        n, k = self.Phi.shape[2], len(self.columns)
        Ba, ya = np.zeros((n, k)), np.zeros(k)
        kern.tendon_terms(q, self.W_t, self.Phi, self.xi_star, self.td, self.tdd, self.l0, Ba, ya)
        return Ba, ya

    def length_jacobian(self, q, pose=None):
        """``d y_a/dq = Ba^T`` (k, n): the tension of a glued tendon is uniform, so its
        virtual work is ``-T dl`` (paper eq. 12)."""
        return self.evaluate(q)[0].T

    def force_jacobian(self, q, u, pose_at=None):
        """Exact ``d(Ba u)/dq`` (compiled)."""
        n = self.Phi.shape[2]
        out = np.zeros((n, n))
        kern.tendon_force_jacobian(np.ascontiguousarray(q, dtype=float),
                                   np.ascontiguousarray(u, dtype=float), self.W_t, self.Phi,
                                   self.xi_star, self.td, self.tdd, out)
        return out


class DiskTendons:
    """Disk-guided tendons, one :class:`~tendoscope.model.disks.DiskRouting` per column."""

    uses_pose = True

    def __init__(self, columns: Sequence[int], routings: Sequence):
        self.columns = tuple(int(c) for c in columns)
        self.routings = tuple(routings)

    def evaluate(self, q, pose):
        R, r, J = pose
        n, k = J.shape[2], len(self.columns)
        Ba, ya = np.zeros((n, k)), np.zeros(k)
        for j, dm in enumerate(self.routings):
            Ba[:, j], ya[j] = dm.evaluate(R, r, J)
        return Ba, ya

    def length_jacobian(self, q, pose):
        """Exact ``d y_a/dq`` (k, n): the gradient of the chord lengths, i.e. ``Ba^T`` of the
        same routing without friction (:meth:`DiskRouting.length_gradient
        <tendoscope.model.disks.DiskRouting.length_gradient>`)."""
        R, r, J = pose
        return np.array([dm.length_gradient(R, r, J) for dm in self.routings]).reshape(-1, J.shape[2])

    def add_node_wrenches(self, u, pose, F, dF):
        """Add the body wrenches of these tendons at actuator forces ``u`` (k,) [N] to ``F``
        (N, 6) and their exact ``d/dq`` to ``dF`` (N, 6, n), at the node ``pose`` (the model
        turns them into the exact ``d(Ba u)/dq`` in one backward pass,
        :func:`tendoscope.model._wrench_kernels.wrench_stiffness`)."""
        R, r, J = pose
        for dm, uk in zip(self.routings, np.asarray(u, dtype=float), strict=True):
            if uk != 0.0:
                dm.add_wrenches(R, r, J, uk, F, dF)

    def force_jacobian(self, q, u, pose_at):
        """Central-difference ``d(Ba u)/dq`` (step :data:`DISK_FD_STEP`); ``pose_at(q)`` gives
        the node poses at ``q``. The model does not use it (it takes the exact derivative of
        :meth:`add_node_wrenches`); it is the independent check of that path in the tests."""
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        n = q.shape[0]
        out = np.zeros((n, n))
        if not np.any(u):
            return out
        h = DISK_FD_STEP
        for i in range(n):
            e = np.zeros(n)
            e[i] = h
            Bp, _ = self.evaluate(q + e, pose_at(q + e))
            Bm, _ = self.evaluate(q - e, pose_at(q - e))
            out[:, i] = (Bp - Bm) @ u / (2 * h)
        return out

    def with_friction(self, mu: Sequence[float], tendons: Sequence) -> DiskTendons:
        """A copy with capstan friction ``mu[j]`` [-] for column ``j`` (same geometry)."""
        out = []
        for dm, m, t in zip(self.routings, mu, tendons, strict=True):
            c = copy.copy(dm)
            c.mu = float(m)
            c.tendon = t
            out.append(c)
        return DiskTendons(self.columns, out)


class TendonTransmission:
    """All ``n_a`` tendons of a robot: parts (each a :class:`Transmission`) scattered into the
    columns of ``Ba`` (n, n_a) and the entries of ``y_a`` (n_a,), in ``robot.tendons`` order.

    ``continuous`` is the :class:`ContinuousTendons` part (possibly with no columns), which the
    model fuses into its compiled kernels; ``pose_parts`` are the parts that need node poses.
    """

    def __init__(self, n: int, n_a: int, continuous: ContinuousTendons, others: Sequence = ()):
        self.n, self.n_a = n, n_a
        self.continuous = continuous
        self.parts = (continuous, *others)
        self.pose_parts = tuple(p for p in self.parts if p.uses_pose and p.columns)
        self.uses_pose = bool(self.pose_parts)
        cols = sorted(c for p in self.parts for c in p.columns)
        if cols != list(range(n_a)):
            raise ValueError(f"transmission columns {cols} do not cover the {n_a} tendons once")
        #: parts whose ``d(Ba u)/dq`` the model computes from their node wrenches
        #: (an ``add_node_wrenches(u, pose, F, dF)`` method, e.g. :class:`DiskTendons`)
        self.wrench_parts = tuple(p for p in self.pose_parts if hasattr(p, "add_node_wrenches"))
        # continuous-only robots with columns in order need no scatter (the fast path)
        self._identity = not self.uses_pose and continuous.columns == tuple(range(n_a))
        self._disk_static = None

    def disk_batch(self):
        """The arrays of the compiled batch kernels for robots whose pose parts are all
        :class:`DiskTendons` (:mod:`tendoscope.model._batch_kernels`), ``None`` otherwise (or
        when there is no pose part): ``(cc, idx, d, d0, start, cols, rest, mu, s)`` with the
        continuous columns ``cc`` (int64), every disk routing's node indices ``idx`` and hole
        offsets ``d`` (rows ``start[t]:start[t+1]`` for routing ``t``, column ``cols[t]``),
        base offsets ``d0`` (k, 3), rest lengths ``rest`` (k,) [m], friction ``mu`` (k,) [-] and
        the current friction states ``s`` (rows ``start[t]-t:start[t+1]-t-1``, read at each
        call: :class:`~tendoscope.model.friction.FrictionStates` replaces them; with one
        routing its own array, read only)."""
        if self._disk_static is False:
            return None
        if self._disk_static is None:
            if not self.pose_parts or any(type(p) is not DiskTendons for p in self.pose_parts):
                self._disk_static = False
                return None
            routings = [(c, dm) for p in self.pose_parts for c, dm in zip(p.columns, p.routings, strict=True)]
            self._disk_routings = tuple(dm for _, dm in routings)
            nd = [dm.nd for _, dm in routings]
            self._disk_static = (
                np.array(self.continuous.columns, dtype=np.int64),
                np.concatenate([dm.idx for _, dm in routings]).astype(np.int64),
                np.ascontiguousarray(np.concatenate([dm.d for _, dm in routings]), dtype=float),
                np.ascontiguousarray([dm.d0 for _, dm in routings], dtype=float).reshape(-1, 3),
                np.concatenate([[0], np.cumsum(nd)]).astype(np.int64),
                np.array([c for c, _ in routings], dtype=np.int64),
                np.array([dm.rest_length for _, dm in routings], dtype=float),
                np.array([dm.mu for _, dm in routings], dtype=float))
        rs = self._disk_routings
        s = (np.asarray(rs[0].s, dtype=float).reshape(-1) if len(rs) == 1 else
             np.concatenate([np.asarray(dm.s, dtype=float).reshape(-1) for dm in rs]))
        return (*self._disk_static, s)

    def evaluate(self, q, pose=None):
        """``(Ba (n, n_a), y_a (n_a,))`` at ``q`` (``pose`` needed when :attr:`uses_pose`)."""
        if self._identity:
            return self.continuous.evaluate(q)
        Ba, ya = np.zeros((self.n, self.n_a)), np.zeros(self.n_a)
        for p in self.parts:
            if p.columns:
                Ba[:, list(p.columns)], ya[list(p.columns)] = p.evaluate(q, pose)
        return Ba, ya

    def complete(self, Bc, yc, pose):
        """Full ``(Ba, y_a)`` from the continuous columns ``Bc``, ``yc`` (already evaluated by a
        fused kernel) and the node ``pose`` at the same ``q`` for the other parts."""
        if self._identity:
            return Bc, yc
        Ba, ya = np.zeros((self.n, self.n_a)), np.zeros(self.n_a)
        cc = list(self.continuous.columns)
        Ba[:, cc], ya[cc] = Bc, yc
        for p in self.pose_parts:
            Ba[:, list(p.columns)], ya[list(p.columns)] = p.evaluate(None, pose)
        return Ba, ya

    def length_jacobian(self, q, pose=None):
        """Exact ``d y_a/dq`` (n_a, n) at ``q`` (``pose`` needed when :attr:`uses_pose`)."""
        out = np.zeros((self.n_a, self.n))
        for p in self.parts:
            if p.columns:
                out[list(p.columns)] = p.length_jacobian(q, pose)
        return out

    def force_jacobian(self, q, u_a, pose_at: Callable | None = None, skip_wrench_parts: bool = False):
        """``d(Ba(q) u_a)/dq`` (n, n) for actuator forces ``u_a`` (n_a,) [N]: the sum over parts
        (without the :attr:`wrench_parts` if ``skip_wrench_parts``: the model adds theirs
        from :meth:`add_node_wrenches`)."""
        u_a = np.asarray(u_a, dtype=float)
        out = np.zeros((self.n, self.n))
        for p in self.parts:
            if p.columns and not (skip_wrench_parts and p in self.wrench_parts):
                out += p.force_jacobian(q, u_a[list(p.columns)], pose_at)
        return out

    def add_node_wrenches(self, u_a, pose, F, dF):
        """Add the node wrenches of the :attr:`wrench_parts` at actuator forces ``u_a`` (n_a,)
        [N] and their ``d/dq`` to ``F`` (N, 6), ``dF`` (N, 6, n)."""
        u_a = np.asarray(u_a, dtype=float)
        for p in self.wrench_parts:
            p.add_node_wrenches(u_a[list(p.columns)], pose, F, dF)

    def with_friction(self, tendons, mu) -> TendonTransmission:
        """A copy whose parts with friction (a ``with_friction(mu, tendons)`` method, e.g.
        :class:`DiskTendons`) take the friction ``mu[k]`` [-] of the robot's ``tendons[k]``."""
        others = []
        for p in self.parts[1:]:
            if hasattr(p, "with_friction"):
                ts = [tendons[c] for c in p.columns]
                p = p.with_friction([mu[c] for c in p.columns], ts)
            others.append(p)
        return TendonTransmission(self.n, self.n_a, self.continuous, others)
