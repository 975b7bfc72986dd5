"""Fitted strain bases by energy-weighted POD of static strain snapshots (issue 8).

:func:`fit_pod_basis` solves the statics of a converged reference model
(:func:`tendoscope.setups.bases.reference_basis`) over the actuation envelope -- loading
rays from zero to ``max_tension`` over the whole envelope (every tendon subset pulled
equally, every pair at 1 : 1/2 and a few seeded random directions, :func:`loading_rays`),
with load continuation along every ray from the gravity-only equilibrium -- and
collects the strain deviations ``xi(X) - xi_star`` on a fine grid per section.

POD with the strain-energy inner product ``<a, b> = int a(X)^T K_s(X) b(X) dX``,
``K_s = diag(G J, E I, E I, E A, G A, G A)``: with trapezoid weights ``w`` on the grid and
``W = sqrt(w K_s)``, the SVD ``W S = U Sigma V^T`` of the weighted snapshot matrix gives the
modes ``phi_k = W^-1 U_k``, orthonormal in that inner product, and the strain energy they
capture ``Sigma_k^2 / sum Sigma^2``. Each mode is then scaled so that its largest snapshot
coefficient is 1 (dimensionless ``q``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from tendoscope.errors import InputError, check_finite
from tendoscope.model.basis import POD_SPEC_PREFIX, XI_STAR, is_pod_spec
from tendoscope.model.fitted_basis import FittedBasis
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups.bases import (
    POD_ALL_SUBSETS_MAX,
    POD_GRID_PER_SECTION,
    POD_GRID_SINGLE,
    POD_LEVELS,
    POD_RANDOM_RAYS,
    POD_RUNTIME_GAUSS_PER_SECTION,
    POD_RUNTIME_MAX_TENSION,
    POD_SAMPLING,
    POD_SAMPLINGS,
    pod_runtime_levels,
    pod_runtime_reference,
    reference_basis,
)
from tendoscope.simulation.statics import solve_statics


def loading_rays(n_tendons: int, seed: int = 0, sampling: str = POD_SAMPLING) -> np.ndarray:
    """Unit-max tension directions (n_rays, n_tendons) of the POD snapshot envelope.

    ``sampling`` (:data:`~tendoscope.setups.bases.POD_SAMPLINGS`): ``"envelope"`` (the
    default) -- every non-empty subset of tendons pulled equally (for more than
    :data:`~tendoscope.setups.bases.POD_ALL_SUBSETS_MAX` tendons the subsets of one, two,
    all but one and all tendons), every ordered pair at the ratio 1 : 1/2, and
    :data:`~tendoscope.setups.bases.POD_RANDOM_RAYS` seeded random directions;
    ``"rays"`` (the sampling before issue 19) -- each tendon alone, each pair equally and
    the random directions."""
    import itertools

    if sampling not in POD_SAMPLINGS:
        raise InputError("sampling", sampling, "one of " + ", ".join(POD_SAMPLINGS))
    n = int(n_tendons)
    eye = np.eye(n)
    rays = []
    if sampling == "rays":
        rays = list(eye) + [eye[i] + eye[j] for i in range(n) for j in range(i + 1, n)]
    else:
        sizes = range(1, n + 1) if n <= POD_ALL_SUBSETS_MAX else sorted({1, 2, n - 1, n})
        for k in sizes:
            for sub in itertools.combinations(range(n), k):
                rays.append(eye[list(sub)].sum(axis=0))
        for i in range(n):
            for j in range(n):
                if i != j:
                    rays.append(eye[i] + 0.5 * eye[j])
    if n > 1:
        rng = np.random.default_rng(seed)
        for _ in range(POD_RANDOM_RAYS):
            v = rng.uniform(0.0, 1.0, n)
            rays.append(v / v.max())
    return np.array(rays)


def strain_snapshots(robot, max_tension: float, gravity=(0.0, 0.0, 0.0), reference: str | None = None,
                     levels: int = POD_LEVELS, progress=None, sampling: str = POD_SAMPLING):
    """``(X, segments, breaks, S, model)``: grid [m], section index ranges, joints [m] and the
    snapshot matrix ``S`` (6 * len(X), n_snapshots) of strain deviations from the reference
    model's equilibria over the envelope (see the module notes)."""
    check_finite("max_tension", max_tension, positive=True, unit="N")
    if robot.n_tendons < 1:
        raise InputError("robot", robot.name, "a robot with at least one tendon")
    spec = reference if reference is not None else reference_basis(robot, gravity)
    model = GVSModel(robot, spec, Loads(gravity=tuple(gravity)))
    L = robot.rod.L
    br = model.basis.breaks(L)
    per = POD_GRID_SINGLE if len(br) == 2 else POD_GRID_PER_SECTION
    Xs, segs, Xeval = [], [], []
    for a, b in zip(br[:-1], br[1:], strict=True):
        x = np.linspace(a, b, per)
        xe = x.copy()
        xe[-1] = b - 1e-9 * L       # left limit at the section's right end
        segs.append((len(np.concatenate(Xs)) if Xs else 0, (len(np.concatenate(Xs)) if Xs else 0) + per))
        Xs.append(x)
        Xeval.append(xe)
    X = np.concatenate(Xs)
    Xe = np.concatenate(Xeval)
    rays = loading_rays(robot.n_tendons, sampling=sampling)
    total = len(rays) * (levels - 1) + 1
    res = solve_statics(model, np.zeros(robot.n_tendons))      # the gravity-only equilibrium, once
    if not res.converged:
        raise InputError("gravity", tuple(gravity), "a gravity whose statics converge")
    q_g = res.q
    snaps = [(model.strain(q_g, Xe) - XI_STAR).T.ravel()]        # rows: 6 strains x grid
    done = 1
    for ray in rays:
        q = q_g
        for lev in np.linspace(0.0, 1.0, levels)[1:]:
            res = solve_statics(model, -max_tension * lev * ray, q0=q)
            if not res.converged:
                raise InputError("max_tension", max_tension, "a tension range whose statics converge "
                                 f"(failed at {max_tension * lev * ray} N)")
            q = res.q
            snaps.append((model.strain(q, Xe) - XI_STAR).T.ravel())
            done += 1
            if progress is not None:
                progress(done / total)
    return X, tuple(segs), br, np.array(snaps).T, model


def fit_pod_basis(robot, ndof: int, max_tension: float, gravity=(0.0, 0.0, 0.0),
                  reference: str | None = None, progress=None, levels: int = POD_LEVELS,
                  sampling: str = POD_SAMPLING) -> FittedBasis:
    """Energy-weighted POD basis of ``ndof`` modes for ``robot`` (see the module notes), from
    ``levels`` tension levels per loading ray up to ``max_tension`` [N] under ``gravity``
    [m/s^2] (spatial frame)."""
    if isinstance(ndof, bool) or not isinstance(ndof, int | np.integer) or not 1 <= ndof <= 60:
        raise InputError("dof", ndof, "an integer number of modes in 1..60")
    if isinstance(levels, bool) or not isinstance(levels, int | np.integer) or not 2 <= levels <= 100:
        raise InputError("levels", levels, "an integer number of tension levels in 2..100")
    X, segs, br, S, model = strain_snapshots(robot, max_tension, gravity, reference, levels=levels,
                                             progress=progress, sampling=sampling)
    rod = robot.rod
    r = np.asarray(rod.r(X), dtype=float)
    A, I = np.pi * r**2, np.pi * r**4 / 4
    Ks = np.stack([rod.G * 2 * I, rod.E * I, rod.E * I, rod.E * A, rod.G * A, rod.G * A])  # (6, nX)
    w = np.zeros(X.size)
    for a, b in segs:
        h = np.diff(X[a:b])
        w[a:b - 1] += 0.5 * h
        w[a + 1:b] += 0.5 * h
    Wt = np.sqrt(Ks * w[None, :]).ravel()                 # (6 nX,)
    U, sig, Vt = np.linalg.svd(Wt[:, None] * S, full_matrices=False)
    rank = int(np.sum(sig > sig[0] * 1e-12)) if sig.size and sig[0] > 0 else 0
    if ndof > rank:
        raise InputError("dof", ndof, f"at most {rank} modes (the rank of the {S.shape[1]} snapshots)")
    energy = sig**2 / np.sum(sig**2)
    modes = U[:, :ndof] / Wt[:, None]                     # orthonormal in the energy product
    coef = sig[:ndof, None] * Vt[:ndof]                   # snapshot coefficients
    scale = np.max(np.abs(coef), axis=1)
    sign = np.sign(coef[np.arange(ndof), np.argmax(np.abs(coef), axis=1)])
    modes = modes * (scale * sign)[None, :]
    modes = modes.T.reshape(ndof, 6, X.size)
    source = {"reference_basis": model.basis.spec, "max_tension_N": float(max_tension),
              "gravity_m_s2": [float(g) for g in gravity], "snapshots": int(S.shape[1]),
              "levels": int(levels), "sampling": sampling,
              "energy_fraction_all": [float(e) for e in energy[:max(ndof, 12)]],
              "inner_product": "int xi^T K_s xi dX, K_s = diag(GJ, EI, EI, EA, GA, GA)"}
    return FittedBasis._checked(X, segs, modes, np.asarray(br, float), float(rod.L), energy[:ndof],
                                robot.name, "", source)


# --------------------------------------------------------------------------- run-time POD specs


@dataclass(frozen=True)
class PodSpec:
    """A parsed ``pod:dof=N[,T=TMAX]`` basis spec (fitted at run time, see
    :func:`resolve_basis`): ``dof`` modes, tension envelope 0..``max_tension`` [N]."""

    dof: int
    max_tension: float = POD_RUNTIME_MAX_TENSION

    @property
    def spec(self) -> str:
        return f"{POD_SPEC_PREFIX}:dof={self.dof},T={self.max_tension:g}"


def parse_pod_spec(spec: str) -> PodSpec:
    """Parse ``pod:dof=N[,T=TMAX]`` (N in 1..12 modes, TMAX [N] > 0); one-line
    :class:`InputError` naming the part otherwise."""
    from tendoscope.parsing import parse_float, parse_int

    if not is_pod_spec(spec):
        raise InputError("basis", spec, f"'{POD_SPEC_PREFIX}:dof=N[,T=TMAX]'")
    body = spec.strip().split(":", 1)[1] if ":" in spec else ""
    vals = {}
    for item in body.split(","):
        item = item.strip()
        if not item:
            continue
        k, sep, v = (p.strip() for p in item.partition("="))
        if not sep or k not in ("dof", "T") or k in vals:
            raise InputError("basis", item, "pod:dof=N[,T=TMAX] (each key once)")
        vals[k] = v
    if "dof" not in vals:
        raise InputError("basis", spec, "pod:dof=N[,T=TMAX] (dof is required)")
    try:
        dof = parse_int(vals["dof"])
    except ValueError:
        raise InputError("basis.dof", vals["dof"], "an integer number of modes in 1..12") from None
    if not 1 <= dof <= 12:
        raise InputError("basis.dof", dof, "a number of modes in 1..12")
    try:
        T = parse_float(vals["T"]) if "T" in vals else POD_RUNTIME_MAX_TENSION
    except ValueError:
        raise InputError("basis.T", vals["T"], "a tension [N] > 0") from None
    check_finite("basis.T", T, positive=True, unit="N")
    return PodSpec(dof, float(T))


_POD_CACHE: dict = {}
_POD_CACHE_SIZE = 8


def resolve_basis(basis, robot, gravity=(0.0, 0.0, 0.0), progress=None, sampling: str = POD_SAMPLING):
    """The strain basis to build a model of ``robot`` with: a run-time POD spec (``pod:...``
    string or :class:`PodSpec`) is fitted here (:func:`fit_pod_basis` with the run-time
    reference, levels and envelope of :mod:`tendoscope.setups.bases`, under ``gravity``
    [m/s^2]) and kept for the process, so the same robot, spec and gravity are fitted
    once; anything else is returned unchanged. ``sampling``: the loading directions
    (:func:`loading_rays`; studies only)."""
    if is_pod_spec(basis):
        basis = parse_pod_spec(basis)
    if not isinstance(basis, PodSpec):
        return basis
    g = tuple(float(x) for x in gravity)
    try:
        key = (robot, basis, g, sampling)
        hash(key)
    except TypeError:      # a robot with an unhashable radius function: no caching
        key = None
    if key is not None and key in _POD_CACHE:
        return _POD_CACHE[key]
    try:
        fb = fit_pod_basis(robot, basis.dof, basis.max_tension, g, reference=pod_runtime_reference(robot, g),
                           levels=pod_runtime_levels(robot), progress=progress, sampling=sampling)
    except InputError as e:
        raise InputError("basis", basis.spec, f"a POD basis whose fit works ({e})") from None
    extra = {}
    if fb.n_sections > 1:     # per-disk cubic modes: few points per interval suffice
        extra["gauss_per_section"] = POD_RUNTIME_GAUSS_PER_SECTION
    fb = dataclasses.replace(fb, source={**fb.source, "spec": basis.spec}, **extra)
    if key is not None:
        if len(_POD_CACHE) >= _POD_CACHE_SIZE:
            _POD_CACHE.pop(next(iter(_POD_CACHE)))
        _POD_CACHE[key] = fb
    return fb
