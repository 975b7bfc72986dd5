"""Tension-driven quasi-static forward model of the crl-tdcr robot on the CRL development runs:
GVS statics under the measured tensions alone (no length readings), every ``--stride``-th
motion-capture sample, against the motion-capture tip. The like-for-like comparison with the
dataset authors' own forward model (their GVS simulation fed with the measured tensions:
16.5 mm mean on plane_x_angle_150_speed_1, 21.3 mm on circle_angle_150_speed_1; README of
the subset). Dataset: no licence; read from ../shared/data/crl-tdcr, prints summaries only.

    python benchmarks/crl_forward.py [--robot crl-tdcr] [--basis ky=4,kz=4] [--stride 10]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from crl_before import RUNS, data_dir  # noqa: E402

from tendoscope.experiment import crl  # noqa: E402
from tendoscope.model.gvs import GVSModel, Loads  # noqa: E402
from tendoscope.setups import crl as C  # noqa: E402
from tendoscope.setups import resolve_robot  # noqa: E402
from tendoscope.simulation.statics import solve_statics  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="crl-tdcr")
    ap.add_argument("--basis", default="ky=4,kz=4")
    ap.add_argument("--stride", type=int, default=10)
    ap.add_argument("--runs", default=",".join(RUNS))
    a = ap.parse_args()
    m = GVSModel(resolve_robot(a.robot), a.basis, Loads(gravity=C.CRL_GRAVITY))
    D = data_dir() / "20260127"
    for run in a.runs.split(","):
        raw = crl.read_run(D / run)
        imp = crl.to_recording(raw, mocap_delay="auto")
        rec, lead = imp.recording, imp.lead
        g = np.where(np.all(np.isfinite(rec.tip), axis=1))[0][::a.stride]
        q = None
        err = []
        for i in g:
            k = int(np.argmin(abs(rec.t - rec.mocap_t[i])))
            st = solve_statics(m, rec.u_a[k], q0=q)
            q = st.q
            err.append(np.linalg.norm(m.tip(q)[0] - rec.tip[i]))
        e = np.array(err) * 1e3
        print(f"{run}: {len(e)} samples, mocap lead {lead * 1e3:.1f} ms; tip error mean {e.mean():.1f} mm, "
              f"RMS {np.sqrt(np.mean(e ** 2)):.1f} mm, max {e.max():.1f} mm", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
