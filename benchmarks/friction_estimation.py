"""Estimation with and without hysteretic disk friction and elastic tendons modelled, on plant
recordings (docs/friction.md, "Estimation with and without each effect").

    PYTHONPATH=src python benchmarks/friction_estimation.py TRUTH.npz [TRUTH.npz ...] [--estimators sdre,ekf]

Each ``TRUTH.npz`` is the noise-free ``truth`` dict of
:func:`tendoscope.plant.recordings.record` (saved with ``numpy.savez``) of the prototype bench
with hysteretic friction (mu 0.1, pre-sliding 0.5 mm), e.g. made by ``--record SEED DURATION
ELEMENTS OUT.npz``. The bench's tendon has a compliance of ``--compliance`` (default 0.5 mm/N):
the encoder reading is the plant's path change minus ``c T`` (the plant recordings' own
bookkeeping, applied here to the saved path changes exactly as ``record`` does), then sampled
by the default sensors (encoder quantisation, load-cell noise, mocap noise, seeded).

Estimators run with the default observer basis (``pod:dof=3``) from the model's statics at
the first sample, with four robot files: nothing modelled (the prototype, capstan, rigid
tendon), friction only, compliance only, both (the true bench). Prints the mean tip error
against the plant's tip [mm] and the cost per update [ms].
"""

import argparse
import time
from dataclasses import replace

import numpy as np

from tendoscope.experiment.evaluation import estimate_recording
from tendoscope.experiment.recording_types import Recording
from tendoscope.experiment.sensors import Sensors
from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups.bases import DEFAULT_OBSERVER_BASIS_ONE
from tendoscope.setups.prototype import PROTOTYPE_GRAVITY, PROTOTYPE_PRESLIDING, prototype_robot
from tendoscope.simulation.basis_fit import resolve_basis

COMPLIANCE = 0.5e-3   # [m/N] the bench's tendon (issue 18's figure)


def bench_robot(friction: bool, compliance: float):
    rob = prototype_robot(friction="hysteretic" if friction else "capstan",
                          presliding=PROTOTYPE_PRESLIDING if friction else 0.0)
    return rob.replace(tendons=(replace(rob.tendons[0], compliance=compliance),))


def recording_of(truth, compliance, seed=0):
    """The sensors' recording of a saved plant truth with a tendon of ``compliance``."""
    s = Sensors()
    rng = np.random.default_rng(seed)
    y_motor = truth["y"] - compliance * np.maximum(-truth["u"], 0.0)
    pos = truth["markers"]
    return Recording(t=truth["t_act"], y_a=s.length(y_motor), u_a=s.force(truth["u"], rng),
                     mocap_t=truth["t_mocap"], tip=s.position(pos[:, -1], rng), marker_X=(),
                     markers=np.zeros((len(truth["t_mocap"]), 0, 3)),
                     metadata={"robot": "prototype bench", "source": "tendoscope.plant, synthetic"})


def record(seed, duration, elements, out):
    from tendoscope.experiment.synthetic import MARKER_FRACTIONS, RandomPull
    from tendoscope.plant import recordings as pr

    rob = bench_robot(True, 0.0)
    pull = RandomPull(seed=seed, duration=duration, T_min=0.0, T_max=7.0)
    _, tr = pr.record(rob, pull, duration, gravity=PROTOTYPE_GRAVITY, seed=seed,
                      marker_fractions=MARKER_FRACTIONS, element_length=rob.rod.L / elements)
    np.savez(out, **tr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("truth", nargs="*")
    ap.add_argument("--record", nargs=4, metavar=("SEED", "DURATION", "ELEMENTS", "OUT"))
    ap.add_argument("--estimators", default="sdre")
    ap.add_argument("--compliance", type=float, default=COMPLIANCE)
    a = ap.parse_args()
    if a.record:
        record(int(a.record[0]), float(a.record[1]), int(a.record[2]), a.record[3])
    cases = [("nothing modelled", False, 0.0), ("friction only", True, 0.0),
             ("compliance only", False, a.compliance), ("both (true bench)", True, a.compliance)]
    for path in a.truth:
        truth = dict(np.load(path))
        rec = recording_of(truth, a.compliance)
        dur = truth["t_act"][-1]
        print(f"{path}: {dur:.1f} s, plant {int(truth['n_elements'])} elements, "
              f"T {(-truth['u']).min():.2f}..{(-truth['u']).max():.2f} N")
        for est in a.estimators.split(","):
            for label, fr, c in cases:
                rob = bench_robot(fr, c)
                basis = resolve_basis(DEFAULT_OBSERVER_BASIS_ONE, rob, PROTOTYPE_GRAVITY)
                m = GVSModel(rob, basis, Loads(gravity=PROTOTYPE_GRAVITY))
                t0 = time.perf_counter()
                r = estimate_recording(rec, m, x0="statics", estimator=est)
                wall = time.perf_counter() - t0
                late = r.tip_error[r.truth_t >= 2.0]
                print(f"  {est:4s} {label:18s}: mean tip error {1e3 * r.tip_error.mean():6.2f} mm "
                      f"(after 2 s {1e3 * late.mean():6.2f}, max {1e3 * r.tip_error.max():6.2f}); "
                      f"{1e3 * r.wall_time / len(r.t):.2f} ms/update (run {wall:.0f} s)")


if __name__ == "__main__":
    main()
