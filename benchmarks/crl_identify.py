"""Identify the shipped robot ``crl-tdcr`` (src/tendoscope/data/crl-tdcr.toml) from the files of
the CRL development subset ONLY (issue 17 item 4): the 14 static tension holds and the two tip
releases of ``ACQUISITION_1711_vicon-m10``. Prints each parameter with its uncertainty and,
with ``--write PATH``, the robot file with its provenance.

The CRL dataset (Continuum Robotics Laboratory, University of Toronto, github
aGotelli/dataset_CR_dynamics) has NO licence: the script reads ../shared/data/crl-tdcr (or
$TENDOSCOPE_CRL_DATA) and prints summary figures only.

    python benchmarks/crl_identify.py [--write src/tendoscope/data/crl-tdcr.toml]

Models (independent of tendoscope's GVS code; those of benchmarks/crl_facts.py):

- Mass: the stated 2 mm backbone of nitinol (``CRL_ROD_DENSITY``), 8 equal spacer disks
  ``m_u`` every 6 cm, plus an extra ``m_c`` on the last disk (the tendon anchors and the
  tip's marker cluster), with the stated total 0.102 kg: ``m_rod + 8 m_u + m_c = 0.102``. One
  unknown, ``m_c``. The disks are thin disks of radius ``CRL_DISK_RADIUS``:
  ``J_ax = m R^2 / 2``, ``J_d = m R^2 / 4``.
- Holds -> EI (and mu): the planar hanging elastica with the capstan law, the weight of the
  mass model above (fit on the 4 tracked disks of all 14 holds).
- Releases -> frequency and damping ratio (damped sinusoid on the tip).
- ``m_c``: the Rayleigh-Ritz first frequency of the hanging cantilever (EI from the holds with
  the same mass model, gravity tension from that mass, disk rotary inertia) equals the
  measured one. EI and ``m_c`` are solved together (the holds' EI depends on where the weight
  sits).
- Damping: Kelvin-Voigt ``eta = 2 zeta E / (omega s)``, ``s`` the elastic share of the modal
  stiffness (gravity gives the rest).

Uncertainties: EI from the fit and the spread of the three bending planes' fits, propagated
into ``m_c`` with the frequency's spread (finite differences); mu its fit sd; zeta the spread
of the two releases.
"""

from __future__ import annotations

import argparse
import glob
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import crl_facts as F  # noqa: E402

from tendoscope.setups import crl as C  # noqa: E402

TRACKED_DISKS = (0.48,)
"""[m] the disk that carries the extra mass ``m_c``: the last disk, with the four tendon anchors
and the tip's marker cluster. (The stated 0.102 kg cannot give the measured 1.421 Hz with the
extra mass on all four tracked disks: even all 63 g of disk mass there gives a higher
frequency; only mass at the tip brings it down that far.)"""


def disk_masses(m_c: float) -> np.ndarray:
    """Masses [kg] of the 8 spacer disks at CRL_DISK_X for a marker-cluster mass ``m_c``."""
    m_rod = C.CRL_ROD_DENSITY * math.pi * C.CRL_ROD_RADIUS ** 2 * C.CRL_LENGTH
    m_u = (C.CRL_MASS - m_rod - len(TRACKED_DISKS) * m_c) / len(C.CRL_DISK_X)
    if m_u < 0:
        raise ValueError(f"marker mass {m_c} kg leaves negative disk masses")
    return np.array([m_u + (m_c if any(abs(x - X) < 1e-9 for X in TRACKED_DISKS) else 0.0) for x in C.CRL_DISK_X])


def node_masses(m_c: float) -> np.ndarray:
    """Masses [kg] lumped at crl_facts.NODES: the rod's share plus the disks."""
    h = np.diff(F.NODES)
    w = np.zeros_like(F.NODES)
    lin = C.CRL_ROD_DENSITY * math.pi * C.CRL_ROD_RADIUS ** 2
    w[:-1] += 0.5 * lin * h
    w[1:] += 0.5 * lin * h
    for X, m in zip(C.CRL_DISK_X, disk_masses(m_c), strict=True):
        w[int(np.argmin(np.abs(F.NODES - X)))] += m
    return w


def frequency(EI: float, m_c: float) -> float:
    """Ritz first frequency [Hz] with the disks' diametral inertia at their nodes."""
    w = node_masses(m_c)
    # crl_facts.ritz_frequency adds one J_disk at every disk; use the mean (the disks' J_d
    # differ only by the marker clusters, and the rotary term is < 1 % of the modal inertia)
    J = float(np.mean(disk_masses(m_c))) * C.CRL_DISK_RADIUS ** 2 / 4
    return F.ritz_frequency(EI, 1.0, w, w, J_disk=J)


def solve_mc(hs, f_meas: float, EI_shift: float = 0.0, iters: int = 6, with_mu: bool = True):
    """``(m_c, EI)`` such that EI fits the holds with the mass model of ``m_c`` and the Ritz
    frequency equals ``f_meas``; ``EI_shift`` is added to the fitted EI (sensitivity)."""
    m_max = (C.CRL_MASS - C.CRL_ROD_DENSITY * math.pi * C.CRL_ROD_RADIUS ** 2 * C.CRL_LENGTH) / len(TRACKED_DISKS)
    m_c, EI = 0.5 * m_max, 0.09
    for _ in range(iters):
        EI = F.fit_ei(hs, node_masses(m_c), with_mu=with_mu)[0][0] + EI_shift
        lo, hi = 0.0, m_max * (1 - 1e-9)
        if frequency(EI, hi) > f_meas:
            raise SystemExit(f"even {hi:.4f} kg per marker cluster does not bring the frequency down to {f_meas} Hz")
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if frequency(EI, mid) > f_meas:
                lo = mid
            else:
                hi = mid
        new = 0.5 * (lo + hi)
        if abs(new - m_c) < 1e-7:
            m_c = new
            break
        m_c = new
    return m_c, EI


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", help="write the robot file here")
    a = ap.parse_args()
    A = F.data_dir() / "ACQUISITION_1711_vicon-m10"
    hs = F.holds(A)
    rel = [F.release(str(f)) for f in sorted(glob.glob(str(A / "tip_release*")))]
    f_m = float(np.mean([r["f"] for r in rel]))
    sd_f = float(np.std([r["f"] for r in rel], ddof=1))
    z_m = float(np.mean([r["zeta"] for r in rel]))
    sd_z = float(np.std([r["zeta"] for r in rel], ddof=1))
    print(f"releases: f = {f_m:.4f} +- {sd_f:.4f} Hz, zeta = {z_m:.4f} +- {sd_z:.4f} ({len(rel)} releases, spread)")

    # EI and mu jointly (the capstan fit describes the holds better with this mass model:
    # residual printed below against the frictionless fit)
    m_c, EI = solve_mc(hs, f_m)
    w = node_masses(m_c)
    (EI_0,), _, rms0 = F.fit_ei(hs, w)
    (EI_f, mu), (sd_fit, sd_mu), rms = F.fit_ei(hs, w, with_mu=True)
    per = []
    for plane in ("xz", "yz", "diagonal"):
        sub = [h for h in hs if f"_{plane}_" in h["name"]]
        per.append(F.fit_ei(sub, w, with_mu=True)[0][0])
    sd_plane = float(np.std(per, ddof=1))
    sd_EI = math.hypot(sd_fit, sd_plane)
    EI2, rms2 = EI_0, rms0
    # sensitivity of m_c to EI and to f (one-sided finite differences at the solution)
    dEI = sd_EI
    m_hi, _ = solve_mc(hs, f_m, EI_shift=dEI, iters=1)
    dm_dEI = (m_hi - m_c) / dEI
    dm_df = 0.0
    lo, hi = 0.0, m_c * 2
    target = f_m + sd_f
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if frequency(EI, mid) > target:
            lo = mid
        else:
            hi = mid
    dm_df = (0.5 * (lo + hi) - m_c) / sd_f
    sd_mc = math.hypot(dm_dEI * sd_EI, dm_df * sd_f)
    md = disk_masses(m_c)
    m_rod = C.CRL_ROD_DENSITY * math.pi * C.CRL_ROD_RADIUS ** 2 * C.CRL_LENGTH
    print(f"mass: rod {m_rod * 1e3:.1f} g (2 mm nitinol, {C.CRL_ROD_DENSITY:g} kg/m^3), 8 disks {md.min() * 1e3:.2f} g "
          f"each plus m_c = {m_c * 1e3:.2f} +- {sd_mc * 1e3:.2f} g on the last disk "
          f"(total {(m_rod + md.sum()) * 1e3:.1f} g)")
    print(f"EI = {EI_f:.4f} +- {sd_EI:.4f} N m^2 (fit sd {sd_fit:.4f}, plane spread {sd_plane:.4f}; "
          f"xz/yz/diag {per[0]:.4f}/{per[1]:.4f}/{per[2]:.4f}); hold residual {rms * 1e3:.2f} mm rms")
    print(f"mu = {mu:.3f} +- {sd_mu:.3f} (joint fit); frictionless fit with the same masses: EI = {EI2:.4f}, "
          f"residual {rms2 * 1e3:.2f} mm rms")
    f_chk = frequency(EI_f, m_c)
    print(f"Ritz frequency at the identified EI and masses: {f_chk:.4f} Hz (target {f_m:.4f})")
    I = math.pi * C.CRL_ROD_RADIUS ** 4 / 4
    E = EI_f / I
    f_el = F.ritz_frequency(EI_f, 1.0, np.zeros_like(w), w)
    share = (f_el / f_chk) ** 2
    eta = 2 * z_m * E / (2 * math.pi * f_m) / share
    sd_eta = eta * sd_z / z_m
    print(f"E = EI / I(r = 2 mm) = {E:.4g} +- {E * sd_EI / EI_f:.2g} Pa; elastic share {share:.3f}; "
          f"eta = {eta:.4g} +- {sd_eta:.2g} Pa s")
    JR = C.CRL_DISK_RADIUS ** 2
    if a.write:
        prov = [
            "# crl-tdcr: the CRL tendon-driven continuum robot (Continuum Robotics Laboratory, University of",
            "# Toronto; dataset github.com/aGotelli/dataset_CR_dynamics, no licence: evaluation only).",
            "# Identified by benchmarks/crl_identify.py ONLY from the development subset",
            "# (ACQUISITION_1711_vicon-m10: 14 static tension holds, 2 tip releases); docs/real-robot.md.",
            "# Stated (dataset paper/README): L 0.48 m, backbone radius 2 mm, 8 disks every 6 cm, holes at",
            "# 37.5 mm, total mass 0.102 kg, hanging tip-down (use gravity 9.81, 0, 0).",
            f"# EI = {EI_f:.5f} +- {sd_EI:.5f} N m^2 from the holds (planar hanging elastica with capstan",
            f"#   friction, this file's mass distribution; {rms * 1e3:.2f} mm rms); E = EI / I(r = 2 mm) = {E:.4g} Pa.",
            f"# rho = {C.CRL_ROD_DENSITY:g} kg/m^3 (nitinol, literature; setups.crl.CRL_ROD_DENSITY): rod mass {m_rod * 1e3:.1f} g.",
            f"# disk masses: 8 equal disks {md.min() * 1e3:.3f} g plus {m_c * 1e3:.2f} +- {sd_mc * 1e3:.2f} g on the last disk",
            "#   (tendon anchors, tip marker cluster), so that the total is 0.102 kg and the",
            f"#   hanging cantilever's first frequency is the releases' {f_m:.4f} +- {sd_f:.4f} Hz (Rayleigh-Ritz).",
            f"# disk inertia: thin disks of radius {C.CRL_DISK_RADIUS} m (assumed, setups.crl.CRL_DISK_RADIUS):",
            "#   J_ax = m R^2 / 2, J_d = m R^2 / 4 (< 1 % of the first mode's inertia).",
            f"# eta = {eta:.4g} +- {sd_eta:.2g} Pa s from the releases' damping ratio {z_m:.4f} +- {sd_z:.4f}",
            f"#   (Kelvin-Voigt, elastic share {share:.2f} of the modal stiffness).",
            f"# mu = {mu:.3f} +- {sd_mu:.3f} from the holds, jointly with EI (frictionless: EI {EI2:.4f},",
            f"#   {rms2 * 1e3:.2f} mm rms).",
            f"# nu = {C.CRL_ROD_NU:g} (nitinol, literature; bending data cannot give it). law = linear (small strains).",
            "# Not modelled: tendon compliance, slack, pretension (per-run states; docs/real-robot.md).",
        ]
        from tendoscope.model.robot import DiskTendon, Robot, Rod, SpacerDisks, Taper
        from tendoscope.model.robotfile import dump_robot

        rod = Rod(C.CRL_LENGTH, Taper(C.CRL_ROD_RADIUS, C.CRL_ROD_RADIUS), float(f"{E:.5g}"), C.CRL_ROD_NU,
                  C.CRL_ROD_DENSITY, float(f"{eta:.4g}"), "linear")
        X = tuple(round(x, 10) for x in C.CRL_DISK_X)
        mdr = tuple(float(f"{m:.5g}") for m in md)
        disks = SpacerDisks((0.0, *X), (0.0, *mdr), tuple(0.5 * m * JR for m in (0.0, *mdr)),
                            tuple(0.25 * m * JR for m in (0.0, *mdr)), C.CRL_DISK_RADIUS)
        tendons = []
        for k, a_deg in enumerate(C.CRL_HOLE_ANGLES_DEG):
            ang = math.radians(a_deg)
            off = (round(C.CRL_HOLE_RADIUS * math.cos(ang), 12), round(C.CRL_HOLE_RADIUS * math.sin(ang), 12))
            tendons.append(DiskTendon(X=X, offsets=(off,) * len(X), mu=float(f"{mu:.3g}"), base_offset=off,
                                      name=f"tendon{k + 1}"))
        robot = Robot(rod, tuple(tendons), name="crl-tdcr", disks=disks)
        text = "\n".join(prov) + "\n" + dump_robot(robot)
        Path(a.write).write_text(text)
        print(f"wrote {a.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
