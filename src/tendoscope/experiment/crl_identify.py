"""Identification of the CRL tendon-driven continuum robot from its own files
(``tendoscope identify --crl DIR``; issue 17, docs/real-robot.md).

The dataset (Continuum Robotics Laboratory, University of Toronto, github
aGotelli/dataset_CR_dynamics) has **no licence**: this module reads a local copy and returns
summary figures and a robot description only.

``DIR`` holds an acquisition folder of static holds and tip releases
(``ACQUISITION_*/statics_*``, ``ACQUISITION_*/tip_release*``, raw files) and, optionally,
dated folders of processed dynamic runs (``<date>/<run>/processed/``, the layout of
:mod:`tendoscope.experiment.crl`). Raw-file columns are the header lines the dataset's
acquisition code writes: ``dataVicon*.csv``: ``timestamp`` [s, wall clock], then per disk
``disk index, x, y, z [m], rotX, rotY, rotZ``; ``dataMark10_<i>_<side>*.csv``:
``timestamp, tension (N)`` (negative = pulling; gauges on the -x and -y tendons).

Models (independent of tendoscope's GVS code, so that they check it):

- **Mass**: the stated 2 mm nitinol backbone (:data:`~tendoscope.setups.crl.CRL_ROD_DENSITY`),
  8 equal disks ``m_u`` and an extra ``m_c`` on the last disk (tendon anchors, tip marker
  cluster), ``m_rod + 8 m_u + m_c`` = :data:`~tendoscope.setups.crl.CRL_MASS`. Thin disks of
  radius :data:`~tendoscope.setups.crl.CRL_DISK_RADIUS`: ``J_ax = m R^2 / 2``, ``J_d = m R^2 / 4``.
- **Holds -> EI, mu**: a planar inextensible elastica hanging along +x, bent by a tendon at
  37.5 mm with the capstan law ``T(s) = T0 exp(-mu theta(s))`` and restored by the outboard
  weight; least squares on the four tracked disks of every hold (a diagonal hold's two
  tendons act as one with the combined tension).
- **Releases -> frequency, damping ratio**: a damped sinusoid on the tip's lateral motion.
- ``m_c``: the Rayleigh-Ritz first frequency of the hanging cantilever (gravity tension from
  the mass model, disk rotary inertia) equals the measured one; EI and ``m_c`` are solved
  together (the holds' EI depends on where the weight sits).
- **Damping**: Kelvin-Voigt ``eta = 2 zeta E / (omega s)``, ``s`` the elastic share of the
  modal stiffness (gravity gives the rest).
- **Tendon compliance** (dynamic runs, :func:`tendon_compliance_fit`): the model's shape is
  fitted to the four tracked disks at every ``stride``-th motion-capture sample (after the
  estimated motion-capture lead), each tendon's path change there is computed, and the motor
  reading is regressed as ``y_motor - y_path = a - c T + h sgn(dy/dt)`` over the samples with
  ``T >= COMPLIANCE_MIN_TENSION``: one compliance ``c`` [m/N] shared by all tendons and runs, an
  offset ``a`` and a play ``h`` per tendon and run (the zero of ``y`` is the start-up pose, and
  the motor leads the path by a play of 1-3 mm at reversals).

Uncertainties: EI from the fit and the spread of the three bending planes' fits, propagated
into ``m_c`` with the frequency's spread; mu its fit sd; zeta the spread of the releases;
``c`` the spread of the per-tendon-and-run fits over the root of their number.
"""

from __future__ import annotations

import csv
import glob
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tendoscope.errors import InputError
from tendoscope.setups import crl as C

G = 9.81
"""[m/s^2] gravity of the hanging elastica and the Ritz model."""

NODES = np.linspace(0.0, C.CRL_LENGTH, 241)
"""[m] grid of the elastica and the Ritz model (2 mm)."""

XT = np.array(C.CRL_TRACKED_X)

COMPLIANCE_MIN_TENSION = 1.0
"""[N] samples of a tendon below this tension do not enter the compliance fit (near slack the
motor side is not tied to the path)."""

COMPLIANCE_BASIS = "ky=3,kz=3,ex=0"
"""Basis of the shape fitted to the four tracked disks (0.6 mm rms on the development runs)."""


# --------------------------------------------------------------------------- raw files


def read_csv(path):
    """``(header, rows)`` of a raw CSV file with one header line (empty cells NaN)."""
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [[float(x) if x.strip() else np.nan for x in row] for row in r if row]
    return head, np.asarray(rows)


def _one(folder, pattern):
    f = sorted(glob.glob(os.path.join(str(folder), pattern)))
    if not f:
        raise InputError("crl", str(folder), f"a folder with a {pattern} file")
    return f[0]


def read_vicon(folder):
    """``(t (K,) [s], disks (K, 5, 3) [m])`` of a raw motion-capture file."""
    head, d = read_csv(_one(folder, "dataVicon*.csv"))
    cols = [head.index(f"disk_{i} x (m)") for i in range(5)]
    return d[:, 0], np.stack([d[:, c:c + 3] for c in cols], axis=1)


def read_gauge(folder, side, t0, t1):
    """Tensions [N] >= 0 of the gauge on tendon ``side`` between wall-clock ``t0`` and ``t1``."""
    _, d = read_csv(_one(folder, f"dataMark10_*_{side}*.csv"))
    sel = (d[:, 0] >= t0) & (d[:, 0] <= t1)
    return -d[sel, 1]


# --------------------------------------------------------------------------- holds


def elastica(EI, T0, mu, w, iters=4000, tol=1e-11):
    """Planar hanging elastica (module docstring): ``(x, z)`` [m] at :data:`NODES` for the
    bending stiffness ``EI`` [N m^2], base tension ``T0`` [N], capstan ``mu`` and node masses
    ``w`` [kg]."""
    th = np.zeros_like(NODES)
    h = np.diff(NODES)
    for _ in range(iters):
        c, s = np.cos(th), np.sin(th)
        x = np.concatenate([[0], np.cumsum(0.5 * h * (c[1:] + c[:-1]))])
        z = np.concatenate([[0], np.cumsum(0.5 * h * (s[1:] + s[:-1]))])
        S0 = np.cumsum(w[::-1])[::-1]
        S1 = np.cumsum((w * z)[::-1])[::-1]
        Mg = G * (S1 - z * S0)
        k = (C.CRL_HOLE_RADIUS * T0 * np.exp(-mu * th) - Mg) / EI
        new = np.concatenate([[0], np.cumsum(0.5 * h * (k[1:] + k[:-1]))])
        if np.max(np.abs(new - th)) < tol:
            th = new
            break
        th = 0.7 * th + 0.3 * new
    c, s = np.cos(th), np.sin(th)
    x = np.concatenate([[0], np.cumsum(0.5 * h * (c[1:] + c[:-1]))])
    z = np.concatenate([[0], np.cumsum(0.5 * h * (s[1:] + s[:-1]))])
    return x, z


def disks_of(x, z):
    """The elastica at the four tracked disks: (4, 2) [m]."""
    return np.column_stack([np.interp(XT[1:], NODES, x), np.interp(XT[1:], NODES, z)])


def holds(A):
    """The static holds of acquisition folder ``A``: one dict per hold (name, tension ``T`` [N],
    the tracked disks in the bending plane ``plane`` (4, 2) [m], ...), relative to the
    unloaded pose of ``statics_0``."""
    A = Path(A)
    t0, P0 = read_vicon(A / "statics_0")
    origin = P0[:, 0].mean(axis=0)
    ax = (P0[:, -1] - P0[:, 0]).mean(axis=0)
    ex = ax / np.linalg.norm(ax)
    out = []
    for folder in sorted(glob.glob(str(A / "statics_*_plane_*"))):
        tv, P = read_vicon(folder)
        Tx = read_gauge(folder, "-x", tv[0], tv[-1])
        Ty = read_gauge(folder, "-y", tv[0], tv[-1])
        p = P.mean(axis=0) - origin
        tip_lat = p[-1] - (p[-1] @ ex) * ex
        el = tip_lat / np.linalg.norm(tip_lat)
        plane = np.column_stack([p[1:] @ ex, p[1:] @ el])
        oop = np.linalg.norm(p[1:] - np.outer(p[1:] @ ex, ex) - np.outer(p[1:] @ el, el), axis=1).max()
        T = math.hypot(Tx.mean(), Ty.mean())
        out.append(dict(name=os.path.basename(folder), T=T, Tx=Tx.mean(), Ty=Ty.mean(),
                        sdT=math.hypot(Tx.std(), Ty.std()), plane=plane, oop=oop,
                        noise=P.std(axis=0)[1:].max()))
    if not out:
        raise InputError("crl", str(A), "an acquisition folder with statics_*_plane_* holds")
    return out


def fit_ei(hs, w, with_mu=False):
    """``(params, sd, rms [m])``: EI [N m^2] (and mu) fitted to the holds ``hs`` with node masses ``w``."""
    from scipy.optimize import least_squares

    def res(p):
        EI, mu = p[0], (p[1] if with_mu else 0.0)
        return np.concatenate([(disks_of(*elastica(EI, hd["T"], mu, w)) - hd["plane"]).ravel() for hd in hs])
    p0 = [0.09, 0.05] if with_mu else [0.09]
    lb = [0.01, 0.0] if with_mu else [0.01]
    sol = least_squares(res, p0, bounds=(lb, [1.0, 1.0] if with_mu else [1.0]), x_scale="jac")
    J = sol.jac
    dof = max(len(sol.fun) - len(p0), 1)
    s2 = float(sol.fun @ sol.fun) / dof
    cov = np.linalg.inv(J.T @ J) * s2
    return sol.x, np.sqrt(np.diag(cov)), math.sqrt(s2)


# --------------------------------------------------------------------------- releases


def release(folder):
    """Damped-sinusoid fit of a tip release: dict with frequency ``f`` [Hz], damping ratio
    ``zeta``, their fit sd, and the fits of the two halves of the decay (``halves``)."""
    from scipy.optimize import least_squares

    tv, P = read_vicon(folder)
    t = tv - tv[0]
    tip = P[:, -1] - P[:, 0]
    ax = tip[-200:].mean(axis=0)
    ex = ax / np.linalg.norm(ax)
    lat = tip - np.outer(tip @ ex, ex)
    _, _, vt = np.linalg.svd(lat - lat.mean(axis=0), full_matrices=False)
    q = (lat - lat[-200:].mean(axis=0)) @ vt[0]
    # release: the first sample after which |velocity| exceeds 10 x its final noise; the fit
    # starts two samples after the largest speed of the first swing (hand away)
    v = np.gradient(q, t)
    thr = 10 * np.std(v[-200:]) + 1e-3
    i0 = int(np.argmax(np.abs(v) > thr))
    i1 = i0 + int(np.argmax(np.abs(v[i0:i0 + 100]))) + 2
    tt, qq = t[i1:] - t[i1], q[i1:]

    def sinus(p, tt=tt):
        A, zeta, f, ph, c = p
        wn = 2 * math.pi * f
        return A * np.exp(-zeta * wn * tt) * np.cos(wn * math.sqrt(1 - zeta ** 2) * tt + ph) + c
    zc = np.where(np.diff(np.sign(qq - qq[-300:].mean())) != 0)[0]
    f0 = (len(zc) - 1) / (2 * (tt[zc[-1]] - tt[zc[0]])) if len(zc) > 3 else 1.4
    sol = least_squares(lambda p: sinus(p) - qq, [np.abs(qq[:50]).max(), 0.01, f0, 0.0, 0.0],
                        bounds=([0, 0, 0.1, -4 * math.pi, -1], [1, 0.5, 20, 4 * math.pi, 1]))
    J = sol.jac
    s2 = float(sol.fun @ sol.fun) / (len(qq) - 5)
    sd = np.sqrt(np.diag(np.linalg.inv(J.T @ J) * s2))
    halves = []
    n = len(tt)
    for sl in (slice(0, n // 2), slice(n // 2, n)):
        t_h, q_h = tt[sl], qq[sl]
        s_h = least_squares(lambda p, t_h=t_h, q_h=q_h: sinus(p, t_h) - q_h, sol.x,
                            bounds=([0, 0, 0.1, -1e3, -1], [1, 0.5, 20, 1e3, 1]))
        halves.append(s_h.x)
    return dict(name=os.path.basename(folder), A=sol.x[0], zeta=sol.x[1], f=sol.x[2], sd_zeta=sd[1], sd_f=sd[2],
                rms=math.sqrt(s2), halves=halves, duration=tt[-1])


def ritz_frequency(EI, inertia_scale, w_grav, w_inert, J_disk=0.0, n=8):
    """First bending frequency [Hz] of the hanging cantilever: stiffness ``EI phi''^2 + N phi'^2``
    (``N`` = g x mass below s, from ``w_grav``); inertia ``inertia_scale`` x (``w_inert phi^2``
    plus ``J_disk phi'^2`` at every disk)."""
    s, L = NODES, C.CRL_LENGTH
    P = np.array([(s / L) ** (j + 2) for j in range(n)])
    dP = np.array([(j + 2) * s ** (j + 1) / L ** (j + 2) for j in range(n)])
    ddP = np.array([(j + 2) * (j + 1) * s ** j / L ** (j + 2) for j in range(n)])
    h = np.zeros_like(s)                                  # trapezoid weights
    h[:-1] += 0.5 * np.diff(s)
    h[1:] += 0.5 * np.diff(s)
    N = G * (np.cumsum(w_grav[::-1])[::-1] - w_grav)
    K = (ddP * h) @ ddP.T * EI + (dP * h * N) @ dP.T
    M = (P * w_inert) @ P.T
    if J_disk:
        for X in C.CRL_DISK_X:
            i = int(np.argmin(np.abs(s - X)))
            M += J_disk * np.outer(dP[:, i], dP[:, i])
    M *= inertia_scale
    ev = np.linalg.eigvals(np.linalg.solve(M, K))
    return math.sqrt(float(np.min(ev.real))) / (2 * math.pi)


# --------------------------------------------------------------------------- mass model


def rod_mass() -> float:
    """[kg] the stated backbone (radius 2 mm, length 0.48 m) of nitinol."""
    return C.CRL_ROD_DENSITY * math.pi * C.CRL_ROD_RADIUS ** 2 * C.CRL_LENGTH


def disk_masses(m_c: float) -> np.ndarray:
    """Masses [kg] of the 8 spacer disks at CRL_DISK_X for an extra ``m_c`` [kg] on the last one."""
    m_u = (C.CRL_MASS - rod_mass() - m_c) / len(C.CRL_DISK_X)
    if m_u < 0:
        raise InputError("m_c", m_c, "an extra tip mass that leaves positive disk masses [kg]")
    return np.array([m_u] * (len(C.CRL_DISK_X) - 1) + [m_u + m_c])


def node_masses(m_c: float) -> np.ndarray:
    """Masses [kg] lumped at :data:`NODES`: the rod's share plus the disks."""
    h = np.diff(NODES)
    w = np.zeros_like(NODES)
    lin = rod_mass() / C.CRL_LENGTH
    w[:-1] += 0.5 * lin * h
    w[1:] += 0.5 * lin * h
    for X, m in zip(C.CRL_DISK_X, disk_masses(m_c), strict=True):
        w[int(np.argmin(np.abs(NODES - X)))] += m
    return w


def frequency(EI: float, m_c: float) -> float:
    """Ritz first frequency [Hz] with the disks' diametral inertia (their mean: the rotary
    term is below 1 % of the modal inertia)."""
    w = node_masses(m_c)
    J = float(np.mean(disk_masses(m_c))) * C.CRL_DISK_RADIUS ** 2 / 4
    return ritz_frequency(EI, 1.0, w, w, J_disk=J)


def _mc_for(EI, f_meas, hi=None):
    lo, hi = 0.0, (C.CRL_MASS - rod_mass()) * (1 - 1e-9) if hi is None else hi
    if frequency(EI, hi) > f_meas:
        raise InputError("releases", f"{f_meas:.4f} Hz", "a frequency the stated mass can reach with the "
                         f"extra mass at the tip (even {hi * 1e3:.1f} g gives {frequency(EI, hi):.4f} Hz)")
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if frequency(EI, mid) > f_meas else (lo, mid)
    return 0.5 * (lo + hi)


def solve_mc(hs, f_meas: float, EI_shift: float = 0.0, iters: int = 6):
    """``(m_c [kg], EI [N m^2])``: EI fits the holds with the mass model of ``m_c`` (capstan
    fit) and the Ritz frequency equals ``f_meas`` [Hz]; ``EI_shift`` is added to the fitted EI."""
    m_c, EI = 0.5 * (C.CRL_MASS - rod_mass()), 0.09
    for _ in range(iters):
        EI = fit_ei(hs, node_masses(m_c), with_mu=True)[0][0] + EI_shift
        new = _mc_for(EI, f_meas)
        done = abs(new - m_c) < 1e-7
        m_c = new
        if done:
            break
    return m_c, EI


# --------------------------------------------------------------------------- tendon compliance


@dataclass
class ComplianceFit:
    """Tendon compliance from the dynamic runs (:func:`tendon_compliance_fit`): the shared
    ``c`` [m/N] and its sd, the per-tendon-and-run fits ``per`` (``{(run, tendon): c}``), the
    residual rms [m], the samples used and the marker-fit rms [m] of the shapes."""

    c: float
    sd: float
    per: dict
    rms: float
    samples: int
    shape_rms: float
    leads: dict = field(default_factory=dict)
    tension_delays: dict = field(default_factory=dict)


def run_folders(D) -> list[Path]:
    """The processed dynamic-run folders under ``D`` (``D/<date>/<run>/processed``)."""
    return [Path(p).parent for p in sorted(glob.glob(os.path.join(str(D), "*", "*", "processed")))]


def tendon_compliance_fit(robot, runs, stride: int = 10, progress=None, tension_delay=0.0) -> ComplianceFit:
    """Fit the tendon compliance of ``robot`` (its geometry and mass; tendons read as
    inextensible) on the processed dynamic ``runs`` (folders; module docstring).
    ``tension_delay``: 0 (default, the shipped ``crl-tdcr``) keeps the recorded stamps,
    ``"auto"`` puts each run's tensions on the encoders' time (its estimated tension lead, as
    ``convert crl --tension-delay auto``), a number [s] delays them by it (docs/fusion.md)."""
    from scipy.optimize import least_squares

    from tendoscope.experiment import crl
    from tendoscope.model.gvs import GVSModel, Loads

    m = GVSModel(robot, COMPLIANCE_BASIS, Loads(gravity=C.CRL_GRAVITY))
    Xm = XT[1:]

    def markers(q):
        Xs, r = m.shape(q, 193)
        return np.stack([np.interp(Xm, Xs, r[:, k]) for k in range(3)], axis=1)

    blocks, per, fit_rms, leads, tdelays = [], {}, [], {}, {}
    for j, run in enumerate(runs):
        imp = crl.to_recording(crl.read_run(run), mocap_delay="auto", tension_delay=tension_delay)
        leads[run.name], tdelays[run.name] = imp.delay, imp.tension_delay
        rec = imp.recording
        rows = np.where(np.all(np.isfinite(rec.tip), axis=1) & np.all(np.isfinite(rec.markers), axis=(1, 2)))[0]
        q = np.zeros(m.n)
        ts, yp = [], []
        for i in rows[::stride]:
            P = np.vstack([rec.markers[i], rec.tip[i][None]])
            sol = least_squares(lambda q, P=P: (markers(q) - P).ravel(), q, method="lm")
            q = sol.x
            fit_rms.append(float(np.sqrt(np.mean(sol.fun ** 2))))
            ts.append(rec.mocap_t[i])
            yp.append(m.tendons(q)[1])
        ts, yp = np.array(ts), np.array(yp)
        ym = np.stack([np.interp(ts, rec.t, rec.y_a[:, k]) for k in range(rec.n_tendons)], axis=1)
        T = np.stack([np.interp(ts, rec.t, -rec.u_a[:, k]) for k in range(rec.n_tendons)], axis=1)
        dy = np.gradient(ym, ts, axis=0)
        for k in range(rec.n_tendons):
            ok = T[:, k] >= COMPLIANCE_MIN_TENSION
            if ok.sum() < 20 or np.ptp(T[ok, k]) < 2.0:
                continue
            d = ym[ok, k] - yp[ok, k]
            A = np.stack([np.ones(ok.sum()), np.sign(dy[ok, k]), -T[ok, k]], axis=1)
            coef = np.linalg.lstsq(A, d, rcond=None)[0]
            per[(run.name, k + 1)] = float(coef[2])
            blocks.append((A, d))
        if progress:
            progress((j + 1) / len(runs))
    if not blocks:
        raise InputError("crl", [str(r) for r in runs], "dynamic runs with loaded tendons (T >= "
                         f"{COMPLIANCE_MIN_TENSION:g} N over a 2 N range)")
    # joint fit: shared c, offset and play per tendon and run
    nb = len(blocks)
    rows_A, rows_d = [], []
    for b, (A, d) in enumerate(blocks):
        Z = np.zeros((len(d), 2 * nb + 1))
        Z[:, 2 * b], Z[:, 2 * b + 1], Z[:, -1] = A[:, 0], A[:, 1], A[:, 2]
        rows_A.append(Z)
        rows_d.append(d)
    Z, d = np.vstack(rows_A), np.concatenate(rows_d)
    coef = np.linalg.lstsq(Z, d, rcond=None)[0]
    res = d - Z @ coef
    vals = np.array(list(per.values()))
    sd = float(np.std(vals, ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else float("nan")
    return ComplianceFit(float(coef[-1]), sd, per, float(np.sqrt(np.mean(res ** 2))), len(d),
                         float(np.mean(fit_rms)), leads, tdelays)


# --------------------------------------------------------------------------- the robot


@dataclass
class CrlIdentification:
    """Every identified figure (SI units) with its uncertainty, and the robot."""

    EI: float
    sd_EI: float
    EI_planes: tuple
    hold_rms: float
    mu: float
    sd_mu: float
    EI_frictionless: float
    rms_frictionless: float
    m_c: float
    sd_m_c: float
    f: float
    sd_f: float
    zeta: float
    sd_zeta: float
    elastic_share: float
    eta: float
    sd_eta: float
    n_holds: int
    n_releases: int
    compliance: ComplianceFit | None = None
    robot: object = None

    @property
    def E(self) -> float:
        """[Pa] ``EI / I`` at the stated 2 mm radius."""
        return self.EI / (math.pi * C.CRL_ROD_RADIUS ** 4 / 4)

    def lines(self) -> list[str]:
        """The figures as text lines (units in each)."""
        md = disk_masses(self.m_c)
        out = [f"releases ({self.n_releases}): f = {self.f:.4f} +- {self.sd_f:.4f} Hz, zeta = {self.zeta:.4f} +- "
               f"{self.sd_zeta:.4f}",
               f"mass: rod {rod_mass() * 1e3:.1f} g, 8 disks {md[0] * 1e3:.2f} g each plus m_c = {self.m_c * 1e3:.2f} +- "
               f"{self.sd_m_c * 1e3:.2f} g on the last disk",
               f"EI = {self.EI:.4f} +- {self.sd_EI:.4f} N m^2 (planes xz/yz/diag "
               + "/".join(f"{v:.4f}" for v in self.EI_planes) + f"; {self.n_holds} holds, {self.hold_rms * 1e3:.2f} mm rms); "
               f"E = {self.E:.4g} Pa",
               f"mu = {self.mu:.3f} +- {self.sd_mu:.3f} (frictionless: EI {self.EI_frictionless:.4f}, "
               f"{self.rms_frictionless * 1e3:.2f} mm rms)",
               f"eta = {self.eta:.4g} +- {self.sd_eta:.2g} Pa s (elastic share {self.elastic_share:.2f})"]
        c = self.compliance
        if c is not None:
            out.append(f"tendon compliance c = {c.c * 1e3:.3f} +- {c.sd * 1e3:.3f} mm/N ({c.samples} samples, "
                       f"residual {c.rms * 1e3:.2f} mm, shape fit {c.shape_rms * 1e3:.2f} mm); per tendon and run: "
                       + ", ".join(f"{r[:7]} T{k} {v * 1e3:.2f}" for (r, k), v in c.per.items()))
        return out


def identify_crl(D, *, compliance: bool = True, stride: int = 10, progress=None,
                 tension_delay=0.0) -> CrlIdentification:
    """Identify the CRL robot from the dataset folder ``D`` (module docstring): EI, mu, the
    disk masses, eta from the acquisition folder's holds and releases; with ``compliance`` and
    dynamic runs under ``D``, the tendon compliance too (on the runs' tensions delayed by
    ``tension_delay``, :func:`tendon_compliance_fit`). Returns the figures and the robot
    (``.robot``, named ``crl-tdcr``)."""
    D = Path(D)
    acq = sorted(glob.glob(str(D / "ACQUISITION_*")))
    if not acq:
        raise InputError("crl", str(D), "a CRL dataset folder with an ACQUISITION_* folder of holds and releases")
    A = Path(acq[0])
    hs = holds(A)
    rel = [release(f) for f in sorted(glob.glob(str(A / "tip_release*")))]
    if len(rel) < 1:
        raise InputError("crl", str(A), "an acquisition folder with tip_release* folders")
    fs = np.array([r["f"] for r in rel])
    zs = np.array([r["zeta"] for r in rel])
    f_m, z_m = float(fs.mean()), float(zs.mean())
    sd_f = float(fs.std(ddof=1)) if len(fs) > 1 else float(rel[0]["sd_f"])
    sd_z = float(zs.std(ddof=1)) if len(zs) > 1 else float(rel[0]["sd_zeta"])
    m_c, _ = solve_mc(hs, f_m)
    w = node_masses(m_c)
    (EI0,), _, rms0 = fit_ei(hs, w)
    (EI, mu), (sd_fit, sd_mu), rms = fit_ei(hs, w, with_mu=True)
    per = []
    for plane in ("xz", "yz", "diagonal"):
        sub = [h for h in hs if f"_{plane}_" in h["name"]]
        if sub:
            per.append(fit_ei(sub, w, with_mu=True)[0][0])
    sd_EI = math.hypot(sd_fit, float(np.std(per, ddof=1)) if len(per) > 1 else 0.0)
    m_hi, _ = solve_mc(hs, f_m, EI_shift=sd_EI, iters=1)
    dm_dEI = (m_hi - m_c) / sd_EI
    dm_df = (_mc_for(EI, f_m + sd_f, hi=2 * m_c) - m_c) / sd_f if sd_f > 0 else 0.0
    sd_mc = math.hypot(dm_dEI * sd_EI, dm_df * sd_f)
    f_chk = frequency(EI, m_c)
    f_el = ritz_frequency(EI, 1.0, np.zeros_like(w), w)
    share = (f_el / f_chk) ** 2
    E = EI / (math.pi * C.CRL_ROD_RADIUS ** 4 / 4)
    eta = 2 * z_m * E / (2 * math.pi * f_m) / share
    ident = CrlIdentification(EI, sd_EI, tuple(per), rms, mu, sd_mu, EI0, rms0, m_c, sd_mc, f_m, sd_f, z_m, sd_z,
                              share, eta, eta * sd_z / z_m, len(hs), len(rel))
    ident.robot = crl_robot(ident)
    runs = run_folders(D)
    if compliance and runs:
        ident.compliance = tendon_compliance_fit(ident.robot, runs, stride=stride, progress=progress,
                                                 tension_delay=tension_delay)
        ident.robot = crl_robot(ident)
    return ident


def crl_robot(ident: CrlIdentification, compliance: float | None = None):
    """The robot description of an identification (holes at :data:`~tendoscope.setups.crl.CRL_HOLE_ANGLES_DEG`,
    capstan friction, tendon compliance ``compliance`` [m/N], default the identified one)."""
    from tendoscope.model.robot import DiskTendon, Robot, Rod, SpacerDisks, Taper

    if compliance is None:
        compliance = ident.compliance.c if ident.compliance is not None else 0.0
    compliance = max(float(f"{compliance:.3g}"), 0.0)
    rod = Rod(C.CRL_LENGTH, Taper(C.CRL_ROD_RADIUS, C.CRL_ROD_RADIUS), float(f"{ident.E:.5g}"), C.CRL_ROD_NU,
              C.CRL_ROD_DENSITY, float(f"{ident.eta:.4g}"), "linear")
    X = tuple(round(x, 10) for x in C.CRL_DISK_X)
    md = tuple(float(f"{m:.5g}") for m in disk_masses(ident.m_c))
    JR = C.CRL_DISK_RADIUS ** 2
    disks = SpacerDisks((0.0, *X), (0.0, *md), tuple(0.5 * m * JR for m in (0.0, *md)),
                        tuple(0.25 * m * JR for m in (0.0, *md)), C.CRL_DISK_RADIUS)
    tendons = []
    for k, a_deg in enumerate(C.CRL_HOLE_ANGLES_DEG):
        a = math.radians(a_deg)
        off = (round(C.CRL_HOLE_RADIUS * math.cos(a), 12), round(C.CRL_HOLE_RADIUS * math.sin(a), 12))
        tendons.append(DiskTendon(X=X, offsets=(off,) * len(X), mu=float(f"{ident.mu:.3g}"), base_offset=off,
                                  name=f"tendon{k + 1}", compliance=compliance))
    return Robot(rod, tuple(tendons), name="crl-tdcr", disks=disks)


def provenance(ident: CrlIdentification) -> list[str]:
    """Comment lines (``# ...``) for the robot file of ``ident``."""
    md = disk_masses(ident.m_c)
    out = [
        "crl-tdcr: the CRL tendon-driven continuum robot (Continuum Robotics Laboratory, University of",
        "Toronto; dataset github.com/aGotelli/dataset_CR_dynamics, no licence: evaluation only).",
        "Identified by `tendoscope identify --crl DIR` (tendoscope.experiment.crl_identify) ONLY from",
        f"the development subset: {ident.n_holds} static tension holds, {ident.n_releases} tip releases"
        + (", the dynamic development runs (tendon compliance)" if ident.compliance is not None else "")
        + "; docs/real-robot.md.",
        "Stated (dataset paper/README): L 0.48 m, backbone radius 2 mm, 8 disks every 6 cm, holes at",
        "37.5 mm, total mass 0.102 kg, hanging tip-down (use gravity 9.81, 0, 0).",
        f"EI = {ident.EI:.5f} +- {ident.sd_EI:.5f} N m^2 from the holds (planar hanging elastica with capstan",
        f"  friction, this file's mass distribution; {ident.hold_rms * 1e3:.2f} mm rms); E = EI / I(r = 2 mm) = {ident.E:.4g} Pa.",
        f"rho = {C.CRL_ROD_DENSITY:g} kg/m^3 (nitinol, literature; setups.crl.CRL_ROD_DENSITY): rod mass {rod_mass() * 1e3:.1f} g.",
        f"disk masses: 8 equal disks {md[0] * 1e3:.3f} g plus {ident.m_c * 1e3:.2f} +- {ident.sd_m_c * 1e3:.2f} g on the last disk",
        "  (tendon anchors, tip marker cluster), so that the total is 0.102 kg and the",
        f"  hanging cantilever's first frequency is the releases' {ident.f:.4f} +- {ident.sd_f:.4f} Hz (Rayleigh-Ritz).",
        f"disk inertia: thin disks of radius {C.CRL_DISK_RADIUS} m (assumed, setups.crl.CRL_DISK_RADIUS):",
        "  J_ax = m R^2 / 2, J_d = m R^2 / 4 (< 1 % of the first mode's inertia).",
        f"eta = {ident.eta:.4g} +- {ident.sd_eta:.2g} Pa s from the releases' damping ratio {ident.zeta:.4f} +- {ident.sd_zeta:.4f}",
        f"  (Kelvin-Voigt, elastic share {ident.elastic_share:.2f} of the modal stiffness).",
        f"mu = {ident.mu:.3f} +- {ident.sd_mu:.3f} from the holds, jointly with EI (frictionless: EI {ident.EI_frictionless:.4f},",
        f"  {ident.rms_frictionless * 1e3:.2f} mm rms).",
        f"nu = {C.CRL_ROD_NU:g} (nitinol, literature; bending data cannot give it). law = linear (small strains).",
    ]
    c = ident.compliance
    if c is not None:
        out += [f"compliance = {c.c * 1e3:.3f} +- {c.sd * 1e3:.3f} mm/N per tendon (all tendons alike): the model's shape",
                "  fitted to the tracked disks of the dynamic runs, y_motor - y_path = a - c T + h sgn(dy/dt)",
                f"  over the samples with T >= {COMPLIANCE_MIN_TENSION:g} N ({c.samples} samples, residual {c.rms * 1e3:.2f} mm);"
                " the +- is the spread",
                "  of the per-tendon-and-run fits (" + ", ".join(f"{v * 1e3:.2f}" for v in c.per.values()) + " mm/N)."]
        if any(v != 0.0 for v in c.tension_delays.values()):   # the shipped file: recorded stamps
            out += ["  The runs' tensions delayed onto the encoders' time for this fit (convert crl",
                    "  --tension-delay): " + ", ".join(f"{r.split('_angle')[0]} {v * 1e3:.0f} ms"
                                                      for r, v in c.tension_delays.items()) + "."]
        out += ["load cells: offset 0 (the unused pair of a plane run reads 0.000 N), gain 1 (a quasi-static",
                "  balance at the motion-capture shapes of plane_x gives 0.97-0.99: not kept; docs/real-robot.md)."]
    else:
        out.append("Not identified: tendon compliance (no dynamic runs given).")
    out.append("Not modelled: slack as a state, pretension (per-run states: the tensions are inputs).")
    return ["# " + line for line in out]


def robot_text(ident: CrlIdentification) -> str:
    """The robot file of ``ident``: provenance comments, then the description."""
    from tendoscope.model.robotfile import dump_robot

    return "\n".join(provenance(ident)) + "\n" + dump_robot(ident.robot)
