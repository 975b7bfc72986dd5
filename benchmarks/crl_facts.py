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

import glob
import math
import os
import sys
from pathlib import Path

import numpy as np
from crl_before import data_dir  # noqa: F401  (one lookup of the dataset; crl_identify uses it too)

from tendoscope.experiment import crl
from tendoscope.experiment.crl_identify import (  # noqa: F401  (one source: the identification module)
    NODES,
    disks_of,
    elastica,
    fit_ei,
    holds,
    read_csv,
    read_gauge,
    read_vicon,
    release,
    ritz_frequency,
)
from tendoscope.setups import crl as C

G = 9.81
L = C.CRL_LENGTH
R_HOLE = C.CRL_HOLE_RADIUS
XT = np.array(C.CRL_TRACKED_X)
ROD_DENSITY_NITINOL = 6450.0
"""[kg/m^3] nitinol (for the 'disks' mass model: backbone of radius 2 mm, the rest in 8 disks)."""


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
