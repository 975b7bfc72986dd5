"""Disk friction that follows the sliding direction (issue 18): a Dahl-type state per disk.

The capstan law of :mod:`tendoscope.model.disks` (paper eq. 23) lowers the tension toward the
tip at every intermediate disk, ``T_i = T_{i-1} exp(-mu phi_i)``: friction opposing a tendon
that slides *toward the actuator* (reeling in, loading). A tendon that is let out slides the
other way, and the tension then rises toward the tip; a tendon at rest keeps whatever
friction the last sliding left. The ``"hysteretic"`` law of a
:class:`~tendoscope.model.robot.DiskTendon` models this with one state ``s_i`` in [-1, 1]
per intermediate disk ``i = 1 .. nd-1``::

    T_i = T_{i-1} exp(-mu s_i phi_i)          (s_i = 1: the capstan law of eq. 23)

Sliding
-------
``L_i`` is the tendon length between disk ``i`` and the anchor (the energy identity of
:mod:`tendoscope.model.disks`), and ``w_i = -dL_i/dt`` the speed at which the tendon slides
through disk ``i`` toward the actuator. The sliding displacement is ``d sigma_i = -dL_i``
[m]: positive while the tendon is pulled in through the disk, negative while it is let out.

The law (Dahl, exponent 1)
--------------------------
Dahl's model of dry friction (Dahl 1968; Olsson et al. 1998, "Friction models and friction
compensation") makes the friction force a function of the sliding *path*, not of time:
``dF/dsigma = sigma_0 (1 - F sgn(dsigma) / F_c)``. With the normalised state ``s = F / F_c``
and the pre-sliding length ``delta = F_c / sigma_0`` [m] (the sliding after which the
friction has built up to ``1 - 1/e`` of its full value)::

    ds_i = (|d sigma_i| / delta) (sgn(d sigma_i) - s_i)

so ``s_i`` moves toward +1 while the tendon slides in, toward -1 while it slides out, and
holds when it does not slide (``d sigma = 0``: no creep, the law is rate independent: the
time parametrisation of the path does not matter). Over a stretch of sliding of one sign,
``Delta sigma``, it integrates exactly to::

    s_new = sgn + (s_old - sgn) exp(-|Delta sigma| / delta)                  (:func:`dahl_update`)

which keeps ``s`` in [-1, 1] for any step. In time, ``ds_i/dt = (w_i - |w_i| s_i) / delta``
(:func:`dahl_rate`).

Energy
------
With states, the identity of :mod:`tendoscope.model.disks` still holds term by term
(``tests/test_friction.py`` checks it)::

    T (-dy_a/dt) - (Ba u_a)^T qdot = sum_i (T_{i-1} - T_i) w_i = sum_i P_i

``T_{i-1} - T_i = T_{i-1} g_i(s_i)`` with ``g_i(s) = 1 - exp(-mu phi_i s)``, which has the
sign of ``s``. Split ``w = (w - |w| s) + |w| s = delta ds/dt + |w| s``::

    P_i = T_{i-1} delta g_i(s_i) ds_i/dt  +  T_{i-1} g_i(s_i) s_i |w_i|
        =       dV_i/dt (at fixed T, phi)  +  D_i,     D_i >= 0 in both sliding directions

with the pre-sliding energy ``V_i = T_{i-1} delta G_i(s_i) >= 0``, ``G_i(s) = int_0^s g_i``:
a stretch of pre-sliding stores energy (``P_i`` can be briefly negative right after a
reversal, while ``s_i`` and ``w_i`` differ in sign), gross sliding (``s_i -> sgn w_i``)
dissipates, and around a closed loop of sliding at constant ``T`` the dissipation
``sum_i int D_i dt`` is non-negative. The capstan law (``s = 1`` always) has
``D_i = T_{i-1} g_i(1) w_i``, negative when the tendon slides out: it is only physical
while loading.

The numerics here are pure functions of arrays (no model): the tension profile, the
distal lengths from contact points, the exact state update and the rate. Binding them to a
model's disk routings (which states, getting and setting them) is :class:`FrictionStates`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tendoscope.errors import InputError, check_finite
from tendoscope.model._kernels import kinematics as _kinematics

FRICTION_LAWS = ("capstan", "hysteretic")
"""Friction laws of a :class:`~tendoscope.model.robot.DiskTendon`: ``"capstan"`` (eq. 23, the
default) and ``"hysteretic"`` (the Dahl state of this module)."""

INITIAL_STATE = 1.0
"""Friction state of every disk at the start of a path (statics sweep, simulation, plant)
unless given [-]. Our choice: +1, the capstan state (the friction of a tendon last pulled
in), so that a hysteretic tendon behaves as the capstan law until it is first let out."""


def check_friction(law, presliding) -> float:
    """``presliding`` [m] as a float if ``(law, presliding)`` is a valid friction option of a
    disk-guided tendon; :class:`InputError` otherwise."""
    if law not in FRICTION_LAWS:
        raise InputError("disk_tendon.friction", law, "one of " + ", ".join(map(repr, FRICTION_LAWS)))
    p = check_finite("disk_tendon.presliding", presliding, nonneg=True, unit="m")
    if law == "hysteretic" and not p > 0:
        raise InputError("disk_tendon.presliding", p, "a pre-sliding length > 0 [m] with friction = 'hysteretic'")
    if law == "capstan" and p != 0:
        raise InputError("disk_tendon.presliding", p, "0 with friction = 'capstan' (set friction = 'hysteretic')")
    return p


def tension_profile(T: float, phi, mu: float, s=None) -> np.ndarray:
    """Chord tensions ``(nd,)`` [N] for tension ``T`` [N] at the base hole, wrap angles
    ``phi`` (nd-1,) [rad] and friction states ``s`` (nd-1,) (default all 1: the capstan law):
    ``T_0 = T``, ``T_j = T exp(-mu sum_{m<=j} s_m phi_m)``. With ``s = 1`` the exponent is
    accumulated exactly as the capstan kernels do, so the numbers are identical."""
    phi = np.asarray(phi, dtype=float)
    sp = phi if s is None else np.asarray(s, dtype=float) * phi
    out = np.empty(len(phi) + 1)
    out[0] = 1.0
    out[1:] = np.exp(-float(mu) * np.cumsum(sp))
    return float(T) * out


def distal_lengths(contacts) -> np.ndarray:
    """Tendon lengths ``L_i`` [m] from each intermediate disk ``i = 1 .. nd-1`` to the anchor,
    from the contact points ``(nd+1, 3)`` [m] (row 0: the base hole)."""
    P = np.asarray(contacts, dtype=float)
    c = np.linalg.norm(np.diff(P, axis=0), axis=1)       # chords 0 .. nd-1
    return np.cumsum(c[::-1])[::-1][1:]                   # L_i = sum_{j >= i} c_j, i >= 1


def dahl_update(s, dsigma, delta) -> np.ndarray:
    """States after a sliding displacement ``dsigma`` [m] of one sign per disk (positive: in,
    toward the actuator) from ``s``, pre-sliding length ``delta`` [m] (scalar or per disk):
    ``sgn + (s - sgn) exp(-|dsigma| / delta)``, exact for monotone sliding; ``s`` unchanged
    where ``dsigma = 0``."""
    s = np.asarray(s, dtype=float)
    ds = np.asarray(dsigma, dtype=float)
    sgn = np.sign(ds)
    return np.where(ds == 0.0, s, sgn + (s - sgn) * np.exp(-np.abs(ds) / delta))


def dahl_rate(s, w, delta) -> np.ndarray:
    """``ds/dt = (w - |w| s) / delta`` [1/s] for sliding speeds ``w`` [m/s] (positive: in)."""
    s = np.asarray(s, dtype=float)
    w = np.asarray(w, dtype=float)
    return (w - np.abs(w) * s) / delta


def dissipation(T_prev, phi, mu, s, w) -> np.ndarray:
    """The dissipative part ``D_i = T_{i-1} g_i(s_i) s_i |w_i| >= 0`` [W] of the friction power
    at each intermediate disk (module docstring), ``g_i(s) = 1 - exp(-mu phi_i s)``."""
    g = 1.0 - np.exp(-float(mu) * np.asarray(phi) * np.asarray(s))
    return np.asarray(T_prev) * g * np.asarray(s) * np.abs(w)


class FrictionStates:
    """The friction states of a model's hysteretic disk-guided tendons, in one flat vector.

    ``model`` is a :class:`~tendoscope.model.gvs.GVSModel`; the states live on its disk
    routings (``DiskRouting.s``, read by the compiled ``Ba`` kernel), so every evaluation of
    the model (statics, dynamics, Jacobians) uses the states last :meth:`set`. Capstan
    tendons have no states here (their routings keep ``s = 1``).

    Attributes: ``routings`` (the hysteretic routings, in tendon order), ``columns`` (their
    tendon indices), ``slices`` (each one's part of the flat vector), ``delta`` (n,) the
    pre-sliding length [m] of each state, ``n`` the number of states.
    """

    def __init__(self, model):
        pairs = [(c, dm) for c, dm in _routings(model) if dm.tendon.friction == "hysteretic"]
        pairs.sort(key=lambda p: p[0])
        self.model = model
        self.columns = tuple(c for c, _ in pairs)
        self.routings = tuple(dm for _, dm in pairs)
        self.slices, k = [], 0
        for dm in self.routings:
            self.slices.append(slice(k, k + dm.nd - 1))
            k += dm.nd - 1
        self.n = k
        self.delta = np.concatenate([np.full(dm.nd - 1, dm.tendon.presliding) for dm in self.routings]
                                    ) if self.routings else np.zeros(0)

    def get(self) -> np.ndarray:
        """The current states (n,) [-]."""
        return np.concatenate([dm.s for dm in self.routings]) if self.routings else np.zeros(0)

    def set(self, s) -> None:
        """Set the states (n,) [-], each in [-1, 1] (a new array per routing: model copies made
        by ``with_robot`` share routing objects' arrays only until a state is set)."""
        s = np.asarray(s, dtype=float).reshape(-1)
        if s.shape != (self.n,) or not np.all(np.isfinite(s)) or np.any(np.abs(s) > 1 + 1e-12):
            raise InputError("friction_states", s.tolist()[:6], f"{self.n} finite states in [-1, 1]")
        for dm, sl in zip(self.routings, self.slices, strict=True):
            dm.s = np.clip(s[sl], -1.0, 1.0).copy()

    def reset(self, value: float = INITIAL_STATE) -> None:
        """All states to ``value`` (default :data:`INITIAL_STATE`)."""
        self.set(np.full(self.n, float(value)))

    def distal(self, q) -> np.ndarray:
        """Distal lengths ``L_i`` (n,) [m] at ``q`` of every state's disk."""
        R, r, _ = self.model._pose_at(np.asarray(q, dtype=float))
        return self.distal_at(R, r)

    def distal_at(self, R, r) -> np.ndarray:
        """Distal lengths (n,) [m] from node rotations ``R`` (N,3,3) and positions ``r`` (N,3)
        already computed (an observer that has the kinematics of its step); compiled."""
        out = np.empty(self.n)
        for dm, sl in zip(self.routings, self.slices, strict=True):
            _distal_kernel(R, r, dm.idx, dm.d, dm.d0, out[sl])
        return out

    def step(self, L_before, L_after) -> np.ndarray:
        """Advance the states by the sliding between two configurations with distal lengths
        ``L_before`` and ``L_after`` (n,) [m] (exact Dahl update, compiled), set and return
        them: the per-step update an observer carrying the states would make."""
        s = self.get()
        _dahl_step(s, np.asarray(L_before, dtype=float) - np.asarray(L_after, dtype=float), self.delta)
        for dm, sl in zip(self.routings, self.slices, strict=True):
            dm.s = s[sl].copy()
        return s

    def step_arguments(self) -> tuple:
        """The model's kinematics grid and pose buffers and these routings packed, in the
        order :func:`observer_step` takes them (``H`` .. ``Jd``, ``idx``, ``d``, ``d0``,
        ``start``, ``rest``): the buffers are the model's own, so after a step they hold the
        poses at its ``q`` (as after ``model.pose(q)``)."""
        m, rt = self.model, self.routings
        g = m._grid
        idx = np.concatenate([dm.idx for dm in rt]).astype(np.int64) if rt else np.zeros(0, np.int64)
        d = np.vstack([dm.d for dm in rt]) if rt else np.zeros((0, 3))
        d0 = np.array([dm.d0 for dm in rt]).reshape(-1, 3)
        start = np.cumsum([0] + [dm.nd for dm in rt]).astype(np.int64)
        rest = np.array([float(dm.rest_length) for dm in rt])
        return (g.H, g.Phi1, g.Phi2, g.xs1, g.xs2, m._R, m._r, m._J, m._Jd, idx, d, d0, start, rest)

    def distal_jacobian(self, q) -> np.ndarray:
        """``dL/dq`` (n, model.n) [m per unit q] at ``q``: ``dL_i/dq = sum_{j>=i} e_j^T
        (dp_{j+1}/dq - dp_j/dq)`` with contact velocities ``dp/dq = R (J_v - [d]x J_w)`` from
        the body Jacobians (twist ``[omega; v]``)."""
        R, r, J = self.model._pose_at(np.asarray(q, dtype=float))
        rows = []
        for dm in self.routings:
            P = dm.contacts(R, r)
            seg = np.diff(P, axis=0)
            e = seg / np.linalg.norm(seg, axis=1)[:, None]
            Ji = J[dm.idx]                                   # (nd, 6, n)
            dx = np.zeros((dm.nd, 3, 3))                     # [d]x
            d = dm.d
            dx[:, 0, 1], dx[:, 0, 2], dx[:, 1, 2] = -d[:, 2], d[:, 1], -d[:, 0]
            dx[:, 1, 0], dx[:, 2, 0], dx[:, 2, 1] = d[:, 2], -d[:, 1], d[:, 0]
            dp = np.einsum("kab,kbj->kaj", R[dm.idx], Ji[:, 3:] - dx @ Ji[:, :3])  # (nd, 3, n)
            dp = np.concatenate([np.zeros((1, 3, dp.shape[2])), dp])  # base hole is fixed
            dc = np.einsum("ka,kaj->kj", e, dp[1:] - dp[:-1])          # d chord_j / dq
            rows.append(np.cumsum(dc[::-1], axis=0)[::-1][1:])
        return np.vstack(rows) if rows else np.zeros((0, self.model.n))


@njit(cache=True)
def contact_points(R, r, idx, d, d0, P):
    """Contact points ``p_0 = r(0) + R(0) d_0`` (base hole) and ``p_k = r(X_k) + R(X_k) d_k``
    (spatial frame, m) into ``P`` (nd+1, 3) from the node poses ``R``, ``r`` and the disk
    node indices ``idx`` (the geometry of :mod:`tendoscope.model.disks`, whose kernels
    share it)."""
    nd = idx.shape[0]
    for a in range(3):
        P[0, a] = r[0, a] + R[0, a, 0] * d0[0] + R[0, a, 1] * d0[1] + R[0, a, 2] * d0[2]
    for k in range(nd):
        i = idx[k]
        for a in range(3):
            P[k + 1, a] = r[i, a] + R[i, a, 0] * d[k, 0] + R[i, a, 1] * d[k, 1] + R[i, a, 2] * d[k, 2]


@njit(cache=True)
def _distal_kernel(R, r, idx, d, d0, out):
    """Distal lengths (nd-1,) into ``out`` from the node poses (as ``DiskRouting.contacts``)."""
    nd = idx.shape[0]
    P = np.empty((nd + 1, 3))
    contact_points(R, r, idx, d, d0, P)
    acc = 0.0
    for j in range(nd - 1, 0, -1):
        c = 0.0
        for a in range(3):
            c += (P[j + 1, a] - P[j, a]) ** 2
        acc += math.sqrt(c)
        out[j - 1] = acc


@njit(cache=True)
def _dahl_step(s, dsig, delta):
    """In-place exact Dahl update of ``s`` by the slidings ``dsig`` [m]."""
    for i in range(s.shape[0]):
        if dsig[i] > 0.0:
            s[i] = 1.0 + (s[i] - 1.0) * math.exp(-dsig[i] / delta[i])
        elif dsig[i] < 0.0:
            s[i] = -1.0 + (s[i] + 1.0) * math.exp(dsig[i] / delta[i])


@njit(cache=True)
def track_estimated(R, r, idx, d, d0, start, L_prev, s, delta, L):
    """One observer step of the states ``s`` (in place) driven by the estimate's own sliding:
    the distal lengths ``L`` (n,) [m] at the node poses ``R``, ``r`` (written), then the exact
    Dahl update by ``L_prev - L``. The routings are packed: routing ``k``'s disks are rows
    ``start[k]:start[k+1]`` of ``idx`` (node indices) and ``d`` (hole offsets (., 3) [m]),
    ``d0[k]`` its base hole, and its states ``start[k] - k`` onwards (``nd - 1`` each)."""
    for k in range(d0.shape[0]):
        a, b = start[k], start[k + 1]
        _distal_kernel(R, r, idx[a:b], d[a:b], d0[k], L[a - k:b - k - 1])
    for i in range(s.shape[0]):
        L_prev[i] = L_prev[i] - L[i]
    _dahl_step(s, L_prev, delta)


@njit(cache=True)
def track_measured(R, r, idx, d, d0, start, rest, L0, dy, rmin, s, delta, L):
    """One observer step of the states ``s`` (in place) driven by the measured sliding: the
    change ``dy[k]`` [m] of tendon ``k``'s length reading, split over its disks in the ratio
    of the estimate's distal contractions ``(L_i - L0_i) / (L_full - rest)`` (``L`` (n,) [m]:
    the distal lengths at the node poses ``R``, ``r``, written; ``L0`` the straight rod's,
    ``rest[k]`` the tendon's rest length), or, below ``rmin`` [m] of estimated contraction or
    where a share is negative, in the ratio of the straight rod's ``L0_i / rest``; then the
    exact Dahl update by the sliding ``-ratio dy``. Packing as :func:`track_estimated`. The
    numbers of :meth:`tendoscope.estimation.tendon_effects.FrictionTracking.advance`."""
    for k in range(d0.shape[0]):
        a, b = start[k], start[k + 1]
        nd = b - a
        o = a - k
        P = np.empty((nd + 1, 3))
        contact_points(R, r, idx[a:b], d[a:b], d0[k], P)
        acc = 0.0
        for j in range(nd - 1, 0, -1):
            c = 0.0
            for m in range(3):
                c += (P[j + 1, m] - P[j, m]) ** 2
            acc += math.sqrt(c)
            L[o + j - 1] = acc
        c0 = 0.0
        for m in range(3):
            c0 += (P[1, m] - P[0, m]) ** 2
        tot = math.sqrt(c0) + L[o] - rest[k]
        own = abs(tot) > rmin
        if own:
            for i in range(nd - 1):
                if not (L[o + i] - L0[o + i]) / tot >= 0.0:
                    own = False
        for i in range(nd - 1):
            if own:
                ratio = min(max((L[o + i] - L0[o + i]) / tot, 0.0), 1.0)
            else:
                ratio = L0[o + i] / rest[k]
            ds = 0.0 - ratio * dy[k]
            if ds > 0.0:
                s[o + i] = 1.0 + (s[o + i] - 1.0) * math.exp(-ds / delta[o + i])
            elif ds < 0.0:
                s[o + i] = -1.0 + (s[o + i] + 1.0) * math.exp(ds / delta[o + i])


@njit(cache=True)
def observer_step(q, H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, idx, d, d0, start, rest, L0, rows, rmin,
                  delta, measured, y, y_prev, L_prev, L, s_in):
    """The whole per-update step of an observer's friction states in one compiled call.
    Returns ``(stepped, s)``: ``False`` and ``s_in`` when ``q`` is not finite; otherwise the
    node poses at ``q`` go into ``R``, ``r`` (the model's kinematics kernel and grid ``H`` ..
    ``xs2``; work ``J``, ``Jd`` unused) and ``s`` is a new array of the states after
    :func:`track_measured` (``measured``: the change of the readings ``y[rows]`` since
    ``y_prev``, which takes them) or :func:`track_estimated` (the sliding since the distal
    lengths ``L_prev``, which take the new ones, ``L``)."""
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            return False, s_in
    _kinematics(q, np.zeros(q.shape[0]), H, Phi1, Phi2, xs1, xs2, R, r, J, Jd, False, False)
    s = s_in.copy()
    if measured:
        dy = np.empty(rows.shape[0])
        for k in range(rows.shape[0]):
            dy[k] = y[rows[k]] - y_prev[k]
            y_prev[k] = y[rows[k]]
        track_measured(R, r, idx, d, d0, start, rest, L0, dy, rmin, s, delta, L)
    else:
        track_estimated(R, r, idx, d, d0, start, L_prev, s, delta, L)
        L_prev[:] = L
    return True, s


def _routings(model):
    """``(tendon index, DiskRouting)`` pairs of ``model``'s disk-guided tendons."""
    return [(c, dm) for p in model.transmission.pose_parts
            for c, dm in zip(p.columns, getattr(p, "routings", ()), strict=False)]
