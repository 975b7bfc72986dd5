"""Bench facts of the CRL tendon-driven continuum robot, computed from the dataset's files
(issue 17, docs/real-robot.md): EI (and capstan mu) from the static tension holds, the free
vibration frequency and damping ratio of the tip releases -> effective moving inertia and
Kelvin-Voigt damping, the pretension and the motion-capture lead of the processed runs.

The CRL dataset (Continuum Robotics Laboratory, University of Toronto, github
aGotelli/dataset_CR_dynamics) has NO licence: the script reads ../shared/data/crl-tdcr (or
$TENDOSCOPE_CRL_DATA) and prints summary figures only; never commit its output rows.

    python benchmarks/crl_facts.py

Raw files (columns from the header lines the acquisition code writes,
data_collection/acquisition.py): ``dataVicon*.csv``: ``timestamp`` [s, wall clock], then per
disk ``disk index, x, y, z [m], rotX, rotY, rotZ [rad]``; ``dataMark10_<i>_<side>*.csv``:
``timestamp, tension (N)`` (negative = pulling). Gauge 1 is on the -x tendon, gauge 2 on the
-y tendon; the other tendons are slack in the holds.

Models (independent of tendoscope's GVS code, so they check it):

- Holds: a planar inextensible elastica hanging along +x (gravity +9.81 along +x), clamped at
  the base, bent by a tendon at r = 37.5 mm whose tension at arc length s is
  ``T(s) = T0 exp(-mu theta(s))`` (capstan over the disks; the cut tendon gives the moment
  ``r T(s)``), minus the moment of the outboard weight. A diagonal hold's two tendons at 90 deg
  act as one of tension ``hypot(T1, T2)``. Solved by damped fixed-point iteration on a 2 mm
  grid; EI (and mu) by least squares on the four tracked disks in the bending plane.
- Releases: a damped sinusoid fitted to the tip's lateral displacement after release.
- Inertia: Rayleigh-Ritz (polynomials s^2..s^9) of the hanging cantilever (gravity tension
  ``N(s) = g x mass below s`` stiffens it); the inertia that reproduces the measured
  frequency, relative to the 0.102 kg spread uniformly.
"""

from __future__ import annotations

import csv
import glob
import math
import os
import sys
from pathlib import Path

import numpy as np
from crl_before import data_dir  # noqa: F401  (one lookup of the dataset; crl_identify uses it too)
from scipy.optimize import least_squares

from tendoscope.experiment import crl
from tendoscope.setups import crl as C

G = 9.81
L = C.CRL_LENGTH
R_HOLE = C.CRL_HOLE_RADIUS
XT = np.array(C.CRL_TRACKED_X)
NODES = np.linspace(0.0, L, 241)
ROD_DENSITY_NITINOL = 6450.0
"""[kg/m^3] nitinol (for the 'disks' mass model: backbone of radius 2 mm, the rest in 8 disks)."""


def read_csv(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [[float(x) if x.strip() else np.nan for x in row] for row in r if row]
    return head, np.asarray(rows)


def read_vicon(folder):
    head, d = read_csv(glob.glob(os.path.join(folder, "dataVicon*.csv"))[0])
    cols = [head.index(f"disk_{i} x (m)") for i in range(5)]
    return d[:, 0], np.stack([d[:, c:c + 3] for c in cols], axis=1)


def read_gauge(folder, side, t0, t1):
    f = glob.glob(os.path.join(folder, f"dataMark10_*_{side}*.csv"))[0]
    _, d = read_csv(f)
    sel = (d[:, 0] >= t0) & (d[:, 0] <= t1)
    return -d[sel, 1]          # tension >= 0 [N]


def mass_nodes(model: str) -> np.ndarray:
    """Mass [kg] lumped at NODES: 'uniform' (0.102 kg along L) or 'disks' (a 2 mm nitinol rod,
    the rest of the 0.102 kg in 8 equal disks at CRL_DISK_X)."""
    h = np.diff(NODES)
    w = np.zeros_like(NODES)
    if model == "uniform":
        lin = C.CRL_MASS / L
        w[:-1] += 0.5 * lin * h
        w[1:] += 0.5 * lin * h
        return w
    m_rod = ROD_DENSITY_NITINOL * math.pi * C.CRL_ROD_RADIUS ** 2 * L
    lin = m_rod / L
    w[:-1] += 0.5 * lin * h
    w[1:] += 0.5 * lin * h
    md = (C.CRL_MASS - m_rod) / len(C.CRL_DISK_X)
    for X in C.CRL_DISK_X:
        w[int(np.argmin(np.abs(NODES - X)))] += md
    return w


def elastica(EI, T0, mu, w, iters=4000, tol=1e-11):
    """Planar hanging elastica: (x, z) at NODES [m] (see the module docstring)."""
    th = np.zeros_like(NODES)
    h = np.diff(NODES)
    for _ in range(iters):
        c, s = np.cos(th), np.sin(th)
        x = np.concatenate([[0], np.cumsum(0.5 * h * (c[1:] + c[:-1]))])
        z = np.concatenate([[0], np.cumsum(0.5 * h * (s[1:] + s[:-1]))])
        S0 = np.cumsum(w[::-1])[::-1]
        S1 = np.cumsum((w * z)[::-1])[::-1]
        Mg = G * (S1 - z * S0)
        k = (R_HOLE * T0 * np.exp(-mu * th) - Mg) / EI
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
    return np.column_stack([np.interp(XT[1:], NODES, x), np.interp(XT[1:], NODES, z)])


# --------------------------------------------------------------------------- holds


def holds(A: Path):
    t0, P0 = read_vicon(A / "statics_0")
    origin = P0[:, 0].mean(axis=0)
    ax = (P0[:, -1] - P0[:, 0]).mean(axis=0)
    ex = ax / np.linalg.norm(ax)
    out = []
    for folder in sorted(glob.glob(str(A / "statics_*_plane_*"))):
        tv, P = read_vicon(folder)
        Tx = read_gauge(folder, "-x", tv[0], tv[-1])
        Ty = read_gauge(folder, "-y", tv[0], tv[-1])
        p = P.mean(axis=0) - origin                      # (5, 3)
        tip_lat = p[-1] - (p[-1] @ ex) * ex
        el = tip_lat / np.linalg.norm(tip_lat)
        plane = np.column_stack([p[1:] @ ex, p[1:] @ el])   # (4, 2) axial, lateral
        oop = np.linalg.norm(p[1:] - np.outer(p[1:] @ ex, ex) - np.outer(p[1:] @ el, el), axis=1).max()
        T = math.hypot(Tx.mean(), Ty.mean())
        out.append(dict(name=os.path.basename(folder), T=T, Tx=Tx.mean(), Ty=Ty.mean(),
                        sdT=math.hypot(Tx.std(), Ty.std()), plane=plane, oop=oop,
                        noise=P.std(axis=0)[1:].max()))
    return out


def fit_ei(hs, w, with_mu=False):
    def res(p):
        EI, mu = p[0], (p[1] if with_mu else 0.0)
        r = []
        for hd in hs:
            x, z = elastica(EI, hd["T"], mu, w)
            r.append((disks_of(x, z) - hd["plane"]).ravel())
        return np.concatenate(r)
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
    tv, P = read_vicon(folder)
    t = tv - tv[0]
    tip = P[:, -1] - P[:, 0]
    ax = tip[-200:].mean(axis=0)
    ex = ax / np.linalg.norm(ax)
    lat = tip - np.outer(tip @ ex, ex)
    # principal lateral direction of the motion
    u, s, vt = np.linalg.svd(lat - lat.mean(axis=0), full_matrices=False)
    q = (lat - lat[-200:].mean(axis=0)) @ vt[0]
    # release: the first sample after which |velocity| exceeds 10 x its final noise
    v = np.gradient(q, t)
    thr = 10 * np.std(v[-200:]) + 1e-3
    i0 = int(np.argmax(np.abs(v) > thr))
    # start the fit two samples after the largest speed of the first swing (hand away)
    i1 = i0 + int(np.argmax(np.abs(v[i0:i0 + 100]))) + 2
    tt, qq = t[i1:] - t[i1], q[i1:]

    def model(p):
        A, zeta, f, ph, c = p
        wn = 2 * math.pi * f
        wd = wn * math.sqrt(1 - zeta ** 2)
        return A * np.exp(-zeta * wn * tt) * np.cos(wd * tt + ph) + c
    # frequency guess from the zero crossings
    zc = np.where(np.diff(np.sign(qq - qq[-300:].mean())) != 0)[0]
    f0 = (len(zc) - 1) / (2 * (tt[zc[-1]] - tt[zc[0]])) if len(zc) > 3 else 1.4
    sol = least_squares(lambda p: model(p) - qq, [np.abs(qq[:50]).max(), 0.01, f0, 0.0, 0.0],
                        bounds=([0, 0, 0.1, -4 * math.pi, -1], [1, 0.5, 20, 4 * math.pi, 1]))
    J = sol.jac
    s2 = float(sol.fun @ sol.fun) / (len(qq) - 5)
    sd = np.sqrt(np.diag(np.linalg.inv(J.T @ J) * s2))
    # the same fit on the first and the second half: the spread says how linear the decay is
    halves = []
    n = len(tt)
    for sl in (slice(0, n // 2), slice(n // 2, n)):
        t_h, q_h = tt[sl], qq[sl]

        def mh(p, t_h=t_h):
            A, zeta, f, ph, c = p
            wn = 2 * math.pi * f
            return A * np.exp(-zeta * wn * t_h) * np.cos(wn * math.sqrt(1 - zeta ** 2) * t_h + ph) + c
        s_h = least_squares(lambda p, q_h=q_h, mh=mh: mh(p) - q_h, sol.x, bounds=([0, 0, 0.1, -1e3, -1], [1, 0.5, 20, 1e3, 1]))
        halves.append(s_h.x)
    return dict(name=os.path.basename(folder), A=sol.x[0], zeta=sol.x[1], f=sol.x[2], sd_zeta=sd[1], sd_f=sd[2],
                rms=math.sqrt(s2), halves=halves, duration=tt[-1])


def ritz_frequency(EI, inertia_scale, w_grav, w_inert, J_disk=0.0, n=8):
    """First bending frequency [Hz] of the hanging cantilever: stiffness EI phi''^2 + N phi'^2
    (N = g x mass below s, from w_grav); inertia inertia_scale x (w_inert phi^2 + J phi'^2 at disks)."""
    s = NODES
    P = np.array([(s / L) ** (j + 2) for j in range(n)])
    dP = np.array([(j + 2) * s ** (j + 1) / L ** (j + 2) for j in range(n)])
    ddP = np.array([(j + 2) * (j + 1) * s ** j / L ** (j + 2) for j in range(n)])
    h = np.gradient(s)
    N = G * (np.cumsum(w_grav[::-1])[::-1] - w_grav)      # weight strictly below s
    K = (ddP * h) @ ddP.T * EI + (dP * h * N) @ dP.T
    M = (P * w_inert) @ P.T
    if J_disk:
        for X in C.CRL_DISK_X:
            i = int(np.argmin(np.abs(s - X)))
            M += J_disk * np.outer(dP[:, i], dP[:, i])
    M *= inertia_scale
    ev = np.linalg.eigvals(np.linalg.solve(M, K))
    return math.sqrt(float(np.min(ev.real))) / (2 * math.pi)


def inertia_ratio(EI, f_meas, w_grav, w_inert):
    lo, hi = 0.1, 10.0
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        if ritz_frequency(EI, mid, w_grav, w_inert) > f_meas:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


# --------------------------------------------------------------------------- processed runs


def runs(D: Path):
    out = []
    for run in sorted(os.listdir(D)):
        r = crl.read_run(D / run)
        y = crl.tendon_displacement(r.theta)
        T, clipped = crl.tensions(r.F)
        rest = np.max(np.abs(y), axis=1) <= C.CRL_REST_Y
        imp = crl.to_recording(r)
        used = [k for k in range(4) if np.max(-y[:, k]) > C.CRL_MIN_PULL]
        out.append(dict(name=run, T0=T[0], T_rest=T[rest].mean(axis=0), sd_rest=T[rest].std(axis=0), used=used,
                        lead=imp.lead, az=imp.frame.azimuth_deg, clipped=clipped))
    return out


def gvs_check(EI, tensions=(2.082, 5.942, 9.977)):
    """Tip of tendoscope's GVS statics (the equivalent rod of crl_before.py, ky=6,kz=6,ex=2,
    tendon 1 pulled, gravity +x) against this elastica at the same EI, frictionless."""
    import json
    import subprocess
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from crl_before import equivalent_robot

    w = mass_nodes("uniform")
    with tempfile.TemporaryDirectory() as d:
        robot = Path(d) / "eq.toml"
        equivalent_robot(robot, EI, 0.0)
        for T in tensions:
            x, z = elastica(EI, T, 0.0, w)
            p = subprocess.run([sys.executable, "-m", "tendoscope", "statics", "--robot", str(robot), "--basis",
                                "ky=6,kz=6,ex=2", "--gravity", "9.81,0,0", "--tension", f"{T},0,0,0", "--json"],
                               capture_output=True, text=True, check=True)
            tip = json.loads(p.stdout)["tip_position"]
            print(f"  T {T:.3f} N: elastica tip ({x[-1] * 1e3:.1f}, {z[-1] * 1e3:.1f}) mm, GVS ({tip[0] * 1e3:.1f}, "
                  f"{tip[1] * 1e3:.1f}) mm, distance {math.hypot(tip[0] - x[-1], tip[1] - z[-1]) * 1e3:.1f} mm")


def main() -> int:
    base = data_dir()
    A = base / "ACQUISITION_1711_vicon-m10"
    hs = holds(A)
    print("== static holds (tension at the gauge, bending plane fit)")
    for h in hs:
        print(f"  {h['name']:26s} T {h['T']:.3f} N (sd {h['sdT']:.3f}), tip lateral {h['plane'][-1, 1] * 1e3:.1f} mm,"
              f" out of plane {h['oop'] * 1e3:.1f} mm, mocap sd {h['noise'] * 1e3:.2f} mm")
    for model in ("uniform", "disks"):
        w = mass_nodes(model)
        print(f"== EI, mass model '{model}'")
        per = {}
        for plane in ("xz", "yz", "diagonal"):
            sub = [h for h in hs if f"_{plane}_" in h["name"]]
            (EI,), (sd,), rms = fit_ei(sub, w)
            (EI2, mu2), (sd2, sdmu), rms2 = fit_ei(sub, w, with_mu=True)
            per[plane] = (EI, sd, EI2, sd2, mu2, sdmu)
            print(f"  {plane:8s} mu=0: EI {EI:.4f} +- {sd:.4f} N m^2 (rms {rms * 1e3:.1f} mm) | "
                  f"EI {EI2:.4f} +- {sd2:.4f}, mu {mu2:.3f} +- {sdmu:.3f} (rms {rms2 * 1e3:.1f} mm)")
        (EI,), (sd,), rms = fit_ei(hs, w)
        (EI2, mu2), (sd2, sdmu), rms2 = fit_ei(hs, w, with_mu=True)
        spread = np.std([v[0] for v in per.values()], ddof=1)
        spread2 = np.std([v[2] for v in per.values()], ddof=1)
        print(f"  all      mu=0: EI {EI:.4f} +- {sd:.4f} (fit) +- {spread:.4f} (plane spread), rms {rms * 1e3:.1f} mm | "
              f"EI {EI2:.4f} +- {sd2:.4f} (fit) +- {spread2:.4f} (spread), mu {mu2:.3f} +- {sdmu:.3f}, rms {rms2 * 1e3:.1f} mm")
        per["all"] = (EI, sd, EI2, sd2, mu2, sdmu)
        if model == "uniform":
            fits = per
    print("== cross-check: tendoscope GVS statics against the elastica")
    gvs_check(fits["all"][0])
    print("== tip releases (damped sinusoid on the tip's lateral displacement)")
    rel = [release(str(f)) for f in sorted(glob.glob(str(A / "tip_release*")))]
    for r in rel:
        hz = ", ".join(f"f {p[2]:.4f} Hz zeta {p[1]:.4f}" for p in r["halves"])
        print(f"  {r['name']:18s} f {r['f']:.4f} +- {r['sd_f']:.4f} Hz, zeta {r['zeta']:.4f} +- {r['sd_zeta']:.4f}, "
              f"A {r['A'] * 1e3:.0f} mm, fit rms {r['rms'] * 1e3:.2f} mm over {r['duration']:.0f} s; halves: {hz}")
    f_m = float(np.mean([r["f"] for r in rel]))
    z_m = float(np.mean([r["zeta"] for r in rel]))
    print("== effective moving inertia (Ritz, hanging cantilever; gravity load from 0.102 kg)")
    wu, wd = mass_nodes("uniform"), mass_nodes("disks")
    for label, (EI, sd) in (("EI (mu=0)", fits["all"][:2]), ("EI (with mu)", fits["all"][2:4]),
                            ("authors' EI", (C.CRL_AUTHORS_EI, 0.0))):
        for wname, wg in (("uniform", wu), ("disks", wd)):
            f_pred = ritz_frequency(EI, 1.0, wg, wg)
            ratio = inertia_ratio(EI, f_m, wg, wg)
            lo = inertia_ratio(EI - sd, f_m, wg, wg) if sd else ratio
            hi = inertia_ratio(EI + sd, f_m, wg, wg) if sd else ratio
            print(f"  {label:13s} {EI:.4f}, mass '{wname}': f(0.102 kg) {f_pred:.3f} Hz vs measured {f_m:.3f} Hz -> "
                  f"inertia x {ratio:.3f} ({min(lo, hi):.3f}..{max(lo, hi):.3f} for EI +- sd)")
    EI = fits["all"][0]
    I_real = math.pi * C.CRL_ROD_RADIUS ** 4 / 4
    wg = wu
    # Kelvin-Voigt damping: zeta = (eta / E) omega / 2 x (elastic share of the modal stiffness)
    f_el = ritz_frequency(EI, 1.0, np.zeros_like(wg), wg)
    f_all = ritz_frequency(EI, 1.0, wg, wg)
    share = (f_el / f_all) ** 2
    E = EI / I_real
    eta = 2 * z_m * E / (2 * math.pi * f_m) / share
    print(f"== damping: zeta {z_m:.4f}; elastic share of the modal stiffness {share:.2f}; "
          f"E = EI / I(r = 2 mm) = {E:.3g} Pa -> Kelvin-Voigt eta {eta:.3g} Pa s "
          f"(for a rod with another I scale eta with E); modal c = 2 zeta omega = {2 * z_m * 2 * math.pi * f_m:.4f} 1/s")
    print("== processed runs: tension at the rest samples (|y| <= 2 mm), motion-capture lead")
    for r in runs(base / "20260127"):
        used = "".join(str(k + 1) for k in r["used"])
        Tr = ", ".join(f"T{k + 1} {r['T_rest'][k]:.2f}+-{r['sd_rest'][k]:.2f}" for k in r["used"])
        T0 = ", ".join(f"T{k + 1} {r['T0'][k]:.2f}" for k in r["used"])
        print(f"  {r['name']:28s} tendons {used}: at t=0 {T0}; at rest {Tr} N; lead {r['lead'] * 1e3:.1f} ms; "
              f"clipped {r['clipped']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
