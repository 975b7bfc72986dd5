"""Calibration of friction, tendon compliance and the load cell from one loading-unloading sweep
of the independent plant, and the estimation error before and after (docs/friction.md,
"Calibration from one sweep").

    # 1. a sweep of the bench (plant with known effects) as a recording CSV + its truth robot
    PYTHONPATH=src python benchmarks/friction_calibration.py sweep OUT_PREFIX [--elements N] [--disks N]
    # 2. a random-pull run of the same bench (truth npz, benchmarks/friction_estimation.py format)
    PYTHONPATH=src python benchmarks/friction_calibration.py run OUT.npz SEED DURATION [--elements N]
    # 3. identify from the sweep, estimate the run uncalibrated and calibrated
    PYTHONPATH=src python benchmarks/friction_calibration.py study OUT_PREFIX RUN.npz [...]

The bench: the prototype (mu 0.1, pre-sliding 0.5 mm, hysteretic), tendon compliance 0.5 mm/N,
load cell gain 1.03 and offset 0.06 N (issue 18's figures) unless changed by the options.
"""

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot

BENCH = {"mu": 0.1, "presliding": PROTOTYPE_PRESLIDING, "compliance": 0.5e-3, "load_gain": 1.03,
         "load_offset": 0.06}
"""The bench's true tendon parameters (issue 18's figures)."""

SWEEP_LEVELS = [1, 2, 3, 4, 5, 6, 7, 6.8, 6.5, 6, 5, 4, 3, 2, 1, 0, 0.2, 0.5, 1, 2, 3, 4,
                3.8, 3.5, 3, 2]
"""Tension levels [N] of the calibration sweep 0 -> 7 -> 0 -> 4 -> 2 N: 1 N steps, with small
steps right after each reversal, where the friction turns within a few pre-sliding lengths
(what makes the pre-sliding length visible)."""


def bench_robot(n_disks=10, **over):
    p = {**BENCH, **over}
    rob = prototype_robot(n_disks=n_disks, mu=p["mu"], friction="hysteretic", presliding=p["presliding"])
    t = replace(rob.tendons[0], compliance=p["compliance"], load_gain=p["load_gain"],
                load_offset=p["load_offset"])
    return rob.replace(tendons=(t,), name="bench")


def nominal_robot(n_disks=10):
    """What a lab starts from: the prototype file (capstan friction, rigid tendon, ideal cell)."""
    return prototype_robot(n_disks=n_disks)


def cmd_sweep(a):
    from tendoscope.experiment.recording import save_recording
    from tendoscope.model.robotfile import save_robot
    from tendoscope.plant.sweeps import record_sweep

    rob = bench_robot(a.disks)
    levels = np.array(a.levels if a.levels else SWEEP_LEVELS, dtype=float)[:, None]
    rec, tr = record_sweep(rob, levels, a.ramp, a.hold, element_length=rob.rod.L / a.elements,
                           gravity=PROTOTYPE_GRAVITY, seed=a.seed)
    save_recording(a.out + ".csv", rec)
    save_robot(rob, a.out + "-truth.toml")
    save_robot(nominal_robot(a.disks), a.out + "-nominal.toml")
    np.savez(a.out + "-truth.npz", **tr)
    print(f"{a.out}.csv: {len(rec.t)} samples, {tr['n_elements']} elements, {tr['wall_time_s']:.0f} s")


def cmd_run(a):
    from tendoscope.experiment.synthetic import MARKER_FRACTIONS, RandomPull
    from tendoscope.plant import recordings as pr

    rob = bench_robot(a.disks)
    pull = RandomPull(seed=a.seed, duration=a.duration, T_min=0.0, T_max=a.tmax)
    t0 = time.perf_counter()
    rec, tr = pr.record(rob, pull, a.duration, gravity=PROTOTYPE_GRAVITY, seed=a.seed,
                        marker_fractions=MARKER_FRACTIONS, element_length=rob.rod.L / a.elements)
    np.savez(a.out, **tr)
    from tendoscope.experiment.recording import save_recording
    save_recording(a.out.replace(".npz", ".csv"), rec)
    print(f"{a.out}: {a.duration} s, {tr['n_elements']} elements, {time.perf_counter() - t0:.0f} s")


def cmd_study(a):
    from tendoscope.estimation.setup import ObserverSettings
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.identify_sweep import identify_sweep
    from tendoscope.experiment.recording import load_recording
    from tendoscope.model.robotfile import load_robot

    nominal = load_robot(a.prefix + "-nominal.toml")
    truth = load_robot(a.prefix + "-truth.toml")
    sweep = load_recording(a.prefix + ".csv")
    if a.calibrated:   # calibrations made already (tendoscope identify --sweep ... --out FILE)
        cals = [(f"calibrated ({p})", load_robot(p)) for p in a.calibrated]
        out = {}
    else:
        t0 = time.perf_counter()
        rep = identify_sweep(nominal, sweep, basis=a.basis, fit=tuple(a.fit.split(",")))
        print(rep.describe())
        tt = truth.tendons[0]
        for n, v, s in zip(rep.names, rep.values, rep.sigma, strict=True):
            key = n.split("[")[0]
            tv = truth.rod.E if key == "E" else getattr(tt, key)
            print(f"  {n}: identified {v:.5g} +- {s:.2g}, true {tv:.5g}, error {v - tv:+.3g} "
                  f"({(v - tv) / s:+.1f} sigma)")
        print(f"identification {time.perf_counter() - t0:.0f} s")
        out = {"identified": rep.as_dict()}
        cals = [("calibrated", rep.robot)]
    files = [("uncalibrated (nominal file)", nominal), *cals, ("true bench file", truth)]
    if a.cases:
        from dataclasses import replace as _r
        tt = truth.tendons[0]
        fr = nominal.replace(tendons=(_r(nominal.tendons[0], friction="hysteretic", presliding=tt.presliding),))
        cells = nominal.replace(tendons=(_r(nominal.tendons[0], compliance=tt.compliance, load_gain=tt.load_gain,
                                            load_offset=tt.load_offset),))
        files += [("true friction only", fr), ("true compliance + cell only", cells)]
    for path in a.runs:
        rec = load_recording(path.replace(".npz", ".csv"))
        for label, rob in files:
            r = estimate_recording(rec, rob, ObserverSettings(x0="statics"), gravity=PROTOTYPE_GRAVITY)
            e = r.tip_error
            print(f"{path} {label:28s}: mean tip error {1e3 * e.mean():6.2f} mm (max {1e3 * e.max():6.2f}); "
                  f"{1e3 * r.wall_time / len(r.t):.2f} ms/update")
            out[f"{path} {label}"] = float(e.mean())
    if a.json:
        print(json.dumps(out, indent=1, default=float))


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sweep")
    s.add_argument("out")
    s.add_argument("--elements", type=int, default=20)
    s.add_argument("--disks", type=int, default=10)
    s.add_argument("--ramp", type=float, default=1.0)
    s.add_argument("--hold", type=float, default=1.0)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--levels", type=float, nargs="*")
    r = sub.add_parser("run")
    r.add_argument("out")
    r.add_argument("seed", type=int)
    r.add_argument("duration", type=float)
    r.add_argument("--elements", type=int, default=20)
    r.add_argument("--disks", type=int, default=10)
    r.add_argument("--tmax", type=float, default=7.0)
    st = sub.add_parser("study")
    st.add_argument("prefix")
    st.add_argument("runs", nargs="*")
    st.add_argument("--basis", default=None)
    st.add_argument("--fit", default="mu,presliding,compliance,load_gain,load_offset")
    st.add_argument("--json", action="store_true")
    st.add_argument("--calibrated", nargs="*", help="calibrated robot file(s) (skip the fit)")
    st.add_argument("--cases", action="store_true", help="also each effect alone (true values)")
    a = ap.parse_args()
    {"sweep": cmd_sweep, "run": cmd_run, "study": cmd_study}[a.cmd](a)


if __name__ == "__main__":
    main()
