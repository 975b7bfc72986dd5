"""Where the base wrench could pay off on crl-tdcr (issue 21): error analysis of the tendons-only
and the fused observers on the CRL development runs, one variant per line.

The CRL dataset (github aGotelli/dataset_CR_dynamics) has NO licence: read from
../shared/data/crl-tdcr (or $TENDOSCOPE_CRL_DATA); prints summaries only.

    python benchmarks/crl_fusion_study.py VARIANT [VARIANT ...] [--estimators sdre,ekf] [--runs ...]
        [--analyse]

A VARIANT is ``name`` or ``name:key=value;key=value`` with keys ``sensors`` (``tendons``,
``tendons+base-wrench``, ``base-wrench``), ``wstd`` (the base wrench noise: 6 comma values
[N, N m], or ``xK`` to scale the bench's), ``tstd`` (the tendon readings' noise
against the model [m], ``# tendon_std:``; default the bench's ``CRL_TENDON_STD``; ``0.0003``
gives the weighting before it), ``wft`` (``auto`` or a cut-off [Hz]: add back the tension
feed-through's part above the processed wrench's cut-off, ``experiment.crl_wrench``),
``tdelay`` (``auto`` or [s]: the tension and wrench stream delayed, ``convert crl
--tension-delay``), ``wdelay`` (``auto``/[s], suffix ``ft``: the wrench alone delayed, with
its feed-through moved to the current tensions), ``wlp`` (a causal first-order low-pass of the wrench
readings at this frequency [Hz]), ``inertia`` (0/1: the inertial wrench terms),
``basis``, ``alpha``, ``R``, ``Q``, ``mn``, ``pn`` (EKF/UKF noises), ``load`` (arc lengths
of unknown point forces, comma list), ``x0``, ``bias`` (``start``: the shipped offset at rest
from the first readings; ``rest``: the offset from every rest sample of the run, at the
estimate). Default basis: the robot's own per estimator.

``--analyse`` prints, per run, the tip error per axis (base frame: x axial, y, z lateral), the
circle's phase and radial error (tip azimuth about the rest axis), the RMS residual of each
wrench component at the estimate, and the tip speed [mm/s] that each sensor's innovation
drives through the observer's gain (``K_s (y_s - h_s)``, mapped to the tip by the tip's
Jacobian), every 10th sample. ``--truth`` prints each sensor's residual against the model at
the motion-capture shape (the source of ``setups.crl.CRL_TENDON_STD``) and stops.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from crl_before import RUNS, data_dir  # noqa: E402

from tendoscope.estimation.setup import ObserverSettings, build_observer  # noqa: E402
from tendoscope.experiment import crl  # noqa: E402
from tendoscope.experiment.evaluation import estimate_recording  # noqa: E402
from tendoscope.experiment.recording import measurement_readings  # noqa: E402
from tendoscope.setups import crl as C  # noqa: E402
from tendoscope.setups import resolve_robot  # noqa: E402

_REC: dict = {}


def recording(run: str, wstd=None, tstd=None, wlp=None, wft=None, tdelay=None, wdelay=None):
    key = (run, wstd, tstd, wlp, wft, tdelay, wdelay)
    if key not in _REC:
        td = 0.0 if tdelay is None else (tdelay if tdelay == "auto" else float(tdelay))
        imp = crl.to_recording(crl.read_run(data_dir() / "20260127" / run), mocap_delay="auto", tension_delay=td)
        rec = imp.recording
        if tdelay is not None:   # the tension and wrench stream delayed (auto: onto the encoders)
            print(f"    {run}: tension/wrench delay {imp.tension_delay:+.3f} s", flush=True)
        if wdelay is not None:   # the wrench alone delayed (auto: by the tensions' lead on the encoders);
            # "ft" suffix: its feed-through term moved to the tensions at the delayed time as well
            from tendoscope.experiment.crl_wrench import delayed, shift_feedthrough

            t = np.asarray(rec.t)
            v = wdelay.removesuffix("ft")
            if v == "auto":   # refused at the window's edge, as the library's "auto" (crl.to_recording)
                import warnings

                from tendoscope.errors import InputError

                with warnings.catch_warnings():
                    warnings.simplefilter("error", crl.LeadWarning)
                    try:
                        d = crl.estimate_tension_lead(t, np.asarray(rec.y_a), -np.asarray(rec.u_a))
                    except crl.LeadWarning as e:
                        raise InputError("wdelay", wdelay, f"an estimated lead inside its search window ({e}); "
                                         "give the delay in seconds") from None
            else:
                d = float(v)
            print(f"    {run}: wrench delay {d:+.3f} s{' with its feed-through' if wdelay.endswith('ft') else ''}",
                  flush=True)
            cols = ("Fb_x", "Fb_y", "Fb_z", "Mb_x", "Mb_y", "Mb_z")
            W = delayed(t, np.column_stack([np.asarray(rec.sensors[c], dtype=float) for c in cols]), d)
            if wdelay.endswith("ft"):
                W = shift_feedthrough(t, -np.asarray(rec.u_a), W, d)
            for j, c in enumerate(cols):
                rec.sensors[c] = W[:, j]
        if wft is not None:   # the feed-through's part above the processed wrench's cut-off, restored
            from tendoscope.experiment.crl_wrench import restore_feedthrough, wrench_band

            t, T = np.asarray(rec.t), -np.asarray(rec.u_a)
            cols = ("Fb_x", "Fb_y", "Fb_z", "Mb_x", "Mb_y", "Mb_z")
            W = np.column_stack([np.asarray(rec.sensors[c], dtype=float) for c in cols])
            fc = wrench_band(t, T, W).cutoff if wft == "auto" else float(wft)
            W = restore_feedthrough(t, T, W, fc)
            for j, c in enumerate(cols):
                rec.sensors[c] = W[:, j]
        if wstd is not None:
            if wstd.startswith("x"):
                s = np.asarray(C.CRL_BASE_WRENCH_STD) * float(wstd[1:])
            else:
                s = np.array([float(v) for v in wstd.split(",")])
            rec.metadata["base_wrench_std"] = ",".join(f"{v:.6g}" for v in s)
        if tstd is not None:
            rec.metadata["tendon_std"] = tstd
        if wlp is not None:   # causal first-order low-pass of the wrench readings at wlp [Hz]
            a = float(np.exp(-2 * np.pi * float(wlp) * np.median(np.diff(rec.t))))
            for c in ("Fb_x", "Fb_y", "Fb_z", "Mb_x", "Mb_y", "Mb_z"):
                v = np.asarray(rec.sensors[c], dtype=float)
                out = np.empty_like(v)
                acc = v[0]
                for i, x in enumerate(v):
                    acc = a * acc + (1 - a) * x
                    out[i] = acc
                rec.sensors[c] = out
        _REC[key] = rec
    return _REC[key]


def parse_variant(text: str):
    name, _, rest = text.partition(":")
    kv = dict(p.split("=", 1) for p in rest.split(";") if p)
    return name, kv


def settings_of(est, kv):
    opts = dict(estimator=est)
    if "basis" in kv:
        opts["basis"] = kv["basis"]
    opts["sensors"] = tuple(kv.get("sensors", "tendons").split("+"))
    num = {"Q": "Q", "R": "R", "alpha": "alpha", "mn": "measurement_noise", "pn": "process_noise"}
    for k, f in num.items():
        if k in kv:
            v = kv[k]
            opts[f] = float(v) if "," not in v else tuple(float(x) for x in v.split(","))
    if "load" in kv:
        opts["load_points"] = tuple(float(v) for v in kv["load"].split(","))
    if "x0" in kv:
        opts["x0"] = kv["x0"]
    if int(kv.get("inertia", "0")):
        opts["wrench_inertia"] = True   # --wrench-inertia
    return ObserverSettings(**opts)


def run_one(robot, run, est, kv):
    rec = recording(run, kv.get("wstd"), kv.get("tstd"), kv.get("wlp"), kv.get("wft"), kv.get("tdelay"),
                    kv.get("wdelay"))
    return rec, estimate_recording(rec, robot, settings_of(est, kv))


def analyse(rec, rep, est, kv, robot):
    """Per-axis error, the circle's phase/radial error, the wrench residual and the tip speed
    each sensor's innovation drives (printed)."""
    e = (rep.tip_at_truth - rep.truth_tip) * 1e3
    out = [f"    axis mean|e| x {np.abs(e[:, 0]).mean():.1f} y {np.abs(e[:, 1]).mean():.1f} "
           f"z {np.abs(e[:, 2]).mean():.1f} mm; bias y {e[:, 1].mean():+.1f} z {e[:, 2].mean():+.1f}"]
    lt, le = rep.truth_tip[:, 1:], rep.tip_at_truth[:, 1:]
    big = np.linalg.norm(lt, axis=1) > 0.05
    if big.any():
        dphi = np.angle(np.exp(1j * (np.arctan2(le[:, 1], le[:, 0]) - np.arctan2(lt[:, 1], lt[:, 0]))))
        rad = (np.linalg.norm(le, axis=1) - np.linalg.norm(lt, axis=1)) * 1e3
        out.append(f"    lateral > 50 mm ({big.mean() * 100:.0f} % of samples): phase error "
                   f"{np.degrees(dphi[big]).mean():+.1f} deg (|.| {np.degrees(np.abs(dphi[big])).mean():.1f}), "
                   f"radial {rad[big].mean():+.1f} mm (|.| {np.abs(rad[big]).mean():.1f})")
    # innovation split through the gain, at the estimate, every 10th sample
    model = rep.model
    s_all = settings_of(est, {**kv, "sensors": "tendons+base-wrench"}).estimator_only()
    ob = build_observer(None, s_all, model=model, u_a0=rec.u_a[0], recording=rec).estimator
    meas = ob.measurement
    Y = measurement_readings(rec, meas)
    n, na = model.n, model.n_a
    sens = tuple(kv.get("sensors", "tendons").split("+"))
    this = build_observer(None, settings_of(est, kv).estimator_only(), model=model, u_a0=rec.u_a[0],
                          recording=rec).estimator if sens != ("tendons", "base-wrench") else ob
    from tendoscope.model.tendons import tendon_compliance

    c = tendon_compliance(robot.tendons)
    ks = range(10, len(rec.t), 10)
    resid, vt, vw = [], [], []
    for k in ks:
        x = np.concatenate([rep.q[k], rep.qdot[k]])
        meas.set_input(rec.u_a[k])
        r = Y[k] - meas.h(x)
        resid.append(r[na:])
        if est != "sdre":
            continue
        tm = this.measurement
        tm.set_input(rec.u_a[k])
        K = this.gain(x, rec.u_a[k])[0]
        if K is None:
            continue
        rr = measurement_readings(rec, tm)[k] - tm.h(x)
        rr[:na] += c * np.maximum(-rec.u_a[k], 0.0) if tm.columns[0] == "y1" else 0.0
        model._kin(np.ascontiguousarray(rep.q[k]), want_J=True)
        Jt = model._R[-1] @ model._J[-1, 3:, :]
        cols_t = [i for i, c in enumerate(tm.columns) if c.startswith("y")]
        cols_w = [i for i, c in enumerate(tm.columns) if not c.startswith("y")]
        vt.append(np.linalg.norm(Jt @ (K[:n, cols_t] @ rr[cols_t])) if cols_t else 0.0)
        vw.append(np.linalg.norm(Jt @ (K[:n, cols_w] @ rr[cols_w])) if cols_w else 0.0)
    resid = np.array(resid)
    out.append("    wrench residual RMS at the estimate (Fx Fy Fz [N] / Mx My Mz [N m]): "
               + " ".join(f"{v:.3f}" for v in np.sqrt(np.mean(resid[:, :3] ** 2, axis=0))) + " / "
               + " ".join(f"{v:.4f}" for v in np.sqrt(np.mean(resid[:, 3:] ** 2, axis=0))))
    out.append("    wrench residual mean: " + " ".join(f"{v:+.4f}" for v in resid.mean(axis=0)))
    if vt:
        out.append(f"    innovation-driven tip speed, median/mean [mm/s]: tendons {np.median(vt) * 1e3:.1f}/"
                   f"{np.mean(vt) * 1e3:.1f}, wrench {np.median(vw) * 1e3:.2f}/{np.mean(vw) * 1e3:.2f}")
    return "\n".join(out)


def plot(folder, out, est="sdre", a="t", b="fused", runs=RUNS):
    """Tip error over time (tendons ``a`` against fused ``b``, saved by ``--save``) per run,
    and the last run's lateral tip error (y, z) with its mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tendoscope.plots.figures import save_figure

    fig, ax = plt.subplots(1, len(runs) + 1, figsize=(4.2 * (len(runs) + 1), 3.4))
    for i, run in enumerate(runs):
        for name, col in ((a, "tab:blue"), (b, "tab:red")):
            d = np.load(Path(folder) / f"{name}_{est}_{run}.npz")
            e = np.linalg.norm(d["est"] - d["truth"], axis=1) * 1e3
            ax[i].plot(d["t"], e, col, lw=0.7, label=f"{'tendons' if name == a else 'tendons + base wrench'} "
                       f"(mean {e.mean():.1f} mm)")
        ax[i].set_title(run.replace("_angle_150_speed_1", ""))
        ax[i].set_xlabel("t [s]")
        ax[i].set_ylabel("tip error [mm]")
        ax[i].legend(fontsize=7)
    run = runs[-1]   # errors only: the motion capture itself is not plotted (no licence)
    for name, col in ((a, "tab:blue"), (b, "tab:red")):
        d = np.load(Path(folder) / f"{name}_{est}_{run}.npz")
        e = (d["est"] - d["truth"]) * 1e3
        ax[-1].plot(e[:, 1], e[:, 2], ".", color=col, ms=1, alpha=0.3,
                    label=f"{'tendons' if name == a else 'tendons + base wrench'} "
                    f"(mean {e[:, 1].mean():+.1f}, {e[:, 2].mean():+.1f})")
        ax[-1].plot(e[:, 1].mean(), e[:, 2].mean(), "o", color=col, mec="k")
    ax[-1].set_aspect("equal")
    ax[-1].set_xlabel("tip error y [mm]")
    ax[-1].set_ylabel("tip error z [mm]")
    ax[-1].set_title(run.replace("_angle_150_speed_1", "") + ": lateral tip error")
    ax[-1].legend(fontsize=7, markerscale=6)
    fig.tight_layout()
    save_figure(fig, out, dpi=110)   # atomically (tendoscope.fileio)


def print_truth(robot, runs, tdelay=None) -> int:
    """The residual table of :func:`truth_residuals` per run, and pooled."""
    rts, rws = [], []
    for run in runs:
        d = truth_residuals(robot, run, tdelay=tdelay)
        rt, rw = d["rt"], d["rw"]
        rts.append(rt)
        rws.append(rw)
        print(f"{run}: {len(rt)} shapes, fit {d['fit'].mean() * 1e3:.2f} mm rms; tendons RMS [mm] "
              + " ".join(f"{v:.2f}" for v in 1e3 * np.sqrt(np.mean(rt ** 2, axis=0)))
              + f" (all {1e3 * np.sqrt(np.mean(rt ** 2)):.2f}); wrench RMS [N, N m] "
              + " ".join(f"{v:.4f}" for v in np.sqrt(np.mean(rw ** 2, axis=0))), flush=True)
    rt, rw = np.vstack(rts), np.vstack(rws)
    print(f"pooled: tendons {1e3 * np.sqrt(np.mean(rt ** 2)):.2f} mm; wrench "
          + " ".join(f"{v:.4f}" for v in np.sqrt(np.mean(rw ** 2, axis=0))))
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--robot", default="crl-tdcr")
    ap.add_argument("--estimators", default="sdre")
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--analyse", action="store_true")
    ap.add_argument("--truth", action="store_true",
                    help="print each sensor's residual against the model at the motion-capture shape and stop")
    ap.add_argument("--truth-tdelay", default=None, help="with --truth: the tension and wrench delay (key tdelay)")
    ap.add_argument("--plot", default=None, help="with --save: write the figure of the first two variants")
    ap.add_argument("--save", default=None, help="folder: save t, tip estimate, truth per run (npz; /tmp only)")
    a = ap.parse_args()
    robot = resolve_robot(a.robot)
    if a.truth:
        return print_truth(robot, a.runs.split(","), a.truth_tdelay)
    for v in a.variants:
        name, kv = parse_variant(v)
        for est in a.estimators.split(","):
            means, line, notes = [], [], []
            for run in a.runs.split(","):
                try:
                    rec, rep = run_one(robot, run, est, kv)
                except Exception as exc:  # noqa: BLE001 (a study: report and go on)
                    line.append(f"{run[:7]} FAILED {exc!s:.100}")
                    continue
                e = rep.tip_error * 1e3
                means.append(e.mean())
                line.append(f"{run[:7]} {e.mean():5.2f}/{np.sqrt(np.mean(e ** 2)):5.1f}/{e.max():5.1f} "
                            f"rt {rep.real_time_ratio:.3f}")
                if a.analyse:
                    notes.append(f"  {run}:\n" + analyse(rec, rep, est, kv, robot))
                if a.save:
                    Path(a.save).mkdir(parents=True, exist_ok=True)
                    np.savez(Path(a.save) / f"{name}_{est}_{run}.npz", t=rep.truth_t, est=rep.tip_at_truth,
                             truth=rep.truth_tip, tk=rep.t, q=rep.q, qdot=rep.qdot)
            print(f"{name:14s} {est:4s} avg {np.mean(means) if means else float('nan'):5.2f} | "
                  + " | ".join(line), flush=True)
            for nt in notes:
                print(nt, flush=True)
    if a.plot and a.save and len(a.variants) >= 2:
        est = a.estimators.split(",")[0]
        plot(a.save, a.plot, est, parse_variant(a.variants[0])[0], parse_variant(a.variants[1])[0], a.runs.split(","))
    return 0


def truth_residuals(robot, run, est="sdre", basis=None, stride=10, tdelay=None):
    """The residual of each sensor against the model at the motion-capture shape: ``q`` of
    the observer's basis fitted by least squares to the three tracked disks and the tip every
    ``stride``-th motion-capture sample; the tendon readings corrected for the compliance
    (as the observers take them), the wrench with the bench's conventions and its offset at
    rest; ``tdelay`` as the variant key. Returns a dict of arrays (times, fitted q, residuals)."""
    from scipy.optimize import least_squares

    from tendoscope.estimation.setup import observer_model
    from tendoscope.model.tendons import tendon_compliance

    rec = recording(run, tdelay=tdelay)
    s = ObserverSettings(estimator=est, basis=basis, sensors=("tendons", "base-wrench"))
    m = observer_model(robot, s, rec.gravity)
    ob = build_observer(None, s.estimator_only(), model=m, u_a0=rec.u_a[0], recording=rec).estimator
    meas = ob.measurement
    Y = measurement_readings(rec, meas)
    c = tendon_compliance(robot.tendons)
    Xm = np.array(list(rec.marker_X) + [robot.rod.L]) if hasattr(rec, "marker_X") else np.array(C.CRL_TRACKED_X[1:])

    def pts(q):
        Xs, r = m.shape(q, 97)
        return np.stack([np.interp(Xm, Xs, r[:, k]) for k in range(3)], axis=1)

    rows = np.where(np.all(np.isfinite(rec.tip), axis=1) & np.all(np.isfinite(rec.markers), axis=(1, 2)))[0]
    q = np.zeros(m.n)
    ts, qs, rt, rw, fit = [], [], [], [], []
    for i in rows[::stride]:
        P = np.vstack([rec.markers[i], rec.tip[i][None]])
        sol = least_squares(lambda q, P=P: (pts(q) - P).ravel(), q, method="lm")
        q = sol.x
        t = rec.mocap_t[i]
        k = int(np.clip(np.searchsorted(rec.t, t), 0, len(rec.t) - 1))
        x = np.concatenate([q, np.zeros(m.n)])
        meas.set_input(rec.u_a[k])
        r = Y[k] - meas.h(x)
        r[:m.n_a] += c * np.maximum(-rec.u_a[k], 0.0)
        ts.append(t)
        qs.append(q.copy())
        rt.append(r[:m.n_a])
        rw.append(r[m.n_a:])
        fit.append(float(np.sqrt(np.mean(sol.fun ** 2))))
    return dict(t=np.array(ts), q=np.array(qs), rt=np.array(rt), rw=np.array(rw), fit=np.array(fit), model=m)


if __name__ == "__main__":
    sys.exit(main())
