"""The discretisation of a GVS model (``model.discretisation``): the node grid, the Magnus
grids of the kinematics, and the named records the compiled kernels take.

Nodes are the rod's Gauss points (basis quadrature), the ends, the basis's section joints,
the point-load and extra points, and whatever each tendon kind asks for
(:meth:`TendonKind.model_nodes <tendoscope.model.tendon_kinds.TendonKind.model_nodes>`:
Gauss points of a continuous tendon's span, the guide disks). Coincident points (within
``1e-12 L``) are merged; a node carries the rod quadrature weight ``W`` [m] and, per tendon,
its tendon quadrature weight [m].

:class:`KernelArgs` and :class:`Work` replace positional tuples: the model builds them once
per object, and the kernels of :mod:`tendoscope.model._kernels` take their fields in this
order under the same names (``tests/test_model.py`` checks the names against the kernel
signatures, so a misordering cannot pass silently). Unpacking a NamedTuple with ``*`` costs
the same as a plain tuple.

:func:`pack_kernel_arrays` lays the same arrays out in one float64 and one int64 buffer for
:func:`tendoscope.model._kernels.evaluate_packed` (two arguments instead of 27: the call
overhead of a compiled function grows with its number of array arguments, about 0.1 us each).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.model.basis import XI_STAR

C1 = 0.5 - math.sqrt(3.0) / 6.0
C2 = 0.5 + math.sqrt(3.0) / 6.0


@dataclass
class Grid:
    """Two-point Magnus grid over the nodes ``X`` (N,) [m]: intervals ``H`` (N-1,), basis
    values ``Phi1``/``Phi2`` (N-1, 6, n) and reference strains ``xs1``/``xs2`` (N-1, 6) at
    the two Gauss points of each interval."""

    X: np.ndarray
    H: np.ndarray
    Phi1: np.ndarray
    Phi2: np.ndarray
    xs1: np.ndarray
    xs2: np.ndarray


def make_grid(X, basis, L: float) -> Grid:
    """The :class:`Grid` over the sorted arc lengths ``X`` [m] for ``basis`` on ``[0, L]``."""
    X = np.asarray(X, dtype=float)
    H = np.diff(X)
    P1 = np.ascontiguousarray(basis.evaluate(X[:-1] + C1 * H, L))
    P2 = np.ascontiguousarray(basis.evaluate(X[:-1] + C2 * H, L))
    xs = np.tile(XI_STAR, (len(H), 1))
    return Grid(X, np.ascontiguousarray(H), P1, P2, xs.copy(), xs.copy())


def default_n_gauss(basis) -> int:
    """Default number of Gauss points per basis section (:meth:`StrainBasis.default_n_gauss`;
    ``max(8, max_degree + 6)`` for plain polynomials)."""
    return basis.default_n_gauss()


@dataclass
class Nodes:
    """The model nodes: arc lengths ``X`` (N,) [m], rod quadrature weights ``W`` (N,) [m] and
    the tendon quadrature weights ``W_t[k]`` (N,) [m] of each tendon ``k`` that has any."""

    X: np.ndarray
    W: np.ndarray
    W_t: dict[int, np.ndarray]

    def tendon_weights(self, columns) -> np.ndarray:
        """``(N, len(columns))`` tendon weights (zeros for tendons without any)."""
        out = np.zeros((len(self.X), len(columns)))
        for c, k in enumerate(columns):
            if k in self.W_t:
                out[:, c] = self.W_t[k]
        return out


def build_nodes(robot, basis, loads, n_gauss: int, extra_points=()) -> Nodes:
    """The nodes of a model of ``robot`` with ``basis``, ``loads`` and ``n_gauss`` Gauss
    points per basis section (see the module docstring)."""
    from tendoscope.model.tendon_kinds import kind_of

    L = robot.rod.L
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    Xg, Wg = basis.quadrature(L, n_gauss)
    nodes: dict[float, dict] = {}

    def add(X, w=0.0, tendon=None, tw=0.0):
        X = float(min(max(X, 0.0), L))
        for key in nodes:
            if abs(key - X) <= 1e-12 * L:
                X = key
                break
        e = nodes.setdefault(X, {"w": 0.0, "t": {}})
        e["w"] += w
        if tendon is not None:
            e["t"][tendon] = e["t"].get(tendon, 0.0) + tw

    add(0.0)
    add(L)
    for X, w in zip(Xg, Wg, strict=True):
        add(X, w)
    for X in basis.breaks(L):
        add(X)  # section joints are nodes: no Magnus step straddles a strain jump
    for p in loads.points:
        add(p.X)
    for X in extra_points:
        X = check_finite("extra_points", X, nonneg=True, unit="m")
        if X > L * (1 + 1e-12):
            raise InputError("extra_points", X, f"an arc length in [0, L = {L} m]")
        add(X)
    quad = (Xg, Wg, xg, wg)
    weighted = set()
    for k, t in enumerate(robot.tendons):
        for X, tw in kind_of(t, f"tendons[{k}]").model_nodes(t, L, quad):
            if tw is None:
                add(X)
            else:
                add(X, 0.0, k, tw)
                weighted.add(k)
    Xn = np.array(sorted(nodes))
    W = np.array([nodes[x]["w"] for x in Xn])
    W_t = {k: np.array([nodes[x]["t"].get(k, 0.0) for x in Xn]) for k in sorted(weighted)}
    return Nodes(Xn, W, W_t)


class KernelArgs(NamedTuple):
    """The model arrays every fused kernel takes, in kernel order (names as in
    :func:`tendoscope.model._kernels.evaluate_all`): the Magnus grid (``H``, ``Phi1``,
    ``Phi2``, ``xs1``, ``xs2``), the kinematics buffers (``R``, ``r``, ``J``, ``Jd``), the
    quadrature weights and section inertia (``W``, ``Ms``: with spacer disks the lumped
    per-node inertia, ``GVSModel._set_material``), gravity ``grav``, the nodal basis
    and reference strain (``Phi_n``, ``xsn``), the continuous tendons (``W_t``, ``td``,
    ``tdd``, ``l0``) and the point loads (``pl_idx``, ``pl_wrench``, ``pl_spatial``)."""

    H: np.ndarray
    Phi1: np.ndarray
    Phi2: np.ndarray
    xs1: np.ndarray
    xs2: np.ndarray
    R: np.ndarray
    r: np.ndarray
    J: np.ndarray
    Jd: np.ndarray
    W: np.ndarray
    Ms: np.ndarray
    grav: np.ndarray
    Phi_n: np.ndarray
    xsn: np.ndarray
    W_t: np.ndarray
    td: np.ndarray
    tdd: np.ndarray
    l0: np.ndarray
    pl_idx: np.ndarray
    pl_wrench: np.ndarray
    pl_spatial: np.ndarray


class Work(NamedTuple):
    """Output buffers of the fused kernels (one set per model object, never shared):
    ``M``, ``C`` (n, n), gravity force ``Fg`` (n,), point-load columns ``Bpl`` (n, n_pl),
    continuous-tendon ``Ba`` (n, n_c) and ``ya`` (n_c,)."""

    M: np.ndarray
    C: np.ndarray
    Fg: np.ndarray
    Bpl: np.ndarray
    Ba: np.ndarray
    ya: np.ndarray

    @classmethod
    def empty(cls, n: int, n_pl: int, n_c: int) -> Work:
        return cls(np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty((n, n_pl)),
                   np.empty((n, n_c)), np.empty(n_c))


PACKED_FLOATS = ("max_state", "H", "Phi1", "Phi2", "xs1", "xs2", "R", "r", "J", "Jd", "W", "Ms",
                 "grav", "Phi_n", "xsn", "W_t", "td", "tdd", "l0", "pl_wrench", "Fg", "Bpl")
"""The float64 fields of the packed buffer, in buffer order (``max_state`` is
:data:`tendoscope.limits.MAX_STATE`, the bound the packed kernel checks ``q``, ``qdot``
against; the others as in :class:`KernelArgs` and :class:`Work`)."""

PACKED_HEADER = 8
"""``I[:8] = (N, n, n_c, n_pl, has_grav, 0, 0, 0)``; ``I[8 + f]`` the offset in ``P`` of
float field ``f`` of :data:`PACKED_FLOATS`; then ``pl_idx`` (n_pl,) and ``pl_spatial``
(n_pl, 0/1)."""


def pack_kernel_arrays(fields: dict, N: int, n: int, n_c: int, n_pl: int, has_grav: bool,
                       max_state: float):
    """``(P, I, views)``: the :data:`PACKED_FLOATS` arrays of ``fields`` (name -> array of
    the kernel shape; ``pl_idx``, ``pl_spatial`` too) copied into one float64 buffer ``P``
    (each field 64-byte aligned) with the int64 layout ``I`` (:data:`PACKED_HEADER`), and ``views`` (name -> C-contiguous
    view of ``P`` in its kernel shape): what a kernel writes there (``R``, ``J``, ...) is
    seen through the views."""
    fields = dict(fields, max_state=np.array([float(max_state)]))
    offs, o = [], 0
    for name in PACKED_FLOATS:   # every field on a 64-byte boundary: the compiled loops then
        offs.append(o)           # see the same alignment in every model and process
        o += -(-int(np.asarray(fields[name]).size) // 8) * 8
    raw = np.zeros(o + 8)
    s = (-(raw.ctypes.data // 8)) % 8
    P = raw[s:s + o]
    views = {}
    for name, start in zip(PACKED_FLOATS, offs, strict=True):
        a = np.asarray(fields[name], dtype=float)
        v = P[start:start + a.size].reshape(a.shape)
        v[...] = a
        views[name] = v
    pl_idx = np.asarray(fields["pl_idx"], dtype=np.int64).reshape(n_pl)
    pl_sp = np.asarray(fields["pl_spatial"], dtype=bool).reshape(n_pl).astype(np.int64)
    head = [N, n, n_c, n_pl, int(bool(has_grav)), 0, 0, 0]
    I = np.array(head + offs + pl_idx.tolist() + pl_sp.tolist(), dtype=np.int64)
    return P, I, views
