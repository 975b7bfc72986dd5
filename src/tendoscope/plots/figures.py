"""Figures (matplotlib, Agg backend, PNG). Only the CLI and scripts import this module;
physics code never does."""

from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg", force=True)
        except Exception:  # pragma: no cover - backend already in use
            pass
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, dpi=110):
    """Write ``fig`` as PNG to ``path`` atomically (never a half-written file), close it."""
    from tendoscope.fileio import atomic_write

    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"), suffix=".png")
    finally:
        _plt().close(fig)


def plot_simulation(sim, model, path, n_snapshots: int = 6):
    """Tip trajectory, tendon readings and shape snapshots of a simulation."""
    plt = _plt()
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    t = sim.t
    for i, c in enumerate("xyz"):
        ax[0, 0].plot(t, 1e3 * sim.tip[:, i], label=f"tip {c}")
    ax[0, 0].set(xlabel="t [s]", ylabel="tip position [mm]", title="tip (spatial frame)")
    ax[0, 0].legend()
    for k in range(model.n_a):
        ax[0, 1].plot(t, -sim.u_a[:, k], label=f"T{k + 1}")
    ax[0, 1].set(xlabel="t [s]", ylabel="tension T = -u_a [N]", title="tendon tension")
    ax[0, 1].legend()
    for k in range(model.n_a):
        ax[1, 0].plot(t, 1e3 * sim.y_a[:, k], label=f"y{k + 1}")
    ax[1, 0].set(xlabel="t [s]", ylabel="y_a [mm]", title="tendon length change")
    ax[1, 0].legend()
    idx = np.linspace(0, len(t) - 1, n_snapshots).astype(int)
    for i in idx:
        _, r = model.shape(sim.q[i])
        ax[1, 1].plot(1e3 * r[:, 0], 1e3 * r[:, 2], label=f"t = {t[i]:.2f} s")
    ax[1, 1].set(xlabel="x [mm]", ylabel="z [mm]", title="shape (x-z projection)", aspect="equal")
    ax[1, 1].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)


def plot_tip_errors(cases, path, title):
    """Tip error versus time per case (paper Figs. 2a / 2b)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for c in cases:
        ax.semilogy(c.t, np.maximum(100 * c.tip_error, 1e-6), label=f"{c.name} ({c.ndof} DoF)")
    if cases and cases[0].disturbance is not None:
        ax.axvspan(*cases[0].disturbance, color="0.85", label="tip disturbance")
    ax.set(xlabel="t [s]", ylabel="tip position error [cm]", title=title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)


def plot_fig3(cases, path, times=(0.0, 0.5, 1.0, 2.2, 3.0, 4.5)):
    """True versus estimated shape at a few instants (Fig. 3a) and convergence of
    selected states (Fig. 3b), for every case."""
    plt = _plt()
    nc = len(cases)
    fig = plt.figure(figsize=(13, 4.2 * nc))
    for ci, c in enumerate(cases):
        ax = fig.add_subplot(nc, 3, 3 * ci + 1, projection="3d")
        for tt in times:
            i = int(np.argmin(abs(c.t - tt)))
            _, rt = c.plant_model.shape(c.x_true[i, : c.plant_model.n])
            _, re = c.observer_model.shape(c.x_est[i, : c.observer_model.n])
            line, = ax.plot(rt[:, 0], rt[:, 1], rt[:, 2], "-", lw=2, label=f"t = {tt:g} s")
            ax.plot(re[:, 0], re[:, 1], re[:, 2], "--", color=line.get_color(), lw=1.5)
        ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=f"{c.name}: true (-) vs estimated (--)")
        ax.legend(fontsize=6, loc="upper left")
        labels = c.observer_model.basis.labels()
        n = c.observer_model.n
        sel = [labels.index(s) for s in ("ky0", "kz0") if s in labels][:2]
        ax2 = fig.add_subplot(nc, 3, 3 * ci + 2)
        ax3 = fig.add_subplot(nc, 3, 3 * ci + 3)
        for j in sel:
            ax2.plot(c.t, c.x_true[:, j], "-", label=f"{labels[j]} true")
            ax2.plot(c.t, c.x_est[:, j], "--", label=f"{labels[j]} est.")
            ax3.plot(c.t, c.x_true[:, n + j], "-", label=f"d{labels[j]}/dt true")
            ax3.plot(c.t, c.x_est[:, n + j], "--", label=f"d{labels[j]}/dt est.")
        ax2.set(xlabel="t [s]", ylabel="q [rad]", title="states")
        ax3.set(xlabel="t [s]", ylabel="qdot [rad/s]", title="velocities")
        ax2.legend(fontsize=7)
        ax3.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
