"""Geometry of the drawn robot at a configuration ``q`` (spatial frame, metres).

- centre line: the model's node positions (:meth:`GVSModel.pose`, base to tip);
- tube: rings of :data:`TUBE_SIDES` vertices of radius ``r(X)`` around the centre line, in
  the cross-section plane spanned by the local y and z axes;
- tendon paths: the tendon hole ``d(X) = [0, y(X), z(X)]`` (local frame) at each node,
  ``r(X) + R(X) d(X)``, over the tendon's span; disk-guided tendons as straight chords
  between the base-plate hole and the disk holes.
"""

from __future__ import annotations

import numpy as np

from tendoscope.model.tendon_kinds import kind_of

TUBE_SIDES = 16
"""Vertices per ring of the drawn tube."""

DISPLAY_GAUSS = 40
"""Gauss points of the drawing model (the observer's model with more nodes, so that the
tube is smooth; the configuration ``q`` and the basis are the observer's)."""


def tube_faces(n_rings: int, sides: int = TUBE_SIDES) -> np.ndarray:
    """Triangles ``(2 sides (n_rings - 1), 3)`` joining consecutive rings."""
    f = []
    for i in range(n_rings - 1):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            c, d = a + sides, b + sides
            f += [(a, c, b), (b, c, d)]
    return np.array(f, dtype=np.uint32)


class RodGeometry:
    """Drawing geometry of ``model`` (a :class:`~tendoscope.model.gvs.GVSModel`), drawn
    with a copy of it on :data:`DISPLAY_GAUSS` nodes."""

    def __init__(self, model, sides: int = TUBE_SIDES, n_gauss: int = DISPLAY_GAUSS):
        from tendoscope.model.gvs import GVSModel

        model = GVSModel(model.robot, model.basis, model.loads, n_gauss=max(n_gauss, model.n_gauss))
        self.model = model
        self.X = np.asarray(model.X, dtype=float)
        self.radius = np.asarray(model.robot.rod.r(self.X), dtype=float).reshape(-1)
        self.sides = sides
        ang = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
        self._ring = np.stack([np.zeros(sides), np.cos(ang), np.sin(ang)], axis=1)  # local frame
        self.faces = tube_faces(len(self.X), sides)
        self._tendons = []
        rod = model.robot.rod
        for t in model.robot.tendons:
            # the kind's guide holes on the display nodes (tendon_kinds.Guides), base hole first
            g = kind_of(t).guides(t, self.X, rod)
            idx = [int(np.argmin(np.abs(self.X - x))) for x in g.X]
            offs = [tuple(o) for o in g.offsets]
            if g.base is not None:
                idx, offs = [0] + idx, [tuple(g.base)] + offs
            d = np.array([[0.0, y, z] for y, z in offs]).reshape(-1, 3)
            self._tendons.append(("disks" if g.chords else "continuous", idx, d))

    def poses(self, q):
        """Node rotations ``(N, 3, 3)`` and positions ``(N, 3)`` [m]."""
        return self.model.pose(q)

    def centre_line(self, q) -> np.ndarray:
        return self.poses(q)[1]

    def tube(self, q, poses=None) -> np.ndarray:
        """Tube vertices ``(N * sides, 3)`` [m] (faces: :attr:`faces`)."""
        R, r = self.poses(q) if poses is None else poses
        v = r[:, None, :] + self.radius[:, None, None] * np.einsum("nij,sj->nsi", R, self._ring)
        return v.reshape(-1, 3)

    def tendon_paths(self, q, poses=None) -> list[np.ndarray]:
        """One polyline ``(m, 3)`` [m] per tendon, base to anchor."""
        R, r = self.poses(q) if poses is None else poses
        out = []
        for kind, idx, d in self._tendons:
            if kind == "disks":
                base = d[0]   # the base plate at X = 0 is the clamped frame: R = I, r = 0
                pts = [base] + [r[i] + R[i] @ di for i, di in zip(idx[1:], d[1:], strict=True)]
                out.append(np.array(pts))
            else:
                out.append(np.array([r[i] + R[i] @ di for i, di in zip(idx, d, strict=True)]))
        return out


def segments(points: np.ndarray) -> np.ndarray:
    """A polyline ``(m, 3)`` as line segments ``(m - 1, 2, 3)``."""
    p = np.asarray(points, dtype=float)
    return np.stack([p[:-1], p[1:]], axis=1)
