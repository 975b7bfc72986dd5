"""The evidence for the Kalman filters' default tendon noise (``model.measurement.TENDON_MODEL_ERROR_M``).

    python benchmarks/filter_noise.py [--runs example,proto,circle,loadstep] [--R 3e-4,1e-3,2e-3,3e-3,5e-3]
        [--estimator ekf] [--no-residuals]

Per run (independent PyElastica recordings with motion-capture truth):

1. the residual of the recorded tendon readings against the observer model at the TRUE
   shape: ``q`` of the default observer basis fitted by least squares to the ground-truth
   markers and tip (every 10th motion-capture sample), residual ``y - y_a(q)`` (the model's
   error on tendon lengths, which the filter's ``R`` must cover);
2. the filter at each measurement noise ``R`` [m]: mean and max tip error [mm] and the mean
   NIS (normalised innovation squared, expectation = number of tendons) after the first 10 %
   of the samples.

``loadstep`` runs with ``--load tip`` (``paper-3tendon``); its recording has the tip only, so
its shape fit is underdetermined (6 coordinates, 3 residuals) and its residual is not
evidence. The CRL runs declare their noise (``# tendon_std:``, ``setups.crl.CRL_TENDON_STD``,
the same residual: ``benchmarks/crl_fusion_study.py --truth``).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PLANT = ROOT / "tests" / "data" / "plant"
DATA = ROOT / "src" / "tendoscope" / "data"
RUNS = {   # name: (recording, robot, load at the tip)
    "example": (DATA / "example_recording.csv", DATA / "prototype-identified.toml", False),
    "proto": (PLANT / "prototype_random.csv", PLANT / "prototype_random_robot.toml", False),
    "circle": (PLANT / "paper3_circle.csv", PLANT / "paper3_circle_robot.toml", False),
    "loadstep": (PLANT / "load_step.csv", "paper-3tendon", True),
}


def load(name):
    from tendoscope.experiment.recording import load_recording
    from tendoscope.setups import resolve_robot

    path, robot, tip = RUNS[name]
    robot = resolve_robot(str(robot))
    rec = load_recording(path, len(robot.tendons), robot_length=robot.rod.L, warn=False)
    return rec, robot, tip


def truth_residuals(rec, robot, estimator="ekf", stride=10):
    """(rms per tendon [mm], mean per tendon [mm], shape-fit rms [mm]) at the true shape."""
    from scipy.optimize import least_squares

    from tendoscope.estimation.setup import ObserverSettings, observer_model
    from tendoscope.model.tendons import tendon_compliance

    m = observer_model(robot, ObserverSettings(estimator=estimator), rec.gravity)
    c = tendon_compliance(robot.tendons)
    Xm = np.array([*rec.marker_X, robot.rod.L])

    def pts(q):
        Xs, r = m.shape(q, 97)
        return np.stack([np.interp(Xm, Xs, r[:, k]) for k in range(3)], axis=1)

    ok = np.all(np.isfinite(rec.tip), axis=1)
    if rec.markers is not None and rec.markers.size:
        ok &= np.all(np.isfinite(rec.markers), axis=(1, 2))
    method = "lm" if 3 * len(Xm) >= m.n else "trf"
    q, res, fit = np.zeros(m.n), [], []
    for i in np.where(ok)[0][::stride]:
        P = np.vstack([rec.markers[i], rec.tip[i][None]]) if len(Xm) > 1 else rec.tip[i][None]
        sol = least_squares(lambda q, P=P: (pts(q) - P).ravel(), q, method=method)
        q = sol.x
        t = rec.mocap_t[i]
        y = np.array([np.interp(t, rec.t, rec.y_a[:, j]) for j in range(m.n_a)])
        u = np.array([np.interp(t, rec.t, rec.u_a[:, j]) for j in range(m.n_a)])
        res.append(y - m.tendons(q)[1] + c * np.maximum(-u, 0.0))
        fit.append(float(np.sqrt(np.mean(sol.fun ** 2))))
    r = 1e3 * np.array(res)
    return np.sqrt(np.mean(r ** 2, axis=0)), r.mean(axis=0), 1e3 * float(np.mean(fit))


def filter_run(rec, robot, tip, estimator, R):
    """(mean, max tip error [mm], mean NIS after 10 % of the samples) of ``estimator`` at ``R``."""
    import tendoscope.estimation.ekf  # noqa: F401  (the filters' classes, to wrap)
    import tendoscope.estimation.ukf  # noqa: F401
    from tendoscope.estimation.filtering import KalmanFilterBase
    from tendoscope.experiment.evaluation import estimate_recording

    for cls in KalmanFilterBase.__subclasses__():
        if "correct" in vars(cls) and not hasattr(cls, "_nis_wrapped"):
            orig = cls.correct

            def correct(self, y, _orig=orig):
                _orig(self, y)
                NIS.append(float(self.innovation @ np.linalg.solve(self.S, self.innovation)))

            cls.correct, cls._nis_wrapped = correct, True
    NIS.clear()
    kw = {"estimator": estimator}
    if R is not None:
        kw["measurement_noise"] = R
    if tip:
        kw["load_points"] = [robot.rod.L]
    rep = estimate_recording(rec, robot, **kw)
    nis = np.array(NIS)
    e = 1e3 * rep.tip_error
    return float(e.mean()), float(e.max()), float(nis[len(nis) // 10:].mean()) if len(nis) else float("nan")


NIS: list[float] = []


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--R", default="3e-4,1e-3,2e-3,3e-3,5e-3", help="measurement noises [m]; 'default' for the default")
    ap.add_argument("--estimator", default="ekf")
    ap.add_argument("--no-residuals", action="store_true")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    Rs = [None if r == "default" else float(r) for r in a.R.split(",")]
    for name in a.runs.split(","):
        rec, robot, tip = load(name)
        if not a.no_residuals:
            rms, mean, fit = truth_residuals(rec, robot, a.estimator)
            print(f"{name}: residual at the true shape, rms per tendon {np.round(rms, 2).tolist()} mm, "
                  f"pooled {float(np.sqrt(np.mean(rms ** 2))):.2f} mm, mean {np.round(mean, 2).tolist()} mm "
                  f"(shape fit {fit:.2f} mm)")
        sdre = filter_run(rec, robot, tip, "sdre", None)
        print(f"{name}: sdre mean {sdre[0]:.2f} max {sdre[1]:.2f} mm")
        for R in Rs:
            mean, mx, nis = filter_run(rec, robot, tip, a.estimator, R)
            print(f"{name}: {a.estimator} R={'default' if R is None else f'{R:g}'} mean {mean:.2f} max {mx:.2f} mm, "
                  f"NIS {nis:.3g} (expect {rec.y_a.shape[1]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
