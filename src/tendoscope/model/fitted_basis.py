"""Fitted (snapshot/POD) strain bases read from a basis file (issue 8).

A basis file is JSON written by ``tendoscope basis fit``
(:func:`tendoscope.simulation.basis_fit.fit_pod_basis`)::

    {"format": "tendoscope-basis", "version": 1,
     "robot": "prototype", "L_m": 0.25,
     "breaks_m": [0, ..., L],            # section joints: the strain may jump there
     "X_m": [...],                       # grid [m], section by section, both ends of every
                                         #   section included (a joint appears twice)
     "segments": [[0, 41], [41, 82], ...],  # index range of each section in X_m
     "modes": [[[...], ... 6 rows], ...],   # per mode, 6 strain rows on X_m, per unit q:
                                         #   [1/m] for k_x, k_y, k_z, [-] for e_x, g_y, g_z
     "energy_fraction": [...],           # strain energy captured by each mode
     "labels": ["pod1", ...], "source": {...}}   # how it was made (reference basis, loads)

``Phi(X)`` is the piecewise-linear interpolation of the mode values inside the section that
contains ``X``; the model puts its Gauss points per section, as for ``sections=`` bases.
The coordinates are dimensionless (``-``): ``q_k = 1`` is the largest amplitude of mode
``k`` over the snapshots it was fitted to.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError

FORMAT = "tendoscope-basis"
VERSION = 1

FITTED_N_GAUSS = 12
"""Default Gauss points per section of a fitted basis (its modes are smooth inside a section
but not polynomial: they follow the compliance profile)."""


@dataclass(frozen=True, eq=False)
class FittedBasis:
    """A strain basis of ``ndof`` fitted modes on a grid (see the module notes)."""

    X: np.ndarray                 # (nX,) [m]
    segments: tuple               # ((start, stop), ...) per section
    modes: np.ndarray             # (ndof, 6, nX)
    breaks_m: np.ndarray          # (n_sections + 1,) [m]
    L: float
    energy_fraction: np.ndarray
    robot_name: str = ""
    path: str = ""
    source: dict = field(default_factory=dict)
    gauss_per_section: int = FITTED_N_GAUSS   # default Gauss points per section (not stored)

    # ------------------------------------------------------------------ file

    @classmethod
    def load(cls, path) -> FittedBasis:
        """Read a basis file; :class:`InputError` naming the field for anything malformed."""
        p = str(path)
        try:
            with open(p, encoding="utf-8") as f:
                d = json.load(f)
        except OSError as e:
            raise InputError("basis", p, f"a readable basis file ({e.strerror})") from None
        except json.JSONDecodeError as e:
            raise InputError("basis", p, f"a JSON basis file (line {e.lineno}: {e.msg})") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise InputError("basis.format", d.get("format") if isinstance(d, dict) else d, f"'{FORMAT}'")
        if d.get("version") != VERSION:
            raise InputError("basis.version", d.get("version"), f"{VERSION}")
        try:
            X = np.asarray(d["X_m"], dtype=float)
            modes = np.asarray(d["modes"], dtype=float)
            segs = tuple((int(a), int(b)) for a, b in d["segments"])
            br = np.asarray(d["breaks_m"], dtype=float)
            L = float(d["L_m"])
            ef = np.asarray(d.get("energy_fraction", [np.nan] * len(modes)), dtype=float)
        except (KeyError, TypeError, ValueError) as e:
            raise InputError("basis", p, f"a complete basis file (missing or bad field: {e})") from None
        return cls._checked(X, segs, modes, br, L, ef, str(d.get("robot", "")), p, d.get("source", {}))

    @classmethod
    def _checked(cls, X, segs, modes, br, L, ef, robot_name, path, source):
        if not (np.isfinite(L) and L > 0):
            raise InputError("basis.L_m", L, "a rod length > 0 [m]")
        if X.ndim != 1 or X.size < 2 or not np.all(np.isfinite(X)):
            raise InputError("basis.X_m", X.shape, "a finite grid of >= 2 arc lengths [m]")
        if modes.ndim != 3 or modes.shape[1] != 6 or modes.shape[2] != X.size or modes.shape[0] < 1:
            raise InputError("basis.modes", modes.shape, f"(ndof >= 1, 6, {X.size}) mode values")
        if not np.all(np.isfinite(modes)):
            raise InputError("basis.modes", "non-finite values", "finite mode values")
        if br.ndim != 1 or len(br) != len(segs) + 1 or abs(br[0]) > 1e-12 or abs(br[-1] - L) > 1e-9 * L \
                or np.any(np.diff(br) <= 0):
            raise InputError("basis.breaks_m", br.tolist(), f"increasing joints from 0 to L = {L} m, one more than segments")
        for j, (a, b) in enumerate(segs):
            if not (0 <= a < b - 1 < X.size) or b > X.size:
                raise InputError(f"basis.segments[{j}]", (a, b), f"an index range of >= 2 points in 0..{X.size}")
            x = X[a:b]
            if np.any(np.diff(x) <= 0) or abs(x[0] - br[j]) > 1e-9 * L or abs(x[-1] - br[j + 1]) > 1e-9 * L:
                raise InputError(f"basis.segments[{j}]", (a, b), "an increasing grid spanning its section")
        return cls(X, segs, modes, br, L, ef, robot_name, path, dict(source))

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION,
                "description": "tendoscope fitted strain basis: mode values per unit q on X_m "
                               "(rows k_x, k_y, k_z [1/m], e_x, g_y, g_z [-]); see "
                               "tendoscope.model.fitted_basis",
                "robot": self.robot_name, "L_m": self.L, "breaks_m": self.breaks_m.tolist(),
                "X_m": self.X.tolist(), "segments": [list(s) for s in self.segments],
                "labels": self.labels(), "energy_fraction": self.energy_fraction.tolist(),
                "modes": self.modes.tolist(), "source": self.source}

    def save(self, path) -> str:
        """Write the basis file atomically (the directory must exist)."""
        from tendoscope.fileio import atomic_write

        text = json.dumps(self.to_dict(), indent=None, separators=(",", ":"))

        def write(tmp):
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(text + "\n")

        return atomic_write(path, write)

    # ------------------------------------------------------------------ basis interface

    needs_robot = True

    def bind(self, robot) -> FittedBasis:
        if abs(robot.rod.L - self.L) > 1e-9 * self.L:
            raise InputError("basis.L_m", self.L, f"the robot's rod length L = {robot.rod.L} m "
                             f"(this basis was fitted for {self.robot_name or 'another robot'})")
        return self

    @property
    def ndof(self) -> int:
        return int(self.modes.shape[0])

    @property
    def spec(self) -> str:
        return self.path or self.source.get("spec") or f"fitted:{self.ndof}"

    @property
    def max_degree(self) -> int:
        return FITTED_N_GAUSS - 6

    @property
    def n_sections(self) -> int:
        return len(self.segments)

    def default_n_gauss(self) -> int:
        return self.gauss_per_section

    def breaks(self, L: float) -> np.ndarray:
        return self.breaks_m.copy()

    def quadrature(self, L: float, n: int):
        from tendoscope.model.quadrature import section_quadrature

        return section_quadrature(self.breaks_m, n)

    def labels(self) -> list[str]:
        return [f"pod{k + 1}" for k in range(self.ndof)]

    def units(self) -> list[str]:
        return ["-"] * self.ndof

    def evaluate(self, X, L: float) -> np.ndarray:
        """``Phi(X)`` (len(X), 6, ndof) at arc lengths ``X`` [m] (right-hand section at a joint)."""
        X = np.atleast_1d(np.asarray(X, dtype=float))
        b = self.breaks_m
        sec = np.clip(np.searchsorted(b, X, side="right") - 1, 0, len(self.segments) - 1)
        out = np.zeros((X.size, 6, self.ndof))
        for j, (a0, b0) in enumerate(self.segments):
            k = np.nonzero(sec == j)[0]
            if k.size == 0:
                continue
            xs = self.X[a0:b0]
            idx = np.clip(np.searchsorted(xs, X[k], side="right") - 1, 0, len(xs) - 2)
            t = np.clip((X[k] - xs[idx]) / (xs[idx + 1] - xs[idx]), 0.0, 1.0)
            m0 = self.modes[:, :, a0 + idx]      # (ndof, 6, nk)
            m1 = self.modes[:, :, a0 + idx + 1]
            out[k] = np.transpose(m0 * (1 - t) + m1 * t, (2, 1, 0))
        return out
