"""The current estimators on the CRL development runs, with the nearest robot the current
robot-file format allows (issue 17, 'before' table of docs/real-robot.md).

The CRL dataset (Continuum Robotics Laboratory, University of Toronto, github
aGotelli/dataset_CR_dynamics) has NO licence: this script reads it from
../shared/data/crl-tdcr (or $TENDOSCOPE_CRL_DATA) and writes only to --work (default a
temporary folder); nothing it writes may be committed.

    python benchmarks/crl_before.py [--ei 0.092] [--eta ETA] [--estimators sdre,ekf,ukf]

The robot: the 37.5 mm holes of the real robot on its 2 mm backbone are refused ("a hole
within 5 local radii"), so the backbone is replaced by the thinnest rod the check allows
(radius 7.5 mm x 1.001) with E chosen to keep EI, rho to keep the 0.102 kg mass, the
Kelvin-Voigt eta from the measured damping ratio (``eta = 2 zeta E / omega``), 8 disks
every 6 cm with the holes at 0, 90, 180, 270 deg (setups.crl), frictionless.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tendoscope.setups import crl as C

RUNS = ("plane_x_angle_150_speed_1", "plane_y_angle_150_speed_1", "circle_angle_150_speed_1")
R_EQ = 0.0075 * 1.001
"""[m] the thinnest rod whose 5-local-radii hole limit admits a 37.5 mm hole."""


def estimate_json(cmd, timeout: float) -> dict:
    """The last JSON line of a ``tendoscope estimate --json`` subprocess, or ``{"error": ...}``."""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout {timeout:g} s"}
    out = p.stdout.strip().splitlines()
    return json.loads(out[-1]) if p.returncode == 0 and out else {"error": (p.stderr or p.stdout)[-300:]}


def data_dir() -> Path:
    env = os.environ.get("TENDOSCOPE_CRL_DATA")
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[1]
    for c in (repo.parent / "shared" / "data" / "crl-tdcr", repo.parent.parent / "shared" / "data" / "crl-tdcr"):
        if c.is_dir():
            return c
    sys.exit("CRL dataset not found: set TENDOSCOPE_CRL_DATA")


def equivalent_robot(path: Path, EI: float, eta: float, mu: float = 0.0) -> None:
    """Write the equivalent-rod robot file (see the module docstring)."""
    EI, eta, mu = float(EI), float(eta), float(mu)
    I = math.pi * R_EQ ** 4 / 4
    E = EI / I
    rho = C.CRL_MASS / (math.pi * R_EQ ** 2 * C.CRL_LENGTH)
    X = [round(x, 10) for x in C.CRL_DISK_X]
    lines = ['[robot]', 'name = "crl-equivalent"', '', '[rod]', f'L = {C.CRL_LENGTH}', f'E = {E!r}', 'nu = 0.5',
             f'rho = {rho!r}', f'eta = {eta!r}', 'law = "linear"', '', '[rod.radius]', 'kind = "taper"',
             f'r_base = {R_EQ!r}', f'r_tip = {R_EQ!r}', '']
    for k, a_deg in enumerate(C.CRL_HOLE_ANGLES_DEG):
        a = math.radians(a_deg)
        off = [round(C.CRL_HOLE_RADIUS * math.cos(a), 12), round(C.CRL_HOLE_RADIUS * math.sin(a), 12)]
        lines += ['[[tendon]]', 'kind = "disks"', f'name = "tendon{k + 1}"', f'X = {X}',
                  f'offsets = {[off] * len(X)}', f'mu = {mu!r}', f'base_offset = {off}', '']
    path.write_text("\n".join(lines))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ei", type=float, default=C.CRL_AUTHORS_EI, help="bending stiffness [N m^2]")
    ap.add_argument("--zeta", type=float, default=0.006, help="damping ratio of the first mode [-]")
    ap.add_argument("--freq", type=float, default=1.41, help="first-mode frequency [Hz] (for eta)")
    ap.add_argument("--estimators", default="sdre,ekf,ukf")
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--mocap-delay", default="auto")
    ap.add_argument("--work", default=None, help="folder for the converted runs and outputs (not committed)")
    ap.add_argument("--timeout", type=float, default=1800.0)
    a = ap.parse_args()
    work = Path(a.work or tempfile.mkdtemp(prefix="crl-before-"))
    work.mkdir(parents=True, exist_ok=True)
    I = math.pi * R_EQ ** 4 / 4
    eta = 2 * a.zeta * (a.ei / I) / (2 * math.pi * a.freq)
    robot = work / "crl-equivalent.toml"
    equivalent_robot(robot, a.ei, eta)
    print(f"robot {robot}: EI {a.ei:g} N m^2, eta {eta:.4g} Pa s (zeta {a.zeta:g} at {a.freq:g} Hz)", flush=True)
    D = data_dir() / "20260127"
    rows = []
    for run in a.runs.split(","):
        rec = work / f"{run}.csv"
        subprocess.run([sys.executable, "-m", "tendoscope", "convert", "crl", str(D / run), "-o", str(rec),
                        "--overwrite", "--mocap-delay", a.mocap_delay], check=True)
        for est in a.estimators.split(","):
            cmd = [sys.executable, "-m", "tendoscope", "estimate", str(rec), "--robot", str(robot),
                   "--estimator", est, "--json", "--no-progress"]
            res = estimate_json(cmd, a.timeout)
            rows.append((run, est, res))
            if "error" in res:
                print(f"{run} {est}: FAILED {res['error']!r}", flush=True)
            else:
                mk = ", ".join(f"{m['mean_error_m'] * 1e3:.1f}" for m in res["marker_errors"])
                print(f"| {run} | {est} | {res['mean_tip_error_m'] * 1e3:.1f} | {res['rms_tip_error_m'] * 1e3:.1f} | "
                      f"{res['max_tip_error_m'] * 1e3:.1f} | {mk} | {res['real_time_ratio']:.3f} | {res['basis']} |",
                      flush=True)
    (work / "before.json").write_text(json.dumps([{"run": r, "estimator": e, **res} for r, e, res in rows]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
