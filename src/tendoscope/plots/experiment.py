"""Figures of the experiment pipeline (PNG, matplotlib imported lazily, Agg backend).

- :func:`plot_actuators`: actuator force and tendon length change vs time (paper Fig. 5);
- :func:`plot_tip`: estimated vs measured tip x and z vs time, and the tip error (Fig. 6);
- :func:`plot_shapes`: estimated centre lines vs measured markers at a few times (Fig. 7);
- :func:`plot_report`: the three in one figure (``tendoscope estimate --plot``).

Every function writes the PNG atomically (temporary file + ``os.replace``) and returns the
path. Lengths are shown in mm, forces in N, times in s.
"""

from __future__ import annotations

import numpy as np

from tendoscope.plots.figures import _plt
from tendoscope.plots.figures import save_figure as _save


def _actuator_axes(ax_f, ax_y, rec):
    for k in range(rec.n_tendons):
        ax_f.plot(rec.t, rec.u_a[:, k], lw=0.8, label=f"u{k + 1}")
        ax_y.plot(rec.t, rec.y_a[:, k] * 1e3, lw=0.8, label=f"y{k + 1}")
    ax_f.set_ylabel("actuator force u [N]")
    ax_y.set_ylabel("length change y [mm]")
    ax_y.set_xlabel("t [s]")
    for a in (ax_f, ax_y):
        a.grid(alpha=0.3)
    if rec.n_tendons > 1:
        ax_f.legend(fontsize=7)


def plot_actuators(recording, path):
    """Actuator force [N] and tendon length change [mm] vs time (paper Fig. 5)."""
    plt = _plt()
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    _actuator_axes(a, b, recording)
    a.set_title("actuator readings")
    fig.tight_layout()
    return _save(fig, path)


def _tip_axes(ax_x, ax_z, ax_e, report):
    tt = report.truth_t
    for ax, k, name in ((ax_x, 0, "x"), (ax_z, 2, "z")):
        if len(tt):
            ax.plot(tt, report.truth_tip[:, k] * 1e3, color="0.35", lw=1.2, label="measured")
        ax.plot(report.t, report.tip[:, k] * 1e3, color="C3", lw=0.9, ls="--", label="estimated")
        ax.set_ylabel(f"tip {name} [mm]")
        ax.grid(alpha=0.3)
    ax_x.legend(fontsize=7, loc="best")
    if ax_e is not None and len(tt):
        ax_e.plot(tt, report.tip_error * 1e3, color="C0", lw=0.8)
        if report.convergence_time is not None:
            ax_e.axvline(report.t[0] + report.convergence_time, color="C2", lw=0.8, ls=":",
                         label=f"converged {report.convergence_time:.2f} s")
        else:
            ax_e.text(0.99, 0.95, "not converged", transform=ax_e.transAxes, ha="right", va="top",
                      fontsize=7, color="C3")
        if report.convergence_threshold is not None:
            ax_e.axhline(report.convergence_threshold * 1e3, color="0.6", lw=0.6, ls="--",
                         label=f"threshold {report.convergence_threshold * 1e3:.1f} mm")
            ax_e.legend(fontsize=7)
        ax_e.set_ylabel("tip error [mm]")
        ax_e.grid(alpha=0.3)


def plot_tip(report, path):
    """Estimated vs measured tip x and z [mm] vs time, and the tip error (paper Fig. 6)."""
    plt = _plt()
    fig, axs = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    _tip_axes(axs[0], axs[1], axs[2], report)
    axs[-1].set_xlabel("t [s]")
    m = report.mean_tip_error
    axs[0].set_title(f"tip position, basis {report.model.basis.spec}"
                     + (f" (mean error {m * 1e3:.1f} mm)" if m is not None else ""))
    fig.tight_layout()
    return _save(fig, path)


def _snapshot_times(report, n):
    rec = report.recording
    if len(rec.mocap_t):
        t = rec.mocap_t[(rec.mocap_t >= report.t[0]) & (rec.mocap_t <= report.t[-1])]
        if len(t):
            idx = np.linspace(0, len(t) - 1, n + 2)[1:-1].round().astype(int)
            return t[idx]
    return np.linspace(report.t[0], report.t[-1], n + 2)[1:-1]


def _shape_axes(ax, report, times):
    rec = report.recording
    m = report.model
    L = m.L
    mt = rec.mocap_t
    for i, tv in enumerate(times):
        c = f"C{i % 10}"
        q = np.array([np.interp(tv, report.t, report.q[:, j]) for j in range(m.n)])
        _, r = m.shape(q, 61)
        ax.plot(r[:, 0] * 1e3, r[:, 2] * 1e3, color=c, lw=1.2, label=f"t = {tv:.2f} s")
        if len(mt):
            j = int(np.argmin(abs(mt - tv)))
            if abs(mt[j] - tv) < 0.02:
                pts = [np.zeros(3)]
                pts += [rec.markers[j, k] for k in range(len(rec.marker_X))]
                if len(rec.tip):
                    pts.append(rec.tip[j])
                P = np.array([p for p in pts if np.all(np.isfinite(p))])
                ax.plot(P[:, 0] * 1e3, P[:, 2] * 1e3, "o", color=c, ms=4, mfc="none")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlim(-0.05 * L * 1e3, 1.1 * L * 1e3)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def plot_shapes(report, path, times=None, n: int = 4):
    """Estimated centre lines (lines) vs measured base, markers and tip (circles) in the
    x-z plane at ``times`` [s] (default ``n`` evenly spread mocap times) (paper Fig. 7)."""
    plt = _plt()
    times = _snapshot_times(report, n) if times is None else np.atleast_1d(np.asarray(times, dtype=float))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    _shape_axes(ax, report, times)
    ax.set_title("estimated shape (lines) vs measured markers (circles)")
    fig.tight_layout()
    return _save(fig, path)


def plot_report(report, path, times=None):
    """One figure: actuator readings, tip x/z and error, shape snapshots."""
    plt = _plt()
    fig = plt.figure(figsize=(13, 8))
    gs = fig.add_gridspec(3, 2, width_ratios=(1.25, 1))
    a_f = fig.add_subplot(gs[0, 1])
    a_y = fig.add_subplot(gs[1, 1], sharex=a_f)
    a_x = fig.add_subplot(gs[0, 0])
    a_z = fig.add_subplot(gs[1, 0], sharex=a_x)
    a_e = fig.add_subplot(gs[2, 0], sharex=a_x)
    a_s = fig.add_subplot(gs[2, 1])
    _actuator_axes(a_f, a_y, report.recording)
    _tip_axes(a_x, a_z, a_e, report)
    a_e.set_xlabel("t [s]")
    times = _snapshot_times(report, 4) if times is None else np.atleast_1d(np.asarray(times, dtype=float))
    _shape_axes(a_s, report, times)
    m = report.mean_tip_error
    fig.suptitle(f"{report.model.robot.name}: SDRE estimate, basis {report.model.basis.spec} "
                 f"({report.model.n} DoF)" + (f", mean tip error {m * 1e3:.1f} mm" if m is not None else "")
                 + f", real-time ratio {report.real_time_ratio:.3f}")
    fig.tight_layout()
    return _save(fig, path)
