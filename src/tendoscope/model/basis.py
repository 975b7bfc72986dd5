"""Strain bases ``xi(X) = Phi(X) q + xi_star`` (paper eq. 6).

Strain order (angular first): ``[k_x (torsion), k_y, k_z (bending), e_x (elongation),
g_y, g_z (shear)]``; mode names ``tx, ky, kz, ex, sy, sz``.

Units of ``q``: the angular rows of ``Phi`` are scaled by ``1/L`` (as SoRoSim does), so the
constant-curvature coordinate of a bending mode is the bending angle in radians
(``q = kappa L``) and linear coordinates are dimensionless strains. The observer weights
``Q``, ``R`` refer to these units.

Columns are ordered by strain mode (tx, ky, kz, ex, sy, sz), then by section, then by
degree; a mode of degree ``d`` adds ``d + 1`` DoF per section.

Families beyond polynomials in ``X`` (issue 8; derivation and study in ``docs/bases.md``):

- ``compliance:`` each mode's polynomials times that mode's section-compliance profile
  ``w_i(X) = c_i(X) / mean_[0,L](c_i)``, ``c_i = 1 / (section stiffness of mode i)``:
  ``1/I`` for bending and torsion, ``1/A`` for elongation and shear (for a circular section
  ``(r0/r)^4`` and ``(r0/r)^2`` up to the normalisation). Under a tendon the section moment
  is ``T d(X)`` and the axial force ``-T``, so the linear-law static strain is
  ``T d(X) / (E I(X))`` and ``-T / (E A(X))``: for a linear taper and a hole offset linear
  in ``X`` (surface routing, disks with constant clearance) degree 1 in bending and degree
  0 in elongation reproduce it exactly. The weights have unit mean, so the degree-0
  coordinate of a bending mode is still the total bending angle [rad].
- ``sections=N:`` / ``sections=disks:`` piecewise polynomials, one independent polynomial per
  section (equal sections, or the intervals between consecutive guide disks of the robot's
  disk-guided tendons); the strain may jump at a section joint, as it does at a disk. The
  model puts its Gauss points per section and a node at every joint, so neither the
  quadrature nor the Magnus recursion straddles a jump. Combine as
  ``compliance:sections=disks:ky=4,ex=2``.
- a basis file written by ``tendoscope basis fit`` (snapshot/POD modes):
  :class:`tendoscope.model.fitted_basis.FittedBasis`; :meth:`StrainBasis.parse` accepts its path.

Bases that depend on the robot (``compliance``, ``sections=disks``) are bound to it by
:meth:`StrainBasis.bind`, which :class:`~tendoscope.model.gvs.GVSModel` calls.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import numpy as np

from tendoscope.errors import InputError
from tendoscope.model.quadrature import section_quadrature  # noqa: F401  (re-exported)

MODES = ("tx", "ky", "kz", "ex", "sy", "sz")
MODE_TITLES = {
    "tx": "torsion", "ky": "bending about y", "kz": "bending about z",
    "ex": "elongation", "sy": "shear y", "sz": "shear z",
}
ANGULAR = (True, True, True, False, False, False)
XI_STAR = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
"""Rest strain of a straight rod along its local x axis [1/m, -]."""


def _three_term(s: np.ndarray, d: int, step) -> np.ndarray:
    """Polynomials ``p_0 = 1``, ``p_1 = x``, ``p_(n+1) = step(n, x, p_n, p_(n-1))`` of
    ``x = 2 s - 1`` (the abscissa shifted to [-1, 1]), n = 0..d, at ``s``."""
    x = 2.0 * s - 1.0
    out = np.empty((d + 1,) + s.shape)
    out[0] = 1.0
    if d >= 1:
        out[1] = x
    for n in range(1, d):
        out[n + 1] = step(n, x, out[n], out[n - 1])
    return out


def _legendre(s: np.ndarray, d: int) -> np.ndarray:
    """Shifted (unnormalised) Legendre polynomials ``P_n(2 s - 1)``, n = 0..d, at ``s``."""
    return _three_term(s, d, lambda n, x, p, pm: ((2 * n + 1) * x * p - n * pm) / (n + 1))


def _chebyshev(s: np.ndarray, d: int) -> np.ndarray:
    """Shifted Chebyshev polynomials of the first kind ``T_n(2 s - 1)``, n = 0..d."""
    return _three_term(s, d, lambda n, x, p, pm: 2.0 * x * p - pm)


def _monomial(s: np.ndarray, d: int) -> np.ndarray:
    """Monomials ``s^n``, n = 0..d."""
    return np.stack([s**n for n in range(d + 1)])


FAMILIES = {"legendre": _legendre, "chebyshev": _chebyshev, "monomial": _monomial}


WEIGHTINGS = ("none", "compliance")
"""Mode weightings: ``none`` (plain polynomials) or ``compliance`` (see the module notes)."""

MAX_SECTIONS = 64
"""Largest number of equal sections accepted by ``sections=N`` (a sanity bound)."""

_MEAN_POINTS = 96
"""Gauss points used to normalise a compliance weight to unit mean over [0, L]."""


@functools.lru_cache(maxsize=1)
def _mean_rule() -> tuple[np.ndarray, np.ndarray]:
    """The :data:`_MEAN_POINTS`-point Gauss-Legendre rule on [-1, 1], computed once (numpy's
    ``leggauss`` solves an eigenproblem, and a model build evaluates the profiles often)."""
    xg, wg = np.polynomial.legendre.leggauss(_MEAN_POINTS)
    xg.flags.writeable = False
    wg.flags.writeable = False
    return xg, wg


def compliance_profiles(rod, X) -> np.ndarray:
    """Section compliance of each strain mode relative to its mean over ``[0, L]``:
    array ``(len(X), 6)``, ``[1/J, 1/I, 1/I, 1/A, 1/A, 1/A]`` (polar and bending second
    moments, area of the circular section of radius ``rod.r(X)``) each divided by its
    mean along the rod. The material moduli are constant along the rod and cancel."""
    X = np.atleast_1d(np.asarray(X, dtype=float))
    xg, wg = _mean_rule()
    Xg = 0.5 * rod.L * (xg + 1.0)

    def raw(x):
        r = np.asarray(rod.r(x), dtype=float)
        return np.stack([r**-4, r**-4, r**-4, r**-2, r**-2, r**-2], axis=1)

    mean = 0.5 * wg @ raw(Xg)
    return raw(X) / mean



POD_SPEC_PREFIX = "pod"
"""Prefix of the run-time POD basis specs ``pod:dof=N[,T=TMAX]``: fitted to the robot's statics
by :func:`tendoscope.simulation.basis_fit.resolve_basis` (the model layer cannot run statics)."""


def is_pod_spec(spec) -> bool:
    """Whether ``spec`` is a run-time POD basis spec (``pod:...``)."""
    return isinstance(spec, str) and spec.strip().lower().split(":", 1)[0].strip() == POD_SPEC_PREFIX

@dataclass(frozen=True)
class StrainBasis:
    """A polynomial strain basis with an independent degree per strain mode.

    Parameters
    ----------
    degrees : tuple of 6 ints
        Degree per mode in the order ``tx, ky, kz, ex, sy, sz``; ``-1`` switches a mode
        off (its strain stays at rest).
    family : str
        ``"legendre"`` (default, as in the paper), ``"chebyshev"`` or ``"monomial"``,
        on the normalised abscissa of each section (``s = X / L`` for one section).
    weighting : str
        ``"none"`` (default) or ``"compliance"`` (polynomials times the mode's normalised
        section-compliance profile, :func:`compliance_profiles`).
    sections : int or "disks"
        ``1`` (default, one polynomial on ``[0, L]``), ``N`` equal sections, or ``"disks"``
        (the intervals between consecutive guide disks of the robot).

    Notes
    -----
    ``compliance`` and ``sections="disks"`` need the robot: :meth:`bind` returns the bound
    copy that :meth:`evaluate` uses (the model binds it at construction).
    """

    degrees: tuple[int, int, int, int, int, int]
    family: str = "legendre"
    weighting: str = "none"
    sections: int | str = 1
    _rod: object = field(default=None, compare=False, repr=False)
    _breaks: tuple | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        degs = tuple(int(d) for d in self.degrees)
        object.__setattr__(self, "degrees", degs)
        if len(degs) != 6:
            raise InputError("basis", self.degrees, "six degrees (tx, ky, kz, ex, sy, sz)")
        for m, d in zip(MODES, degs, strict=True):
            if d < -1 or d > 30:
                raise InputError(f"basis.{m}", d, "a degree in 0..30 (or -1 for off)")
        if self.family not in FAMILIES:
            raise InputError("basis.family", self.family, "one of " + ", ".join(FAMILIES))
        if self.weighting not in WEIGHTINGS:
            raise InputError("basis.weighting", self.weighting, "one of " + ", ".join(WEIGHTINGS))
        sec = self.sections
        if sec != "disks":
            if isinstance(sec, bool) or not isinstance(sec, int | np.integer) or not 1 <= sec <= MAX_SECTIONS:
                raise InputError("basis.sections", sec, f"an integer 1..{MAX_SECTIONS} or 'disks'")
            object.__setattr__(self, "sections", int(sec))
        if sum(d + 1 for d in degs) == 0:
            raise InputError("basis", self.spec, "at least one strain mode switched on (zero DoF)")

    @classmethod
    def parse(cls, spec: str):
        """Parse ``"[prefix:]...mode=degree,..."``, e.g. ``"ky=4,ex=4"``, ``"chebyshev:ky=2"``,
        ``"compliance:ky=1,ex=0"``, ``"sections=4:ky=4,ex=2"`` or
        ``"compliance:sections=disks:ky=4,ex=2"``; or the path of a fitted basis file
        (``*.json``, from ``tendoscope basis fit``), which returns a
        :class:`~tendoscope.model.fitted_basis.FittedBasis`.

        Modes: ``tx`` torsion, ``ky``/``kz`` bending about y/z, ``ex`` elongation,
        ``sy``/``sz`` shear. Modes not named are off. Prefixes: a family (``legendre``,
        ``chebyshev``, ``monomial``), ``compliance``, ``sections=N`` or ``sections=disks``.
        """
        if not isinstance(spec, str) or not spec.strip():
            raise InputError("basis", spec, "a list like 'ky=4,ex=4' (modes tx, ky, kz, ex, sy, sz)")
        body = spec.strip()
        if is_pod_spec(body):
            raise InputError("basis", spec, "a spec the model builds directly: 'pod:' bases are fitted "
                             "at run time by tendoscope.simulation.basis_fit.resolve_basis")
        if body.lower().endswith(".json"):
            from tendoscope.model.fitted_basis import FittedBasis

            return FittedBasis.load(body)
        from tendoscope.parsing import parse_int

        family, weighting, sections = "legendre", "none", 1
        *prefixes, body = (p.strip() for p in body.split(":"))
        seen = set()
        for pre in prefixes:
            key = "sections" if pre.startswith("sections") else ("family" if pre in FAMILIES else pre)
            if key in seen:
                raise InputError("basis prefix", pre, "each of family, compliance, sections given once")
            seen.add(key)
            if pre in FAMILIES:
                family = pre
            elif pre in WEIGHTINGS:
                weighting = pre
            elif pre.startswith("sections"):
                val = pre.split("=", 1)[1].strip() if "=" in pre else ""
                if val == "disks":
                    sections = "disks"
                else:
                    try:
                        sections = parse_int(val)
                    except ValueError:
                        raise InputError("basis.sections", val or pre,
                                         f"sections=N (1..{MAX_SECTIONS}) or sections=disks") from None
            else:
                raise InputError("basis family", pre, "one of " + ", ".join(FAMILIES)
                                 + ", compliance, sections=N, sections=disks, or a basis .json file")
        degs = [-1] * 6
        for item in body.split(","):
            item = item.strip()
            if not item:   # 'ky=2,,' or a trailing comma: a typo, not a mode list
                raise InputError("basis", spec, "mode=degree items separated by single commas, e.g. ky=2,ex=0")
            if "=" not in item:
                raise InputError("basis", item, "mode=degree, e.g. ky=2")
            m, d = (p.strip() for p in item.split("=", 1))
            if m not in MODES:
                raise InputError("basis mode", m, "one of tx, ky, kz, ex, sy, sz")
            try:
                di = parse_int(d)
            except ValueError:
                raise InputError(f"basis.{m}", d, "an integer polynomial degree >= 0") from None
            if di < 0:
                raise InputError(f"basis.{m}", di, "an integer polynomial degree >= 0")
            if degs[MODES.index(m)] != -1:
                raise InputError("basis", m, "each mode named once")
            degs[MODES.index(m)] = di
        return cls(tuple(degs), family, weighting, sections)

    # ------------------------------------------------------------------ binding

    @property
    def needs_robot(self) -> bool:
        return self.weighting != "none" or self.sections == "disks"

    def bind(self, robot) -> StrainBasis:
        """The copy of this basis bound to ``robot`` (its rod profile and disk positions)."""
        breaks = None
        if self.sections == "disks":
            from tendoscope.model.tendon_kinds import kind_of

            L = robot.rod.L
            X = sorted({x for t in robot.tendons for x in kind_of(t).disk_positions(t)})
            if not X:
                raise InputError("basis.sections", "disks", "a robot with disk-guided tendons "
                                 "(or sections=N for N equal sections)")
            inner = [x for x in X if 1e-9 * L < x < L * (1 - 1e-9)]
            breaks = tuple([0.0] + inner + [L])
        return replace(self, _rod=robot.rod, _breaks=breaks)

    def _need_bound(self):
        if self.needs_robot and self._rod is None:
            raise InputError("basis", self.spec, "a basis bound to a robot (GVSModel(robot, basis) binds it)")

    @property
    def n_sections(self) -> int:
        if self.sections == "disks":
            return len(self._breaks) - 1 if self._breaks is not None else 1
        return int(self.sections)

    def breaks(self, L: float) -> np.ndarray:
        """Section boundaries ``[0, ..., L]`` [m]."""
        if self.sections == "disks":
            self._need_bound()
            return np.array(self._breaks, dtype=float)
        return np.linspace(0.0, L, int(self.sections) + 1)

    def default_n_gauss(self) -> int:
        """Default Gauss points per section: ``max(8, max_degree + 6)``; twice as many with the
        compliance weighting (its weights vary by a factor ``(r_base/r_tip)^4``, not a
        polynomial)."""
        n = max(8, self.max_degree + 6)
        return 2 * n if self.weighting == "compliance" else n

    def quadrature(self, L: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Legendre points [m] and weights [m], ``n`` per section."""
        return section_quadrature(self.breaks(L), n)

    # ------------------------------------------------------------------ description

    @property
    def ndof(self) -> int:
        return self.n_sections * sum(d + 1 for d in self.degrees)

    @property
    def spec(self) -> str:
        body = ",".join(f"{m}={d}" for m, d in zip(MODES, self.degrees, strict=True) if d >= 0)
        pre = [] if self.weighting == "none" else [self.weighting]
        if self.family != "legendre":
            pre.append(self.family)
        if self.sections != 1:
            pre.append(f"sections={self.sections}")
        return ":".join(pre + [body])

    @property
    def max_degree(self) -> int:
        return max(self.degrees)

    def labels(self) -> list[str]:
        """Names of the generalised coordinates, e.g. ``["ky0", "ky1", "ex0"]`` (with a
        section suffix ``"ky0.s2"`` for several sections)."""
        ns = self.n_sections
        sfx = [""] if ns == 1 else [f".s{j + 1}" for j in range(ns)]
        return [f"{m}{j}{s}" for m, d in zip(MODES, self.degrees, strict=True)
                for s in sfx for j in range(d + 1)]

    def units(self) -> list[str]:
        """Unit of each coordinate: ``rad`` for angular modes, ``-`` for linear ones."""
        return [("rad" if ANGULAR[i] else "-") for i, d in enumerate(self.degrees)
                for _ in range(self.n_sections * (d + 1))]

    def evaluate(self, X, L: float) -> np.ndarray:
        """``Phi(X)`` at arc lengths ``X`` [m]: array of shape ``(len(X), 6, ndof)``. At a
        section joint the section to its right is used (the last section at ``X = L``)."""
        self._need_bound()
        X = np.atleast_1d(np.asarray(X, dtype=float))
        b = self.breaks(L)
        ns = len(b) - 1
        sec = np.clip(np.searchsorted(b, X, side="right") - 1, 0, ns - 1)
        s = (X - b[sec]) / (b[sec + 1] - b[sec])
        fam = FAMILIES[self.family]
        w = compliance_profiles(self._rod, X) if self.weighting == "compliance" else np.ones((X.size, 6))
        out = np.zeros((X.size, 6, self.ndof))
        col = 0
        rows = np.arange(X.size)
        for i, d in enumerate(self.degrees):
            if d < 0:
                continue
            vals = fam(s, d).T * (w[:, i] * (1.0 / L if ANGULAR[i] else 1.0))[:, None]  # (N, d+1)
            for j in range(d + 1):
                out[rows, i, col + sec * (d + 1) + j] = vals[:, j]
            col += ns * (d + 1)
        return out
