"""An independent plant: a discrete Cosserat rod (PyElastica) built from a tendoscope robot.

The rod is PyElastica's ``CosseratRod`` (Gazzola et al. 2018: nodes carry positions and
velocities, elements carry frames and angular velocities, explicit position-Verlet time
stepping), so its kinematics, strain measures and internal forces share no code with
tendoscope's GVS model. What this module adds is the set-up and two documented extensions:

- **Geometry and material** from the :class:`~tendoscope.model.robot.Robot`: length, radius
  profile (each element's area is its exact mean area, ``pi (r_a^2 + r_a r_b + r_b^2)/3``), ``E``,
  ``G = E / (2 (1 + nu))``, ``rho``. Stiffnesses as tendoscope's linear law:
  shear/stretch ``S = diag(G A, G A, E A)`` at the element midpoints (no Timoshenko factor, as
  GVS), bend/twist ``B = diag(E I, E I, G 2I)`` at the interior nodes.
- **Kelvin-Voigt damping** (the physical strain-rate damping GVS models with its ``D`` matrix,
  not PyElastica's velocity damper): internal stresses ``n += eta diag(A, A, 3A) d sigma/dt``
  and couples ``m += eta diag(3I, 3I, 2I) d kappa/dt`` (the same ``Ds`` as
  :class:`~tendoscope.model.robot.Rod`, except the shear part, see :data:`SHEAR_DAMPING`);
  the rates are the strain changes over one time step.
- **Constitutive law** ``law``: ``"native"`` is PyElastica's (internal force divided by the
  stretch ``e``, couple by ``e_v^3`` -- the section of an incompressible rod thins when it
  stretches and widens when it shortens); ``"linear"`` drops those factors, which is
  tendoscope's linear law (fixed section stiffness), for checking the numerics against GVS.
- **Tendons**: continuous tendons (``Tendon``: radial or linear routing) are guided through
  a hole at every node in their span (frictionless, ``mu = 0``); disk-guided tendons
  (``DiskTendon``) through their disks (nodes are placed at the disks) with capstan friction,
  or, for ``friction = "hysteretic"``, friction that follows the sliding direction, with a
  state per hole moved by the plant's own measured sliding (:mod:`tendoscope.plant.friction`).
  Both are straight chords between holes with forces at the holes (paper eqs. 23-26, the
  law of :mod:`tendoscope.model.disks`). The tendon length change ``y_a`` is measured
  geometrically from the deformed hole positions.
- **Loads**: gravity (nodal, lumped masses) and point loads at nodes (spatial frame).

Frames and units: SI; base clamped at the spatial origin, rest axis +x. The local frame of
tendoscope (x tangent, y, z) is PyElastica's ``(d3, d1, d2)``; a hole ``(y, z)`` sits at
``r + y d1 + z d2``.

Time step: explicit, limited by the Kelvin-Voigt damping of the shortest element
(``dt <= DT_SAFETY * rho h^2 / (3 eta)`` roughly) and by the elastic wave speed; see
:func:`stable_dt`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError, TendoscopeError, check_finite
from tendoscope.model.robot import Robot
from tendoscope.model.tendon_kinds import kind_of

LAWS = ("native", "linear")
"""Constitutive laws of the plant (see the module docstring)."""

DEFAULT_ELEMENT_LENGTH = 0.25 / 40
"""Default target element length [m] (40 elements on the 0.25 m prototype): the tip moves
by less than 0.5 mm between this and half of it (docs/plant.md)."""

DT_SAFETY = 0.5
"""Fraction of the estimated explicit stability limit used as the time step [-]."""

SHEAR_DAMPING = 0.0
"""Factor on GVS's shear strain-rate damping ``eta A`` used by the plant [-]. Our choice: 0.
Shear strains of this slender rod are tiny and their modes are at kHz, but in an explicit
scheme the shear damper acts on the rotary inertia ``rho I h`` of each element, which limits
the time step to ``~ rho r^2 / (2 eta)`` (0.6 us at the 3 mm tip): we leave it out and keep
the bending, torsion and axial Kelvin-Voigt damping, which damp the motions that matter."""

STATIC_TOL = 1e-7
"""Relaxation to equilibrium stops when the largest nodal speed is below this [m/s] and
the tip has moved less than this times the relaxation check interval."""


def _interval_grid(L: float, points, h: float) -> np.ndarray:
    """Node arc lengths [m]: every break point in ``points`` (and 0, L) is a node; each
    interval is split into equal elements no longer than ``h``."""
    br = sorted({0.0, float(L), *(float(p) for p in points if 0.0 < p < L)})
    out = [0.0]
    for a, b in zip(br[:-1], br[1:], strict=True):
        k = max(1, int(math.ceil((b - a) / h - 1e-9)))
        out.extend(a + (b - a) * (i + 1) / k for i in range(k))
    return np.array(out)


@dataclass
class PlantState:
    """A snapshot of the plant: node positions ``x`` (n+1, 3) [m], node velocities ``v``
    (n+1, 3) [m/s], element frames ``Q`` (n, 3, 3) (rows d1, d2, d3), angular velocities
    ``omega`` (n, 3) [rad/s] in the element frames, time ``t`` [s]."""

    x: np.ndarray
    v: np.ndarray
    Q: np.ndarray
    omega: np.ndarray
    t: float
    friction: tuple | None = None


class ElasticaPlant:
    """The independent discrete Cosserat-rod plant of a :class:`Robot`.

    Parameters
    ----------
    robot : Robot
    element_length : float
        Target element length [m] (default :data:`DEFAULT_ELEMENT_LENGTH`); nodes are also
        placed at every disk, point load and extra point.
    law : ``"native"`` (PyElastica's ``n/e``, ``m/e^3``) or ``"linear"``.
    gravity : 3 floats [m/s^2], spatial frame.
    point_loads : sequence of ``(X, force, moment)`` with ``X`` [m], force [N] and moment
        [N*m] 3-vectors in the spatial frame, applied at the node at ``X``.
    extra_points : arc lengths [m] that must be nodes (markers).
    dt : time step [s] (default :func:`stable_dt`).
    """

    def __init__(self, robot: Robot, element_length: float | None = None, law: str = "native",
                 gravity=(0.0, 0.0, 0.0), point_loads=(), extra_points=(), dt: float | None = None):
        try:
            from elastica.rod.cosserat_rod import CosseratRod
        except ImportError:
            raise InputError("plant", "pyelastica is not installed",
                             "the optional dependency: pip install 'tendoscope[plant]'") from None

        if not isinstance(robot, Robot):
            raise InputError("robot", robot, "a tendoscope Robot")
        if law not in LAWS:
            raise InputError("law", law, "one of " + ", ".join(LAWS))
        rod = robot.rod
        L = rod.L
        h = DEFAULT_ELEMENT_LENGTH if element_length is None else element_length
        check_finite("element_length", h, positive=True, unit="m")
        if h > L / 4:
            raise InputError("element_length", h, f"an element length <= L/4 = {L / 4:g} m")
        g = np.array([check_finite(f"gravity[{i}]", v, unit="m/s^2") for i, v in enumerate(gravity)])
        if g.shape != (3,):
            raise InputError("gravity", gravity, "3 components [m/s^2]")
        loads = []
        for i, pl in enumerate(point_loads):
            X, f, m = pl
            X = check_finite(f"point_loads[{i}].X", X, nonneg=True, unit="m")
            if X > L * (1 + 1e-12):
                raise InputError(f"point_loads[{i}].X", X, f"an arc length in [0, L = {L} m]")
            f = np.array([check_finite(f"point_loads[{i}].force", c, unit="N") for c in f])
            m = np.array([check_finite(f"point_loads[{i}].moment", c, unit="N*m") for c in m])
            if f.shape != (3,) or m.shape != (3,):
                raise InputError(f"point_loads[{i}]", pl, "(X, force 3-vector, moment 3-vector)")
            loads.append((min(X, L), f, m))
        extra = [check_finite(f"extra_points[{i}]", X, nonneg=True, unit="m") for i, X in enumerate(extra_points)]
        breaks = list(extra) + [X for X, _, _ in loads]
        if robot.disks is not None:
            breaks.extend(X for X in robot.disks.X if X > 0.0)
        for k, t in enumerate(robot.tendons):
            breaks.extend(kind_of(t, f"tendons[{k}]").breaks(t, L, f"tendons[{k}]"))
        Xn = _interval_grid(L, breaks, h)
        # the clamp: a fixed ghost element [-h0, 0] inside the base (both its nodes and its
        # frame fixed), so that the first Voronoi node -- where the base moment acts -- is
        # at X = 0 (PyElastica's usual clamp, fixing node 0 and element 0 of the rod itself,
        # makes the first half element rigid: an O(h) error, 7 % of a tip deflection at 20
        # elements)
        h0 = Xn[1] - Xn[0]
        Xn = np.concatenate([[-h0], Xn])
        self.robot = robot
        self.law = law
        self.X = Xn          # node arc lengths [m]; node 0 is the ghost at -h0, node 1 at X = 0
        self.n = n = len(Xn) - 1
        self.gravity = g
        Xc = np.maximum(Xn, 0.0)
        ra = np.asarray(rod.r(Xc[:-1]), dtype=float)
        rb = np.asarray(rod.r(Xc[1:]), dtype=float)
        A_el = np.pi * (ra * ra + ra * rb + rb * rb) / 3.0      # exact mean area of a taper
        r_el = np.sqrt(A_el / np.pi)
        pos = np.zeros((3, n + 1))
        pos[0] = Xn
        prod = CosseratRod.straight_rod(
            n, np.array([-h0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), L + h0, r_el,
            rod.rho, youngs_modulus=rod.E, shear_modulus=rod.G, position=pos)
        self._pe = prod
        # stiffness and damping as tendoscope's cross-section law
        Xm = np.maximum(0.5 * (Xn[:-1] + Xn[1:]), 0.0)
        rm = np.asarray(rod.r(Xm), dtype=float)
        Am = np.pi * rm**2
        rv = np.asarray(rod.r(Xn[1:-1]), dtype=float)
        Iv = np.pi * rv**4 / 4.0
        S = np.zeros((3, 3, n))
        S[0, 0], S[1, 1], S[2, 2] = rod.G * Am, rod.G * Am, rod.E * Am
        B = np.zeros((3, 3, n - 1))
        B[0, 0], B[1, 1], B[2, 2] = rod.E * Iv, rod.E * Iv, rod.G * 2 * Iv
        # the first Voronoi node (X = 0, between the ghost element and element 1) bends only
        # over its half outside the base, [0, h/2]: its stiffness per rest Voronoi length
        # doubles, so that the clamp is at X = 0 to O(h^2)
        B[:, :, 0] *= 2.0
        self.S, self.B = S, B
        self.Dsig = rod.eta * np.stack([SHEAR_DAMPING * Am, SHEAR_DAMPING * Am, 3 * Am])
        self.Dkap = rod.eta * np.stack([3 * Iv, 3 * Iv, 2 * Iv])
        self.Dkap[:, 0] *= 2.0
        self.mass = np.array(prod.mass, dtype=float)
        self.J = np.array(prod.mass_second_moment_of_inertia, dtype=float)
        self.Jinv = np.array(prod.inv_mass_second_moment_of_inertia, dtype=float)
        self._add_disks(robot.disks)
        self.Q0 = np.array(prod.director_collection[:, :, 0], dtype=float)
        self.xfix = np.zeros((3, 2))
        self.xfix[0, 0] = -h0
        # constant nodal loads
        self.Fext = self.mass[None, :] * g[:, None]
        self.Mnode = np.zeros((3, n + 1))
        for X, f, m in loads:
            k = self.node_index(X)
            self.Fext[:, k] += f
            self.Mnode[:, k] += m
        # tendons: guide nodes, hole offsets (y, z), base hole, friction
        nodes, offs, start, p0s, mus, deltas = [], [], [0], [], [], []
        for k, t in enumerate(robot.tendons):
            # the kind's guide holes on the plant nodes X > 0 (tendon_kinds.Guides): disks at
            # their own nodes, continuous tendons at every node of their span
            g = kind_of(t).guides(t, Xn[2:], rod)
            if g.base is None:
                raise InputError(f"tendons[{k}]", type(t).__name__, "a tendon that starts at the base hole (X = 0) in the plant")
            idx = [self.node_index(X) for X in g.X]
            d = [tuple(o) for o in g.offsets]
            p0 = (0.0, *g.base)
            mu = g.mu
            deltas.append(g.presliding)
            nodes.extend(idx)
            offs.extend(d)
            start.append(len(nodes))
            p0s.append(p0)
            mus.append(mu)
        nt = robot.n_tendons
        self.t_nodes = np.array(nodes, dtype=np.int64)
        self.t_d = np.array(offs, dtype=float).reshape(-1, 2)
        self.t_start = np.array(start, dtype=np.int64)
        self.t_p0 = np.array(p0s, dtype=float).reshape(nt, 3)
        self.t_mu = np.array(mus, dtype=float)
        self.t_delta = np.array(deltas, dtype=float)   # pre-sliding lengths [m], 0: capstan
        # smallest (hole-node mass) x (adjacent chord length) [kg m], for the string limit
        self._string_mc = math.inf
        for i in range(nt):
            ks = self.t_nodes[self.t_start[i]:self.t_start[i + 1]]
            Xk = np.concatenate([[0.0], self.X[ks]])
            c = np.diff(Xk)
            cmin = np.minimum(c, np.concatenate([c[1:], [np.inf]]))
            self._string_mc = min(self._string_mc, float(np.min(self.mass[ks] * cmin)))
        self._frames = np.zeros((3, 3, max(1, len(nodes))))
        self._P = np.zeros((len(nodes) + nt, 3))
        self._Fint = np.zeros((3, n + 1))
        self._Tint = np.zeros((3, n))
        self._F = np.zeros((3, n + 1))
        self._C = np.zeros((3, n))
        self._len = np.zeros(nt)
        self.dt = stable_dt(self) if dt is None else check_finite("dt", dt, positive=True, unit="s")
        self.reset()
        self.rest_lengths = self.tendon_lengths()

    # ------------------------------------------------------------------ state

    def node_index(self, X: float) -> int:
        """Index of the node at arc length ``X`` [m] (it must be a node)."""
        k = int(np.argmin(np.abs(self.X - X)))
        if abs(self.X[k] - X) > 1e-9 * self.robot.rod.L:
            raise InputError("X", X, "an arc length that is a plant node (pass it in extra_points)")
        return k

    def reset(self):
        """Back to the straight rod at rest, ``t = 0``."""
        pe = self._pe
        n = self.n
        self.x = np.zeros((3, n + 1))
        self.x[0] = self.X
        self.v = np.zeros((3, n + 1))
        self.Q = np.array(pe.director_collection, dtype=float)
        self.omega = np.zeros((3, n))
        self.t = 0.0
        self._sig_prev = np.zeros((3, n))
        self._kap_prev = np.zeros((3, n - 1))
        self._started = np.zeros(1, dtype=np.bool_)
        from tendoscope.model.friction import INITIAL_STATE
        from tendoscope.plant.friction import initial_states

        self.t_s, self.t_L = initial_states(len(self.t_nodes), INITIAL_STATE)
        self._work = {k: np.array(getattr(pe, k), dtype=float) for k in
                      ("volume", "lengths", "tangents", "radius", "rest_lengths",
                       "rest_voronoi_lengths", "dilatation", "voronoi_dilatation",
                       "dilatation_rate", "sigma", "rest_sigma", "kappa", "rest_kappa")}

    def state(self) -> PlantState:
        """A copy of the current state (SI, spatial frame)."""
        return PlantState(self.x.T.copy(), self.v.T.copy(), np.moveaxis(self.Q, 2, 0).copy(),
                          self.omega.T.copy(), self.t, (self.t_s.copy(), self.t_L.copy()))

    def set_state(self, s: PlantState):
        self.x = np.ascontiguousarray(s.x.T, dtype=float)
        self.v = np.ascontiguousarray(s.v.T, dtype=float)
        self.Q = np.ascontiguousarray(np.moveaxis(s.Q, 0, 2), dtype=float)
        self.omega = np.ascontiguousarray(s.omega.T, dtype=float)
        self.t = float(s.t)
        self._started[0] = False
        if s.friction is not None:
            self.t_s, self.t_L = s.friction[0].copy(), s.friction[1].copy()
        else:  # states kept, sliding measured afresh from the new configuration
            self.t_L[:] = np.nan

    def friction_states(self, i: int) -> np.ndarray:
        """Friction states (nd-1,) [-] of the intermediate holes of tendon ``i`` (1 for a
        capstan tendon)."""
        a, b = self.t_start[i], self.t_start[i + 1]
        return self.t_s[a:b - 1].copy()

    def set_friction_states(self, i: int, s) -> None:
        """Set the friction states (nd-1,) [-] of tendon ``i``'s intermediate holes."""
        a, b = self.t_start[i], self.t_start[i + 1]
        s = np.asarray(s, dtype=float).reshape(-1)
        if s.shape != (b - a - 1,) or not np.all(np.abs(s) <= 1.0):
            raise InputError("friction_states", s.tolist()[:6], f"{b - a - 1} states in [-1, 1]")
        self.t_s[a:b - 1] = s

    # ------------------------------------------------------------------ outputs

    def positions(self) -> np.ndarray:
        """Centre-line node positions [m], spatial frame, from the base (X = 0, row 0) to the
        tip, at the arc lengths ``X[1:]`` (without the ghost node)."""
        return self.x[:, 1:].T.copy()

    def tip(self) -> np.ndarray:
        """Tip position [m], spatial frame."""
        return self.x[:, -1].copy()

    def point(self, X: float) -> np.ndarray:
        """Centre-line position [m] of the node at arc length ``X`` [m]."""
        return self.x[:, self.node_index(X)].copy()

    def tip_frame(self) -> np.ndarray:
        """Directors (3, 3) of the tip cross-section (X = L; rows d1, d2, d3 in the spatial
        frame: lab -> material). An element's directors are the frame at its midpoint, so the
        last element's frame lags the tip by half an element of bending (``kappa h / 2``: 8
        degrees at 40 elements for a tendon-bent tapered rod). The tip frame is the last
        frame advanced by the last relative rotation times ``h_last / (h_prev + h_last)``
        (half of it on a uniform grid, as the frame of the tendon's tip hole,
        :func:`tendoscope.plant._kernels.node_frames`): exact for constant curvature."""
        from tendoscope.plant import _kernels as K

        n = self.n
        Qa = np.ascontiguousarray(self.Q[:, :, n - 2])
        Qb = np.ascontiguousarray(self.Q[:, :, n - 1])
        ha = self.X[n - 1] - self.X[n - 2]
        hb = self.X[n] - self.X[n - 1]
        return K._exp_so3(K._log_so3(Qb @ Qa.T) * (hb / (ha + hb))) @ Qb

    def tip_angular_velocity(self) -> np.ndarray:
        """Angular velocity [rad/s] of the tip frame (:meth:`tip_frame`) in its own axes
        (d1, d2, d3): the spatial rates of the last two elements extrapolated linearly from
        their midpoints to X = L, the rate of the frame :meth:`tip_frame` builds to first
        order."""
        n = self.n
        wa = self.Q[:, :, n - 2].T @ self.omega[:, n - 2]
        wb = self.Q[:, :, n - 1].T @ self.omega[:, n - 1]
        ha = self.X[n - 1] - self.X[n - 2]
        hb = self.X[n] - self.X[n - 1]
        w = wb + (wb - wa) * (0.5 * hb) / (0.5 * (ha + hb))
        return self.tip_frame() @ w

    def tendon_lengths(self) -> np.ndarray:
        """Tendon lengths [m] from the base hole to the anchor (straight chords between the
        deformed hole positions)."""
        from tendoscope.plant import _kernels as K

        out = np.zeros(self.robot.n_tendons)
        for i in range(self.robot.n_tendons):
            a, b = self.t_start[i], self.t_start[i + 1]
            out[i] = K.tendon_geometry(self.x, self.Q, self.t_nodes[a:b], self.t_d[a:b],
                                       self.t_p0[i], self._frames[:, :, a:b],
                                       self._P[a + i:b + i + 1])
        return out

    def y_a(self) -> np.ndarray:
        """Tendon length changes [m] (deformed minus rest; negative when reeled in)."""
        return self.tendon_lengths() - self.rest_lengths

    def hole_positions(self, i: int) -> np.ndarray:
        """Contact points (nd+1, 3) [m] of tendon ``i``: the base hole, then every hole."""
        self.tendon_lengths()
        a, b = self.t_start[i], self.t_start[i + 1]
        return self._P[a + i:b + i + 1].copy()

    def hole_forces(self, i: int, T: float) -> np.ndarray:
        """Forces (nd, 3) [N, spatial frame] of tendon ``i`` at tension ``T`` [N] on the rod
        at each of its holes, at the current configuration."""
        from tendoscope.plant import _kernels as K

        T = float(self._tensions([T if k == i else 0.0 for k in range(self.robot.n_tendons)])[i])
        F = np.zeros((3, self.n + 1))
        C = np.zeros((3, self.n))
        a, b = self.t_start[i], self.t_start[i + 1]
        K.apply_tendon(self.x, self.Q, self.t_nodes[a:b], self.t_d[a:b], self.t_p0[i],
                       self.t_mu[i], T, self._frames[:, :, a:b], self._P[a + i:b + i + 1], F, C,
                       self.t_s[a:b])
        return F[:, self.t_nodes[a:b]].T.copy()

    def energy(self) -> dict:
        """Kinetic, elastic (linear law: ``sigma^T S sigma / 2`` per element and
        ``kappa^T B kappa / 2`` per Voronoi node, times the rest lengths) and gravity
        potential energy [J]."""
        w = self._work
        from elastica.rod.cosserat_rod import (
            _compute_bending_twist_strains,
            _compute_shear_stretch_strains,
        )

        _compute_shear_stretch_strains(self.x, w["volume"], w["lengths"], w["tangents"], w["radius"],
                                       w["rest_lengths"], w["rest_voronoi_lengths"], w["dilatation"],
                                       w["voronoi_dilatation"], self.Q, w["sigma"])
        _compute_bending_twist_strains(self.Q, w["rest_voronoi_lengths"], w["kappa"])
        sig, kap = w["sigma"], w["kappa"]
        Ee = 0.5 * np.sum(np.einsum("iik->ik", self.S) * sig**2 * w["rest_lengths"])
        Eb = 0.5 * np.sum(np.einsum("iik->ik", self.B) * kap**2 * w["rest_voronoi_lengths"])
        kin = 0.5 * np.sum(self.mass * np.sum(self.v**2, axis=0))
        kin += 0.5 * np.sum(np.einsum("ik,ijk,jk->k", self.omega, self.J, self.omega))
        grav = -float(np.sum(self.mass * (self.gravity @ self.x)))
        return {"kinetic": float(kin), "elastic": float(Ee + Eb), "gravity": grav}

    def _add_disks(self, disks) -> None:
        """Lump the spacer disks (:class:`~tendoscope.model.robot.SpacerDisks`) on the plant:
        each disk's mass on the node at its arc length, its rotary inertia (``J_d, J_d, J_ax``
        in the director frame, ``d3`` the tangent) split equally between the two elements
        that meet there (all of it on the last element for a disk at the tip). Disks at
        ``X = 0`` sit on the clamped base and are left out."""
        if disks is None:
            return
        n = self.n
        for X, m, ja, jd in zip(disks.X, disks.mass, disks.inertia_axial, disks.inertia_diametral, strict=True):
            if X <= 0.0:
                continue
            k = self.node_index(X)
            self.mass[k] += m
            els = [e for e in (k - 1, k) if 1 <= e < n]
            for e in els:
                self.J[0, 0, e] += jd / len(els)
                self.J[1, 1, e] += jd / len(els)
                self.J[2, 2, e] += ja / len(els)
        self.Jinv = np.ascontiguousarray(np.linalg.inv(self.J.transpose(2, 0, 1)).transpose(1, 2, 0))

    # ------------------------------------------------------------------ dynamics

    def _tensions(self, T) -> np.ndarray:
        T = np.asarray(T, dtype=float).reshape(-1)
        if T.shape != (self.robot.n_tendons,):
            raise InputError("tension", T.tolist(), f"{self.robot.n_tendons} tensions [N]")
        if not np.all(np.isfinite(T)) or np.any(T < 0):
            raise InputError("tension", T.tolist(), "finite tensions T >= 0 [N]")
        return T

    def advance(self, duration: float, T0, T1=None, vdamp: float = 0.0, kv: bool = True):
        """Integrate ``duration`` [s] (rounded to whole time steps) with the tensions going
        linearly from ``T0`` to ``T1`` (default ``T0``) [N]. ``vdamp`` [1/s]: extra velocity
        damping (only to relax to equilibrium); ``kv=False`` switches the Kelvin-Voigt damping
        off (relaxation only). Raises :class:`TendoscopeError` if the
        state becomes non-finite."""
        from tendoscope.plant import _kernels as K

        T0 = self._tensions(T0)
        T1 = T0 if T1 is None else self._tensions(T1)
        dt = self.dt
        Tmax = float(max(np.max(T0, initial=0.0), np.max(T1, initial=0.0)))
        if Tmax > 0:
            # a tendon under tension T is a string of lateral stiffness T / chord on the
            # light hole nodes: explicit limit 2 sqrt(m c / T)
            dt = min(dt, DT_SAFETY * 2.0 * math.sqrt(self._string_mc / Tmax))
        if dt < self.dt:
            nsteps = max(1, int(math.ceil(duration / dt - 1e-9)))
            dt = duration / nsteps
        else:
            nsteps = max(1, int(round(duration / dt)))
        w = self._work
        Dsig, Dkap = (self.Dsig, self.Dkap) if kv else (0 * self.Dsig, 0 * self.Dkap)
        K.advance(nsteps, dt, T0, T1, K.LAW_NATIVE if self.law == "native" else K.LAW_LINEAR,
                  float(vdamp), self.x, self.Q, self.v, self.omega, self.Q0, self.xfix, self.mass, self.J,
                  self.Jinv, w["volume"], w["lengths"], w["tangents"], w["radius"],
                  w["rest_lengths"], w["rest_voronoi_lengths"], w["dilatation"],
                  w["voronoi_dilatation"], w["dilatation_rate"], w["sigma"], w["rest_sigma"],
                  self.S, w["kappa"], w["rest_kappa"], self.B, Dsig, Dkap,
                  self._sig_prev, self._kap_prev, self._started, self.Fext, self.Mnode,
                  self.t_start, self.t_nodes, self.t_d, self.t_p0, self.t_mu, self._frames,
                  self._P, self._Fint, self._Tint, self._F, self._C, self._len,
                  self.t_delta, self.t_s, self.t_L)
        self.t += nsteps * dt
        if not (np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.v))):
            raise TendoscopeError(f"plant: the state became non-finite at t = {self.t:.6g} s "
                                  f"(dt = {self.dt:.3g} s too large?)")
        return nsteps

    def relax(self, T, max_time: float = 20.0, check: float = 0.02, tol: float = STATIC_TOL,
              vdamp: float | None = None, undamped_first: bool = True) -> float:
        """Bring the rod to static equilibrium under tensions ``T`` [N] by dynamic relaxation
        with an added velocity damping ``vdamp`` [1/s] (default about twice the first bending
        frequency; the equilibrium does not depend on it): first without the Kelvin-Voigt
        damping (larger time step); if that does not settle (the capstan forces are not
        conservative and can keep the undamped high-frequency modes ringing at large
        tension), again from the start with it (``undamped_first=False``: only the damped
        attempt; with hysteretic friction the undamped rod under tension can flutter, the
        friction states flipping at every disk). Settled: the largest nodal speed below ``tol``
        [m/s]. Returns the relaxation time used [s]; raises :class:`TendoscopeError` if not
        settled within ``max_time`` per attempt."""
        vd = self.relaxation_damping() if vdamp is None else vdamp
        used = 0.0
        start = self.state()
        for kv in ((False, True) if undamped_first else (True,)):
            t = 0.0
            dt = self.dt
            if not kv:
                self.dt = stable_dt(self, damped=False)
            else:   # the damped attempt starts from where the relaxation started, not from
                self.set_state(start)   # whatever the undamped one left (it may have fluttered)
            try:
                while t < max_time:
                    self.advance(check, T, vdamp=vd, kv=kv)
                    t += check
                    if float(np.max(np.abs(self.v))) < tol:
                        self.v[:] = 0.0
                        self.omega[:] = 0.0
                        self._started[0] = False
                        return used + t
            except TendoscopeError:
                self.set_state(start)
            finally:
                self.dt = dt
            used += t
        raise TendoscopeError(f"plant: no static equilibrium within {max_time:g} s of relaxation")

    def relaxation_damping(self) -> float:
        """Velocity damping [1/s] for :meth:`relax`: twice the first bending frequency of a
        uniform cantilever with the rod's mean section (order of magnitude is enough)."""
        rod = self.robot.rod
        r = float(np.mean(rod.r(self.X[1:])))
        EI = rod.E * np.pi * r**4 / 4
        rhoA = rod.rho * np.pi * r**2
        w1 = 1.875**2 * math.sqrt(EI / (rhoA * rod.L**4))
        return 2.0 * w1


def stable_dt(plant: ElasticaPlant, damped: bool = True) -> float:
    """Time step [s] of the explicit position-Verlet scheme (:meth:`ElasticaPlant.advance`
    also keeps below the tendon string limit ``2 sqrt(m c / T)`` of a hole node of mass ``m``
    between chords of length ``c``): :data:`DT_SAFETY` times the
    smallest of the elastic wave limit ``h / c`` (``c = sqrt(E / rho)``), the limit
    ``r_min sqrt(rho / G)`` of the shear-rotation mode of an element (shear stiffness
    ``G A`` on the rotary inertia ``rho I h``) and, when
    ``damped``, the Kelvin-Voigt limit ``rho h^2 / (12 eta)`` of the shortest element
    (axial damping ``3 eta A``; the discrete damper chain has eigenvalues up to
    ``4 * 3 eta A / (rho A h^2)``)."""
    rod = plant.robot.rod
    h = float(np.min(np.diff(plant.X)))
    r_min = float(np.min(rod.r(plant.X[1:])))
    dt = min(h / math.sqrt(rod.E / rod.rho), r_min * math.sqrt(rod.rho / rod.G))
    if damped and rod.eta > 0:
        dt = min(dt, rod.rho * h * h / (12.0 * rod.eta))
    return DT_SAFETY * dt
