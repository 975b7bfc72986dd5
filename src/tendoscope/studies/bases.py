"""The strain-basis convergence and accuracy study (issue 8; ``docs/bases.md``,
``benchmarks/bench_bases.py``).

Static part: tip error against DoF for each basis family, against the converged reference
basis of :mod:`tendoscope.setups.bases`, at the study tensions with gravity. Every
equilibrium follows the same load path (continuation from the straight rod in
:data:`STEP_N` increments), because a full-load Newton solve can land on another branch
of the disk-tendon statics at 7 N.
"""

from __future__ import annotations

import numpy as np

from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.setups.bases import reference_basis
from tendoscope.simulation.statics import solve_statics

TENSIONS_N = (0.0, 1.0, 3.0, 7.0)
"""Study tensions [N] (issue 8)."""
STEP_N = 0.5
"""Load-continuation increment [N] of every study equilibrium."""
GRAVITY = (0.0, 0.0, -9.81)
"""Gravity of the study [m/s^2] (the prototype set-up: rod horizontal, tendon 1 on top)."""
DIRECTION_3T = (1.0, 0.5, 0.0)
"""Tension direction of the three-tendon robot (tendon k gets ``T * DIRECTION_3T[k]``):
tendon 1 and half of tendon 2, so the rod bends out of the plane of gravity."""

_PLANAR = ["ky=0", "ky=1", "ky=1,ex=0", "ky=2,ex=0", "ky=3,ex=0", "ky=3,ex=1", "ky=4,ex=1",
           "ky=5,ex=1", "ky=5,ex=2", "ky=6,ex=2", "ky=7,ex=2", "ky=7,ex=3"]
"""Planar polynomial specs with 1..12 DoF (bending about y, elongation)."""
_SPATIAL = ["ky=0,kz=0", "ky=0,kz=0,ex=0", "ky=1,kz=1", "ky=1,kz=1,ex=0", "ky=1,kz=1,ex=1",
            "ky=2,kz=2,ex=0", "ky=2,kz=2,ex=1", "ky=3,kz=3,ex=0", "ky=3,kz=3,ex=1",
            "ky=4,kz=4,ex=0", "ky=4,kz=4,ex=1"]
"""Polynomial specs with 2..12 DoF bending both ways (three tendons)."""


def family_specs(robot_name: str) -> dict[str, list[str]]:
    """Basis specs per family for the study robot: ``legendre``, ``compliance``,
    ``sections=2`` and ``compliance:sections=2`` (two equal sections) and, for disk robots,
    ``sections=disks`` (10 or more DoF only)."""
    robot = preset(robot_name)
    planar = robot.n_tendons == 1
    body = _PLANAR if planar else _SPATIAL
    sec2 = (["ky=0", "ky=0,ex=0", "ky=1,ex=0", "ky=2,ex=0", "ky=3,ex=0", "ky=4,ex=0"] if planar
            else ["ky=0,kz=0", "ky=0,kz=0,ex=0", "ky=1,kz=1,ex=0"])
    out = {"legendre": list(body), "compliance": [f"compliance:{b}" for b in body],
           "sections=2": [f"sections=2:{b}" for b in sec2],
           "compliance:sections=2": [f"compliance:sections=2:{b}" for b in sec2]}
    if robot_name == "prototype":
        out["sections=disks"] = ["sections=disks:ky=0"]
    return out


def tension_vector(robot, T: float) -> np.ndarray:
    """Tensions [N] of the study load ``T``: tendon 1 alone for one tendon, ``T *
    DIRECTION_3T`` for three."""
    if robot.n_tendons == 1:
        return np.array([T])
    d = np.zeros(robot.n_tendons)
    d[:3] = DIRECTION_3T[:robot.n_tendons]
    return T * d


def tip_path(robot, basis, tensions=TENSIONS_N, gravity=GRAVITY) -> dict[float, np.ndarray]:
    """Tip positions [m] (spatial frame) at ``tensions`` [N] along the study load path."""
    m = GVSModel(robot, basis, Loads(gravity=tuple(gravity)))
    q = solve_statics(m, np.zeros(m.n_a), raise_on_fail=True).q
    out, T = {}, 0.0
    for target in sorted(tensions):
        while T < target - 1e-12:
            T = min(target, T + STEP_N)
            q = solve_statics(m, -tension_vector(robot, T), q0=q, raise_on_fail=True).q
        out[float(target)] = m.tip(q)[0]
    return out


def static_study(robot_name: str, fitted=None, tensions=TENSIONS_N, log=None) -> dict:
    """Tip error [m] against DoF per family for ``robot_name`` (see the module notes).

    ``fitted``: an optional :class:`~tendoscope.model.fitted_basis.FittedBasis` with 12 (or
    more) modes; its leading 1..12 modes make the ``fitted`` family. Returns ``{"reference":
    spec, "tensions_N": [...], "families": {family: [{"spec", "dof", "tip_error_m": [per
    tension], "max_tip_error_m"}]}}``."""
    import dataclasses

    robot = preset(robot_name)
    ref_spec = reference_basis(robot, GRAVITY)
    ref = tip_path(robot, ref_spec, tensions)
    fams = family_specs(robot_name)
    res = {"robot": robot_name, "reference": ref_spec, "tensions_N": list(tensions),
           "reference_tip_m": {str(k): v.tolist() for k, v in ref.items()}, "families": {}}
    items = [(f, s) for f, specs in fams.items() for s in specs]
    if fitted is not None:
        for k in range(1, min(12, fitted.ndof) + 1):
            items.append(("fitted", dataclasses.replace(fitted, modes=fitted.modes[:k],
                                                        energy_fraction=fitted.energy_fraction[:k],
                                                        path=f"fitted:{k}")))
    for fam, spec in items:
        try:
            tips = tip_path(robot, spec, tensions)
            err = [float(np.linalg.norm(tips[float(T)] - ref[float(T)])) for T in tensions]
        except Exception as e:  # a basis too poor to converge at 7 N is a result, not a crash
            err = [float("nan")] * len(tensions)
            if log:
                log(f"  {spec}: {e}")
        m = GVSModel(robot, spec)
        row = {"spec": m.basis.spec, "dof": m.n, "tip_error_m": err, "max_tip_error_m": float(np.max(err))}
        res["families"].setdefault(fam, []).append(row)
        if log:
            log(f"{robot_name:14s} {fam:22s} {row['spec']:34s} {m.n:3d} DoF  "
                + "  ".join(f"{1e3 * e:7.2f}" for e in err) + " mm")
    return res


def fewest_dof_within(study: dict, limit_m: float, families=None) -> dict | None:
    """The row with the fewest DoF (then the smallest error) whose worst tip error over the
    study tensions is at most ``limit_m`` [m], among ``families`` (default all)."""
    best = None
    for fam, rows in study["families"].items():
        if families is not None and fam not in families:
            continue
        for r in rows:
            e = r["max_tip_error_m"]
            if np.isfinite(e) and e <= limit_m:
                key = (r["dof"], e)
                if best is None or key < best[0]:
                    best = (key, dict(r, family=fam))
    return None if best is None else best[1]


# --------------------------------------------------------------------------- loading envelope

ENVELOPE_LEVELS = (0.25, 0.5, 0.75, 1.0)
"""Fractions of the envelope's top tension at which the envelope study compares tips (each
ray followed by continuation through these levels from the gravity-only equilibrium)."""
ENVELOPE_RANDOM_RAYS = 12
"""Seeded random directions added to the envelope study's grid (seed
:data:`ENVELOPE_SEED`: different from the fit's directions)."""
ENVELOPE_SEED = 12345


def envelope_test_rays(n_tendons: int, grid: int = 4, random_rays: int = ENVELOPE_RANDOM_RAYS,
                       seed: int = ENVELOPE_SEED) -> np.ndarray:
    """Test directions of the envelope study (n_rays, n_tendons), each with largest
    component 1: every point of the grid ``{0, 1/(grid-1), ..., 1}^n`` with largest
    component 1 (all tendon subsets, equal and unequal ratios), plus ``random_rays`` seeded
    random ones."""
    import itertools

    vals = np.linspace(0.0, 1.0, grid)
    rays = [np.array(v) for v in itertools.product(vals, repeat=n_tendons) if max(v) == 1.0]
    rng = np.random.default_rng(seed)
    for _ in range(random_rays):
        v = rng.uniform(0.0, 1.0, n_tendons)
        rays.append(v / v.max())
    return np.array(rays)


def envelope_tips(robot, basis, rays, max_tension: float, gravity, levels=ENVELOPE_LEVELS,
                  log=None) -> np.ndarray:
    """Tip positions [m] (n_rays, n_levels, 3) of ``robot`` with ``basis`` under
    ``gravity`` [m/s^2] at tensions ``max_tension * level * ray`` [N], each ray followed by
    continuation through ``levels`` from the gravity-only equilibrium; NaN where a solve
    fails (a result, not a crash)."""
    m = GVSModel(robot, basis, Loads(gravity=tuple(gravity)))
    q_g = solve_statics(m, np.zeros(m.n_a), raise_on_fail=True).q
    out = np.full((len(rays), len(levels), 3), np.nan)
    for i, ray in enumerate(rays):
        q = q_g
        for j, lev in enumerate(levels):
            res = solve_statics(m, -max_tension * lev * np.asarray(ray, float), q0=q)
            if not res.converged:
                break
            q = res.q
            out[i, j] = m.tip(q)[0]
        if log:
            log(i + 1, len(rays))
    return out


def envelope_errors(tips, ref_tips) -> dict:
    """Worst-case and mean tip error [m] of ``tips`` against ``ref_tips`` (both from
    :func:`envelope_tips`), and the ray/level index of the worst case (a failed solve
    counts as an infinite error)."""
    e = np.linalg.norm(np.asarray(tips) - np.asarray(ref_tips), axis=2)
    e = np.where(np.isfinite(e), e, np.inf)
    k = np.unravel_index(int(np.argmax(e)), e.shape)
    return {"max_tip_error_m": float(e[k]), "mean_tip_error_m": float(np.mean(e[np.isfinite(e)])),
            "worst_ray": int(k[0]), "worst_level": int(k[1]), "per_ray_max_m": e.max(axis=1).tolist()}
