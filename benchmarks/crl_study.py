"""Where the remaining tip error of crl-tdcr comes from (issue 17): one process, many variants
of the robot and the observer on the CRL development runs, one table line each.

The CRL dataset (github aGotelli/dataset_CR_dynamics) has NO licence: read from
../shared/data/crl-tdcr (or $TENDOSCOPE_CRL_DATA); prints summaries only.

    python benchmarks/crl_study.py VARIANT [VARIANT ...] [--estimators sdre,ekf] [--runs ...]

A VARIANT is ``name`` or ``name:key=value;key=value`` with keys
``compliance`` [m/N] (every tendon), ``mu``, ``friction`` (capstan|hysteretic),
``presliding`` [m], ``basis``, ``Q``, ``R``, ``alpha``, ``mn`` (EKF measurement noise [m]),
``pn`` (EKF process noise), ``slack`` [N], ``delay`` [s] (mocap shift; default the
estimated lead), ``ei`` (scale of E), ``x0``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from crl_before import RUNS, data_dir  # noqa: E402

from tendoscope.estimation.setup import ObserverSettings  # noqa: E402
from tendoscope.experiment import crl  # noqa: E402
from tendoscope.experiment.evaluation import estimate_recording  # noqa: E402
from tendoscope.setups import resolve_robot  # noqa: E402

_REC: dict = {}


def recording(run: str, delay):
    key = (run, delay)
    if key not in _REC:
        raw = crl.read_run(data_dir() / "20260127" / run)
        _REC[key] = crl.to_recording(raw, mocap_delay="auto" if delay is None else float(delay)).recording
    return _REC[key]


def robot_variant(base, kv: dict):
    r = resolve_robot(base)
    tk = {}
    for k in ("compliance", "mu", "friction", "presliding"):
        if k in kv:
            tk[k] = kv[k] if k == "friction" else float(kv[k])
    if "comp" in kv:   # per tendon: comma list
        cs = [float(v) for v in kv["comp"].split(",")]
        tendons = tuple(replace(t, compliance=c, **tk) for t, c in zip(r.tendons, cs, strict=True))
    else:
        tendons = tuple(replace(t, **tk) for t in r.tendons)
    rod = r.rod
    if "ei" in kv:
        rod = replace(rod, E=rod.E * float(kv["ei"]))
    if "eta" in kv:
        rod = replace(rod, eta=float(kv["eta"]))
    return replace(r, tendons=tendons, rod=rod)


def parse_variant(text: str):
    name, _, rest = text.partition(":")
    kv = dict(p.split("=", 1) for p in rest.split(";") if p)
    return name, kv


def backlash(y, h, delta):
    """``y - h s`` with ``s`` the Dahl state of the motor-side sliding ``dy`` (pre-sliding
    ``delta`` [m]): a transmission play of half-width ``h`` [m] between motor and robot."""
    out = np.array(y, dtype=float)
    s = np.zeros(y.shape[1])
    for k in range(1, len(y)):
        d = y[k] - y[k - 1]
        sg = np.sign(d)
        s = np.where(d != 0, sg + (s - sg) * np.exp(-np.abs(d) / delta), s)
        out[k] = y[k] - h * s
    return out


def run_one(robot, run, est, kv):
    rec = recording(run, kv.get("delay"))
    if "back" in kv:
        rec = replace(rec, y_a=backlash(rec.y_a, float(kv["back"]), float(kv.get("bdelta", 1e-3))))
    opts = dict(estimator=est, basis=kv.get("basis", "pod:dof=4"))
    num = {"Q": "Q", "R": "R", "alpha": "alpha", "mn": "measurement_noise", "pn": "process_noise",
           "slack": "slack_tension"}
    for k, f in num.items():
        if k in kv:
            v = kv[k]
            opts[f] = float(v) if "," not in v else tuple(float(x) for x in v.split(","))
    if est == "sdre":
        for f in ("measurement_noise", "process_noise"):
            opts.pop(f, None)
    else:
        for f in ("Q", "R", "alpha"):
            opts.pop(f, None)
    if "x0" in kv:
        opts["x0"] = kv["x0"]
    rep = estimate_recording(rec, robot, ObserverSettings(**opts))
    e = rep.tip_error * 1e3
    mk = [m["mean_error_m"] * 1e3 if m["mean_error_m"] is not None else float("nan") for m in rep.marker_errors]
    return rep, e, mk


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--robot", default="crl-tdcr")
    ap.add_argument("--estimators", default="sdre,ekf")
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--save", default=None, help="folder: save t, tip estimate, truth per run (npz)")
    a = ap.parse_args()
    for v in a.variants:
        name, kv = parse_variant(v)
        robot = robot_variant(a.robot, kv)
        for est in a.estimators.split(","):
            means = []
            line = []
            for run in a.runs.split(","):
                try:
                    rep, e, mk = run_one(robot, run, est, kv)
                except Exception as exc:  # noqa: BLE001 (a study: report and go on)
                    line.append(f"{run[:7]} FAILED {exc!s:.80}")
                    continue
                means.append(e.mean())
                line.append(f"{run[:7]} {e.mean():5.1f}/{np.sqrt(np.mean(e ** 2)):5.1f}/{e.max():5.1f} "
                            f"[{', '.join(f'{m:.1f}' for m in mk)}] rt {rep.real_time_ratio:.3f}")
                if a.save:
                    Path(a.save).mkdir(parents=True, exist_ok=True)
                    np.savez(Path(a.save) / f"{name}_{est}_{run}.npz", t=rep.truth_t, est=rep.tip_at_truth,
                             truth=rep.truth_tip, T=-rep.recording.u_a, y=rep.recording.y_a, tk=rep.t,
                             q=rep.q)
            print(f"{name:14s} {est:4s} avg {np.mean(means) if means else float('nan'):5.1f} | " + " | ".join(line),
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
