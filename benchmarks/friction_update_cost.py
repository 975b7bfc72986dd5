"""Cost per observer update of the hysteretic friction states (issue 18; docs/friction.md,
"Friction states in the estimators").

    PYTHONPATH=src python benchmarks/friction_update_cost.py [--basis ky=3,ex=1] [--rounds 7]

The prototype with hysteretic friction (one tendon, 10 disks: 9 states). Times, interleaved
round by round and reported as the minimum over the rounds (the machine is shared):
``FrictionTracking.advance`` (one kinematics evaluation and one compiled step) against
``advance_reference`` (the NumPy step it replaced) on the same 400 estimates and readings,
for the measured and the estimated driver, and the SDRE update with the friction states
with either step (``Estimator.run``'s wall time per sample).
"""

import argparse
import time

import numpy as np

from tendoscope.estimation.registry import make_estimator
from tendoscope.estimation.tendon_effects import FrictionTracking
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot

K = 400


def per_update(tr, fn, qs, ys):
    tr.reset()
    t0 = time.perf_counter()
    for q, y in zip(qs, ys, strict=True):
        fn(q, y)
    return (time.perf_counter() - t0) / len(qs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--basis", default="ky=3,ex=1")
    ap.add_argument("--rounds", type=int, default=7)
    a = ap.parse_args()
    rob = prototype_robot(friction="hysteretic", presliding=PROTOTYPE_PRESLIDING)
    m = GVSModel(rob, a.basis, Loads(gravity=PROTOTYPE_GRAVITY))
    qs = [0.3 * np.sin(0.05 * k + np.arange(m.n)) for k in range(K)]
    ys = [m.tendons(q)[1] + 1e-4 * np.sin(0.3 * k) for k, q in enumerate(qs)]
    for driver in ("measured", "estimated"):
        tr = FrictionTracking(m, m.system.measurement, driver)
        best = {"compiled": np.inf, "reference": np.inf}
        for _ in range(a.rounds + 1):           # the first round compiles / warms up
            for name, fn in (("compiled", tr.advance), ("reference", tr.advance_reference)):
                best[name] = min(best[name], per_update(tr, fn, qs, ys))
        print(f"{tr.states.n} states, {driver} driver: advance {best['compiled'] * 1e6:.1f} us per update, "
              f"reference (before) {best['reference'] * 1e6:.1f} us", flush=True)
    t = np.arange(K) * 0.01
    u = np.array([[-(2.5 + 1.5 * np.sin(2 * np.pi * 0.5 * tt))] for tt in t])
    y = np.array([m.tendons(0.4 * np.sin(2 * np.pi * 0.5 * tt) * np.ones(m.n))[1] for tt in t])
    obs = make_estimator("sdre", m)
    best = {"compiled": np.inf, "reference": np.inf, "no friction states": np.inf}
    fast = FrictionTracking.advance
    tr = obs.friction
    for _ in range(a.rounds + 1):
        for name in best:
            obs.friction = None if name == "no friction states" else tr
            FrictionTracking.advance = fast if name == "compiled" else FrictionTracking.advance_reference
            obs.reset()
            best[name] = min(best[name], obs.run(t, y, u).wall_time / K)
    FrictionTracking.advance = fast
    print(f"SDRE update ({a.basis}, n = {m.n}) with friction states: {best['compiled'] * 1e6:.0f} us "
          f"(compiled step), {best['reference'] * 1e6:.0f} us (reference step); "
          f"{best['no friction states'] * 1e6:.0f} us without advancing the states")


if __name__ == "__main__":
    main()
