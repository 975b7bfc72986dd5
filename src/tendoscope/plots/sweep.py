"""Heatmaps of sweep results (matplotlib; only the CLI and scripts import this module).

:func:`heatmap_grid` reduces result rows to a 2-D grid of one metric over two columns
(grid axes or the derived columns, e.g. ``observer_ndof``, ``n_tendons``): the mean over
the ok tasks of each cell (the other axes are averaged out). :func:`plot_heatmap` draws it
with

- cells where the PBH test failed at some estimated state hatched (``//``: not observable,
  ``xx``: not even detectable) and a thick line along the boundary between observable and
  unobservable cells (our own test, :mod:`tendoscope.estimation.observability`);
- on (DoF, tendon count) maps, the paper's own findings (Section IV,
  :data:`~tendoscope.setups.paper.PAPER_OBSERVED`,
  :data:`~tendoscope.setups.paper.PAPER_MAX_DOF_ONE_TENDON`): the observers it ran marked
  with a star, and its one-tendon limit (fails above 4 DoF) as a dashed line.
"""

from __future__ import annotations

import math

import numpy as np

from tendoscope.errors import InputError
from tendoscope.plots.figures import _plt, save_figure


def _sort_key(v):
    return (0, float(v), "") if isinstance(v, int | float) and not isinstance(v, bool) else (1, 0.0, str(v))


def heatmap_grid(rows, metric: str, x: str, y: str, order: dict | None = None):
    """``(xs, ys, values (ny, nx), observable (ny, nx), detectable (ny, nx), counts)``: the
    mean of ``metric`` over the ok rows of each (x, y) cell (NaN where none); observable /
    detectable: every row of the cell (failed ones excluded) passed the PBH test (None:
    no data). ``order`` gives value orders per column (default: sorted)."""
    rows = list(rows)
    for c in (metric, x, y):
        if not any(c in r for r in rows):
            cols = sorted({k for r in rows for k in r if not k.startswith("_")})
            raise InputError("plot", c, "a result column: " + ", ".join(cols))
    order = order or {}

    def values(c):
        seen = list(dict.fromkeys(r.get(c) for r in rows if r.get(c) is not None))
        if c in order:
            return [v for v in order[c] if v in seen] + [v for v in seen if v not in order[c]]
        return sorted(seen, key=_sort_key)

    xs, ys = values(x), values(y)
    val = np.full((len(ys), len(xs)), np.nan)
    obs = np.full((len(ys), len(xs)), None, dtype=object)
    det = np.full((len(ys), len(xs)), None, dtype=object)
    cnt = np.zeros((len(ys), len(xs)), dtype=int)
    for j, yv in enumerate(ys):
        for i, xv in enumerate(xs):
            cell = [r for r in rows if r.get(x) == xv and r.get(y) == yv]
            ok = [r for r in cell if r.get("status") == "ok"]
            good = [float(r[metric]) for r in ok if r.get(metric) is not None and math.isfinite(float(r[metric]))]
            cnt[j, i] = len(good)
            if good:
                val[j, i] = float(np.mean(good))
            pbh = [r for r in ok if r.get("observable") is not None]
            if pbh:
                obs[j, i] = all(bool(r["observable"]) for r in pbh)
                det[j, i] = all(bool(r["detectable"]) for r in pbh)
    return xs, ys, val, obs, det, cnt


def _label(c):
    return {"observer_ndof": "observer DoF", "n_tendons": "tendon count", "plant_ndof": "plant DoF",
            "observer_family": "observer basis family"}.get(c, c)


def plot_heatmap(rows, path, metric: str = "mean_tip_error_m", x: str = "observer_ndof",
                 y: str = "n_tendons", title: str | None = None, order: dict | None = None):
    """Write a PNG heatmap of ``metric`` over columns ``x`` and ``y`` (see the module
    docstring). Metrics in metres are shown in mm."""
    from tendoscope.setups.paper import PAPER_MAX_DOF_ONE_TENDON, PAPER_OBSERVED

    xs, ys, val, obs, det, cnt = heatmap_grid(rows, metric, x, y, order)
    mm = metric.endswith("_m")
    shown = val * 1e3 if mm else val
    unit = metric[:-2] + " [mm]" if mm else metric
    plt = _plt()
    fig, ax = plt.subplots(figsize=(max(7.0, 2.5 + 0.8 * len(xs)), 2.6 + 0.55 * max(3, len(ys))))
    finite = shown[np.isfinite(shown)]
    log = metric == "observability_margin" or (mm and len(finite) and finite.min() > 0
                                              and finite.max() / finite.min() > 30)
    data = np.log10(np.where(shown > 0, shown, np.nan)) if log else shown
    im = ax.imshow(np.ma.masked_invalid(data), origin="lower", aspect="auto", cmap="viridis_r"
                   if metric != "observability_margin" else "viridis")
    fig.colorbar(im, ax=ax, label=("log10 " if log else "") + unit)
    for j in range(len(ys)):
        for i in range(len(xs)):
            v = shown[j, i]
            txt = "failed" if cnt[j, i] == 0 and obs[j, i] is None else (f"{v:.3g}" if np.isfinite(v) else "-")
            ax.text(i, j, txt, ha="center", va="center", fontsize=7, bbox={"fc": "w", "alpha": 0.6, "lw": 0})
            if obs[j, i] is False:
                ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False, lw=0,
                                           hatch="xx" if det[j, i] is False else "//", ec="0.85"))
    # boundary between observable and unobservable cells (our PBH test)
    for j in range(len(ys)):
        for i in range(len(xs)):
            if i + 1 < len(xs) and None not in (obs[j, i], obs[j, i + 1]) and obs[j, i] != obs[j, i + 1]:
                ax.plot([i + 0.5, i + 0.5], [j - 0.5, j + 0.5], color="r", lw=2.5)
            if j + 1 < len(ys) and None not in (obs[j, i], obs[j + 1, i]) and obs[j, i] != obs[j + 1, i]:
                ax.plot([i - 0.5, i + 0.5], [j + 0.5, j + 0.5], color="r", lw=2.5)
    ax.plot([], [], color="r", lw=2.5, label="PBH boundary (hatched: not observable; xx: not detectable)")
    if {x, y} == {"observer_ndof", "n_tendons"}:
        def at(tendons, dof):
            pos = {x: dof, y: tendons} if x == "observer_ndof" else {x: tendons, y: dof}
            return (xs.index(pos[x]) if pos[x] in xs else None, ys.index(pos[y]) if pos[y] in ys else None)

        pts = [at(t, d) for t, d in PAPER_OBSERVED]
        pts = [p for p in pts if None not in p]
        if pts:
            px, py = zip(*pts, strict=True)
            ax.plot(np.add(px, 0.32), np.add(py, 0.3), "*", color="orange", ms=10, mec="k",
                    label="paper: observer ran (1 tendon: planar ky/ex bases)")
        cut = at(1, PAPER_MAX_DOF_ONE_TENDON)
        if None not in cut:
            i, j = cut
            if x == "observer_ndof":
                ax.plot([i + 0.5, i + 0.5], [j - 0.5, j + 0.5], "--", color="orange", lw=2.5,
                        label="paper: 1 tendon fails above 4 DoF")
            else:
                ax.plot([i - 0.5, i + 0.5], [j + 0.5, j + 0.5], "--", color="orange", lw=2.5,
                        label="paper: 1 tendon fails above 4 DoF")
    ax.set_xticks(range(len(xs)), [str(v) for v in xs], rotation=30 if any(len(str(v)) > 4 for v in xs) else 0)
    ax.set_yticks(range(len(ys)), [str(v) for v in ys])
    ax.set(xlabel=_label(x), ylabel=_label(y))
    ax.set_title(title or f"{unit} (mean over the other axes)", fontsize=9)
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", fontsize=7, ncol=2, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return save_figure(fig, path)
