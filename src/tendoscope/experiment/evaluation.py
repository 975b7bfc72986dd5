"""Run the SDRE observer over a recording and compare it with the ground truth.

:func:`estimate_recording` feeds every actuator sample of a
:class:`~tendoscope.experiment.recording.Recording` (``t``, ``y_a``, ``u_a``) to a
:class:`~tendoscope.estimation.sdre.SDREObserver` at the recording's own sample times, and
returns an :class:`EstimationReport`: per-sample estimates (``t``, ``q``, ``qdot``, tip
position, status) and, where the recording has motion-capture ground truth, the errors.

Metrics (all in metres and seconds)
-----------------------------------
- *Tip error* ``e_j = |p_hat(t_j) - p_meas(t_j)|`` at every ground-truth time ``t_j``
  inside the span of the actuator samples, with the estimated tip ``p_hat`` interpolated
  linearly in time between the two neighbouring estimates (the mocap clock, 90 Hz, is not
  the actuator clock, 100 Hz). As in the paper, the Euclidean norm over the three
  coordinates, *including* the initial transient.
- ``mean_tip_error``, ``rms_tip_error``, ``max_tip_error``: over all ``e_j``.
- *Convergence* of the tip error, with its *initial level* ``e_0``, the largest error over
  the first :data:`CONVERGENCE_WINDOW` (0.2 s) of ground truth (the peak of the initial
  transient, which at the paper's gains may be over in tens of ms), and its *late level*
  ``e_late``, the median error over the second half of the recording:

  1. the error must have fallen: ``e_late < CONVERGENCE_DROP * e_0`` (0.3). A constant or
     growing error, or an estimate that starts at its steady level, does not converge
     (there is no transient to time);
  2. the threshold is ``max(2 e_late, 1 mm)`` ("twice the steady error level": it adapts to
     the model mismatch, which sets the floor of the error);
  3. the *convergence time* ``t_c`` is the first ground-truth time, relative to the first
     actuator sample, from which the error stays at or below the threshold for at least
     :data:`CONVERGENCE_HOLD` (0.5 s) of recording without interruption (so a later short
     spike during fast motion does not move it). A run still unbroken at the end of the
     recording counts only if it already lasts the full hold.

  ``t_c`` is ``None`` (``convergence_time_s: null`` in the JSON) when the error did not
  converge by these rules; the JSON also gives ``initial_tip_error_m`` (``e_0``) and
  ``late_tip_error_m`` (``e_late``) to show why.
- ``mean_tip_error_converged``: the mean error from ``t_c`` on (``None`` without ``t_c``).
- *Marker errors*: for each marker ``i`` at arc length ``X_i``, the mean distance between the
  measured marker and the estimated centre line at ``X_i`` (estimate ``q`` interpolated
  linearly in time at the mocap times).
- *Real-time ratio*: observer wall time (the :meth:`update` calls alone) divided by the
  recording duration; below 1 means faster than real time.
- *Load error* (with load estimation and ``Fext_*`` ground truth in the recording):
  ``|F_hat(t_j) - F(t_j)|`` [N] (Euclidean, all three components, so a component held at
  zero as unobservable counts with its true value) at the ground-truth times, the estimate
  interpolated linearly; ``mean_load_error_N`` averages it *after convergence*: from the
  tip-error convergence time ``t_c`` when there is one, else from
  :data:`LOAD_SETTLING_S` (1 s) after the first sample.

Plots are in :mod:`tendoscope.plots.experiment` (matplotlib is imported only there).
:func:`write_estimates` writes the per-sample estimates as CSV, atomically.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.recording import Recording, atomic_write_text, measurement_readings
from tendoscope.model.gvs import GVSModel

CONVERGENCE_HOLD = 0.5
"""[s] how long the tip error must stay below the threshold to count as converged."""

CONVERGENCE_FLOOR = 1e-3
"""[m] smallest convergence threshold."""

CONVERGENCE_WINDOW = 0.2
"""[s] the initial error level is the largest error over this first part of the ground truth."""

CONVERGENCE_DROP = 0.3
"""The late error level must be below this fraction of the initial level to converge."""

LOAD_SETTLING_S = 1.0
"""[s] without a tip-error convergence time, the load error is averaged from this long after
the first sample."""


@dataclass
class EstimationReport:
    """Result of :func:`estimate_recording` (see the module docstring for the metrics).

    Per actuator sample: ``t`` (K,) [s], ``q``/``qdot`` (K, n), ``tip`` (K, 3) [m],
    ``status`` (K,) observer statuses. Ground truth (may be empty): ``truth_t`` (M,),
    ``truth_tip`` (M, 3), ``tip_at_truth`` (M, 3) the interpolated estimate,
    ``tip_error`` (M,) [m].
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tip: np.ndarray
    status: np.ndarray
    messages: list
    wall_time: float
    model: GVSModel
    recording: Recording
    options: dict
    truth_t: np.ndarray
    truth_tip: np.ndarray
    tip_at_truth: np.ndarray
    tip_error: np.ndarray
    convergence_threshold: float | None
    convergence_time: float | None
    marker_errors: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    initial_tip_error: float | None = None
    late_tip_error: float | None = None
    load: np.ndarray | None = None          # (K, 3 per point) estimated load [N], spatial
    load_labels: list | None = None
    load_status: list | None = None
    load_error: np.ndarray | None = None    # (M,) [N] at load_truth_t
    load_truth_t: np.ndarray | None = None

    # ------------------------------------------------------------------ metrics

    @property
    def samples(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def real_time_ratio(self) -> float:
        return self.wall_time / self.duration if self.duration > 0 else float("nan")

    @property
    def has_truth(self) -> bool:
        return len(self.tip_error) > 0

    def _stat(self, fn, mask=None):
        e = self.tip_error if mask is None else self.tip_error[mask]
        return float(fn(e)) if len(e) else None

    @property
    def mean_tip_error(self) -> float | None:
        return self._stat(np.mean)

    @property
    def rms_tip_error(self) -> float | None:
        return self._stat(lambda e: np.sqrt(np.mean(e**2)))

    @property
    def max_tip_error(self) -> float | None:
        return self._stat(np.max)

    @property
    def mean_tip_error_converged(self) -> float | None:
        if self.convergence_time is None:
            return None
        return self._stat(np.mean, self.truth_t - self.t[0] >= self.convergence_time - 1e-12)

    @property
    def mean_load_error(self) -> float | None:
        """Mean load error [N] after convergence (module docstring), ``None`` without."""
        if self.load_error is None or not len(self.load_error):
            return None
        t0 = self.t[0] + (self.convergence_time if self.convergence_time is not None else LOAD_SETTLING_S)
        e = self.load_error[self.load_truth_t >= t0 - 1e-12]
        return float(np.mean(e)) if len(e) else None

    def status_counts(self) -> dict[str, int]:
        vals, counts = np.unique(self.status, return_counts=True)
        return {str(v): int(c) for v, c in zip(vals, counts, strict=True)}

    def summary(self) -> dict:
        """The JSON summary of ``tendoscope estimate --json`` (``None`` where undefined)."""
        rec = self.recording
        return {
            "samples": self.samples,
            "skipped_samples": rec.skipped_samples,
            "skipped_mocap_samples": rec.skipped_mocap,
            "clipped_forces": rec.clipped_forces,
            "mean_tip_error_m": self.mean_tip_error,
            "rms_tip_error_m": self.rms_tip_error,
            "max_tip_error_m": self.max_tip_error,
            "convergence_time_s": self.convergence_time,
            "convergence_threshold_m": self.convergence_threshold,
            "initial_tip_error_m": self.initial_tip_error,
            "late_tip_error_m": self.late_tip_error,
            "mean_tip_error_after_convergence_m": self.mean_tip_error_converged,
            "marker_errors": self.marker_errors,
            "truth_samples": int(len(self.tip_error)),
            "real_time_ratio": self.real_time_ratio,
            "wall_time_s": self.wall_time,
            "duration_s": self.duration,
            "sample_rate_hz": rec.sample_rate,
            "basis": self.model.basis.spec,
            "n_dof": self.model.n,
            "robot": self.model.robot.name,
            "gravity_m_s2": list(self.model.loads.gravity),
            "observer": self.options,
            "status_counts": self.status_counts(),
            "observer_messages": [f"{m}" for _, m in self.messages][:20],
            "recording": rec.path,
            "final_tip_m": self.tip[-1].tolist(),
            "warnings": list(self.warnings),
            "estimator": self.options.get("estimator", "sdre"),
            "load_labels": self.load_labels,
            "load_status": self.load_status,
            "final_load": None if self.load is None else self.load[-1].tolist(),
            "mean_load_error_N": self.mean_load_error,
            "load_truth_samples": None if self.load_error is None else int(len(self.load_error)),
        }


# --------------------------------------------------------------------------- core


def error_levels(t, e, window: float = CONVERGENCE_WINDOW):
    """``(e_0, e_late)``: the largest error over the first ``window`` seconds of ``t`` (at
    least the first sample) and the median error over the second half of the time span
    (``None, None`` without samples)."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if len(e) == 0:
        return None, None
    first = t <= t[0] + window + 1e-12
    half = t >= 0.5 * (t[0] + t[-1])
    return float(np.max(e[first])), float(np.median(e[half]))


def convergence_time(t, e, t0: float = 0.0, hold: float = CONVERGENCE_HOLD,
                     floor: float = CONVERGENCE_FLOOR, window: float = CONVERGENCE_WINDOW,
                     drop: float = CONVERGENCE_DROP):
    """``(t_c, threshold)`` for errors ``e`` at times ``t`` (definition in the module
    docstring); ``t_c`` relative to ``t0``, ``None`` if the error did not converge (it did
    not fall below ``drop`` times its initial level, or never stayed below the threshold
    for ``hold`` seconds). ``threshold`` is ``None`` without samples."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if len(e) == 0:
        return None, None
    e0, late = error_levels(t, e, window)
    thr = max(2.0 * late, floor)
    if not late < drop * e0:
        return None, thr
    below = e <= thr
    n = len(e)
    k = 0
    while k < n:
        if not below[k]:
            k += 1
            continue
        j = k
        while j < n and below[j]:
            j += 1
        # run of errors below the threshold: samples k .. j-1, broken at t[j] (or unbroken
        # to the end of the recording, t[n-1]); it must last the full hold either way
        end = t[j] if j < n else t[n - 1]
        if end - t[k] >= hold - 1e-12:
            return float(t[k] - t0), thr
        k = j
    return None, thr


def _initial_state(model: GVSModel, x0, u_a0):
    n = model.n
    if x0 is None or (isinstance(x0, str) and x0 == "straight"):
        return np.zeros(2 * n)
    if isinstance(x0, str):
        if x0 != "statics":
            raise InputError("x0", x0, "'straight', 'statics' or an initial state [q, qdot]")
        from tendoscope.simulation.statics import solve_statics

        st = solve_statics(model, u_a0)
        return np.concatenate([st.q, np.zeros(n)])
    return np.asarray(x0, dtype=float)


def make_observer(model: GVSModel, u_a0, Q=None, R=None, alpha=None, x0=None, substeps: int = 1,
                  estimator: str = "sdre", load_points=None, load_noise=None, filter_options=None,
                  sensors=None, recording=None):
    """``(estimator, options)``: the observer :func:`estimate_recording` runs (and
    ``tendoscope live`` runs sample by sample), built from the registry
    (:mod:`tendoscope.estimation.registry`) with the defaults documented there; ``u_a0`` is
    the first sample's forces [N] (for ``x0 = "statics"``); ``options`` is the JSON record
    of the settings. ``sensors``: the readings (names of
    :func:`tendoscope.estimation.sensors.parse_sensors`, default tendons only; a
    ``recording`` gives the base sensor's conventions and offset).

    ``load_points``: arc lengths [m] of unknown point forces to estimate too (e.g.
    ``[model.L]``), ``load_noise`` their random-walk intensity [N/sqrt(s)] (default the
    estimator's); ``filter_options``: the Kalman filters' ``process_noise``,
    ``measurement_noise`` [m], ``P0`` (``None`` values: defaults)."""
    from tendoscope.estimation.registry import FILTERS, make_estimator
    from tendoscope.setups.paper import PAPER_ALPHA, PAPER_Q, PAPER_R

    Q = PAPER_Q if Q is None else Q
    R = PAPER_R if R is None else R
    alpha = PAPER_ALPHA if alpha is None else alpha
    x_init = _initial_state(model, x0, u_a0)
    extra = {k: v for k, v in (filter_options or {}).items() if v is not None}
    if load_points is not None:
        extra["load_points"] = [float(X) for X in load_points]
    if load_noise is not None:
        if load_points is None:
            raise InputError("load_noise", load_noise, "a load noise only with load_points (unknown loads)")
        extra["load_noise"] = load_noise
    if sensors is not None:
        from tendoscope.estimation.sensors import parse_sensors, sensor_measurement

        meas = sensor_measurement(model, sensors, recording, x_init)
        if meas is not None:
            extra["measurement"] = meas
    obs = make_estimator(estimator, model, x_init, Q=Q, R=R, alpha=alpha, substeps=substeps, **extra)
    opts = {"Q": _jsonable_weight(Q), "R": _jsonable_weight(R), "alpha": float(alpha),
            "substeps": int(substeps), "x0": x0 if isinstance(x0, str) or x0 is None else "given"}
    if estimator in FILTERS:   # the SDRE weights do not apply (tendoscope.estimation.registry)
        opts = {"x0": opts["x0"]}
    if estimator != "sdre":
        opts["estimator"] = estimator
    opts.update({k: _jsonable_weight(v) for k, v in (filter_options or {}).items() if v is not None})
    if sensors is not None:
        opts["sensors"] = list(parse_sensors(sensors))
    if load_points is not None:
        opts["load_points_m"] = extra["load_points"]
        opts["load_noise_N_sqrt_s"] = None if load_noise is None else float(load_noise)
    return obs, opts


def estimate_recording(recording: Recording, model: GVSModel, Q=None, R=None, alpha=None,
                       x0=None, substeps: int = 1, progress=None, estimator: str = "sdre",
                       load_points=None, load_noise=None, filter_options=None,
                       sensors=None) -> EstimationReport:
    """Run an estimator (default the SDRE observer, paper eqs. 16-18) over ``recording``
    with ``model``.

    ``Q``, ``R``, ``alpha``: SDRE weights and decay shift (default the paper's 10, 0.1,
    1); ``x0``: initial estimate ``[q, qdot]``, ``"straight"`` (default: straight at rest,
    as in the paper) or ``"statics"`` (the model's equilibrium under the first sample's
    forces); ``substeps``: frozen-coefficient parts per sample interval; ``estimator``: a
    name of :mod:`tendoscope.estimation.registry` (default the SDRE observer; ``"ekf"``,
    ``"ukf"``: the Kalman filters, which take ``filter_options`` such as
    ``process_noise``, ``measurement_noise``); ``load_points``: arc lengths [m] of unknown
    point forces to estimate too (e.g. ``[model.L]``), ``load_noise`` their random-walk
    intensity [N/sqrt(s)]; ``sensors``: the readings, e.g. ``"tendons,base-wrench"``
    (see :func:`make_observer`).
    ``progress(fraction)`` is called about 100 times.
    """
    if recording.n_tendons != model.n_a:
        raise InputError("recording", f"{recording.n_tendons} tendon(s)",
                         f"one y/u column pair per tendon of robot {model.robot.name!r} ({model.n_a})")
    obs, opts = make_observer(model, recording.u_a[0], Q=Q, R=R, alpha=alpha, x0=x0, substeps=substeps,
                              estimator=estimator, load_points=load_points, load_noise=load_noise,
                              filter_options=filter_options, sensors=sensors, recording=recording)
    caught = []
    with warnings.catch_warnings(record=True) as wlist:
        warnings.simplefilter("always", RuntimeWarning)
        meas = getattr(obs, "measurement", None)   # the readings it takes (default the y columns)
        y = recording.y_a if meas is None else measurement_readings(recording, meas)
        run = obs.run(recording.t, y, recording.u_a, progress=progress)
        caught = [str(w.message) for w in wlist]
    n = model.n
    tip = run.tip()
    # ---- ground truth
    t = run.t
    tt = recording.truth_t
    inside = (tt >= t[0] - 1e-12) & (tt <= t[-1] + 1e-12)
    tt = tt[inside]
    meas = recording.truth_tip[inside]
    est = np.stack([np.interp(tt, t, tip[:, k]) for k in range(3)], axis=1) if len(tt) else np.zeros((0, 3))
    err = np.linalg.norm(est - meas, axis=1) if len(tt) else np.zeros(0)
    tc, thr = convergence_time(tt, err, t0=float(t[0]))
    e0, e_late = error_levels(tt, err)
    # ---- markers
    merr = []
    if len(recording.marker_X) and len(recording.mocap_t):
        mt = recording.mocap_t
        ok_t = (mt >= t[0]) & (mt <= t[-1])
        qi = np.stack([np.interp(mt[ok_t], t, run.q[:, j]) for j in range(n)], axis=1)
        nst = 201
        Xs = np.linspace(0.0, model.L, nst)
        shapes = np.array([model.shape(q, nst)[1] for q in qi])  # (M, nst, 3)
        for i, X in enumerate(recording.marker_X):
            meas_i = recording.markers[ok_t, i]
            good = np.all(np.isfinite(meas_i), axis=1)
            if not np.any(good) or X > model.L * (1 + 1e-9):
                merr.append({"X_m": X, "mean_error_m": None, "samples": 0})
                continue
            p = np.stack([np.array([np.interp(X, Xs, s[:, k]) for k in range(3)]) for s in shapes[good]])
            d = np.linalg.norm(p - meas_i[good], axis=1)
            merr.append({"X_m": X, "mean_error_m": float(np.mean(d)), "rms_error_m":
                         float(np.sqrt(np.mean(d**2))), "samples": int(good.sum())})
    lerr = lt = None
    if run.load is not None and recording.has_load_truth:
        lt = recording.load_truth_t
        inside_l = (lt >= t[0] - 1e-12) & (lt <= t[-1] + 1e-12)
        lt = lt[inside_l]
        F = np.stack([np.interp(lt, t, run.load[:, k]) for k in range(3)], axis=1)
        lerr = np.linalg.norm(F - recording.load_truth[inside_l], axis=1)
    warn = list(recording.warnings) + caught
    if not len(tt):
        warn.append("no motion-capture ground truth in the recording: no errors computed")
    return EstimationReport(t, run.q, run.qdot, tip, run.status, run.messages, run.wall_time, model,
                            recording, opts, tt, meas, est, err, thr, tc, merr, warn, e0, e_late,
                            run.load, run.load_labels, run.load_status, lerr, lt)


def _jsonable_weight(W):
    a = np.asarray(W, dtype=float)
    return float(a) if a.ndim == 0 else a.tolist()


# --------------------------------------------------------------------------- output


def write_estimates(path, report: EstimationReport, decimals: int = 7) -> None:
    """Write the per-sample estimates as CSV, atomically (temp file + ``os.replace``).

    Columns: ``t`` [s], ``status``, ``q1..qn``, ``qd1..qdn`` (units of
    :mod:`tendoscope.model.basis`: rad or -, per second for ``qd``), ``tip_x, tip_y, tip_z`` [m]
    (base frame); with load estimation ``load_x, load_y, load_z`` [N] (spatial frame; the
    force at the first load point; further points ``load2_x``, ...; moments ``moment_x``,
    ... [N*m]). ``#`` comment lines before the header give the robot, the basis, the
    estimator and its options, the load components' status and the summary metrics.
    """
    n = report.model.n
    s = report.summary()
    lines = ["# tendoscope estimates v1",
             f"# robot: {s['robot']}",
             f"# basis: {s['basis']} ({n} DoF)",
             f"# estimator: {s['estimator']}"]
    o = s["observer"]
    if "Q" in o:
        lines.append(f"# observer: Q={o['Q']}, R={o['R']}, alpha={o['alpha']}, substeps={o['substeps']}")
    else:
        given = ", ".join(f"{k}={o[k]}" for k in ("process_noise", "measurement_noise") if k in o)
        lines.append("# filter: " + (given or "default noises"))
    load_cols = load_columns(report.load_labels) if report.load is not None else []
    if load_cols:
        lines.append("# load status: " + ", ".join(f"{c}={st}" for c, st in zip(load_cols, report.load_status,
                                                                                 strict=True)))
    for k in ("samples", "skipped_samples", "mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m",
              "convergence_time_s", "real_time_ratio"):
        v = s[k]
        lines.append(f"# {k}: {'' if v is None else (f'{v:.6g}' if isinstance(v, float) else v)}")
    head = ["t", "status"] + [f"q{j + 1}" for j in range(n)] + [f"qd{j + 1}" for j in range(n)] + \
        ["tip_x", "tip_y", "tip_z"] + load_cols
    lines.append(",".join(head))
    f = f"{{:.{decimals}g}}"
    for k in range(report.samples):
        vals = [f.format(v) for v in report.q[k]] + [f.format(v) for v in report.qdot[k]] + \
               [f.format(v) for v in report.tip[k]]
        if load_cols:
            vals += [f.format(v) for v in report.load[k]]
        lines.append(f"{report.t[k]:.6f},{report.status[k]}," + ",".join(vals))
    atomic_write_text(path, "\n".join(lines) + "\n")


def load_columns(labels) -> list[str]:
    """Estimates-file column names of the load components ``labels`` (``"Fx@0.25m"``, ...)."""
    points: list[str] = []
    out = []
    for lab in labels:
        kind, axis, at = lab[0], lab[1], lab.split("@", 1)[1]
        if at not in points:
            points.append(at)
        p = points.index(at)
        out.append(f"{'load' if kind == 'F' else 'moment'}{'' if p == 0 else p + 1}_{axis}")
    return out


def read_estimates(path):
    """Read an estimates CSV (:func:`write_estimates`, or ``tendoscope live --output
    FILE.csv``): ``(metadata, t (K,) [s], q (K, n), qdot (K, n), status (K,))``, with
    ``metadata`` the ``# key: value`` comments (``basis`` is the spec, without the DoF
    note). :class:`InputError` naming the line and column for a bad file."""
    from tendoscope.experiment.recording import header_columns, number_cell, read_table

    meta, header, hline, rows = read_table(path, "estimates")
    if header is None:
        raise InputError(str(path), "no header line", "an estimates file (t, status, q1.., qd1..)")
    cols = header_columns(path, header, hline)
    n = sum(1 for c in cols if c[:1] == "q" and c[1:].isdigit())
    need = ["t", "status"] + [f"q{j}" for j in range(1, n + 1)] + [f"qd{j}" for j in range(1, n + 1)]
    miss = [c for c in need if c not in cols]
    if n == 0 or miss:
        raise InputError(f"{path} line {hline}, column {miss[0] if miss else 'q1'}", "missing",
                         "the columns t, status, q1..qn, qd1..qdn of an estimates file")
    if "basis" in meta:
        meta["basis"] = meta["basis"].split(" (")[0].strip()
    t, q, qd, st = [], [], [], []
    for line, cells in rows:
        cells = cells + [""] * (len(header) - len(cells))

        def num(c, line=line, cells=cells):
            return number_cell(path, line, c, cells[cols[c]], "s" if c == "t" else "-")

        t.append(num("t"))
        q.append([num(f"q{j}") for j in range(1, n + 1)])
        qd.append([num(f"qd{j}") for j in range(1, n + 1)])
        st.append(cells[cols["status"]])
    if not t:
        raise InputError(str(path), "no rows", "at least one estimate")
    return meta, np.array(t), np.array(q).reshape(-1, n), np.array(qd).reshape(-1, n), st


def format_report(report: EstimationReport) -> str:
    """Human-readable summary with units."""
    s = report.summary()
    out = [f"robot {s['robot']}, basis {s['basis']} ({s['n_dof']} DoF), gravity "
           f"{', '.join(f'{g:g}' for g in s['gravity_m_s2'])} m/s^2",
           f"samples: {s['samples']} at {s['sample_rate_hz']:.4g} Hz over {s['duration_s']:.3f} s "
           f"({s['skipped_samples']} skipped, {s['skipped_mocap_samples']} mocap samples dropped)"]

    def mm(v):
        return "n/a" if v is None else f"{v * 1e3:.2f} mm"

    if report.has_truth:
        out.append(f"tip error vs ground truth ({s['truth_samples']} samples): mean {mm(s['mean_tip_error_m'])}, "
                   f"rms {mm(s['rms_tip_error_m'])}, max {mm(s['max_tip_error_m'])}")
        ct = s["convergence_time_s"]
        e0, el = s["initial_tip_error_m"], s["late_tip_error_m"]
        if ct is not None:
            out.append(f"convergence time: {ct:.3f} s (error stays below {mm(s['convergence_threshold_m'])} "
                       f"for {CONVERGENCE_HOLD:g} s; initial {mm(e0)}, late {mm(el)}); mean error after it "
                       f"{mm(s['mean_tip_error_after_convergence_m'])}")
        elif el is not None and not el < CONVERGENCE_DROP * e0:
            out.append(f"convergence time: not converged (late error {mm(el)} is not below "
                       f"{CONVERGENCE_DROP:g} x the initial {mm(e0)})")
        else:
            out.append(f"convergence time: not converged (the error never stays below "
                       f"{mm(s['convergence_threshold_m'])} for {CONVERGENCE_HOLD:g} s)")
        for me in s["marker_errors"]:
            out.append(f"marker at X = {me['X_m'] * 1e3:.1f} mm: mean error {mm(me['mean_error_m'])}")
    else:
        out.append("no ground truth in the recording: errors not computed")
    if report.load is not None:
        F = s["final_load"]
        parts = [f"{c} {v:+.4f} ({st})" for c, v, st in zip(load_columns(report.load_labels), F, report.load_status,
                                                             strict=True)]
        out.append("final estimated load [N, N*m]: " + ", ".join(parts))
        if s["mean_load_error_N"] is not None:
            out.append(f"load error vs ground truth ({s['load_truth_samples']} samples): mean "
                       f"{s['mean_load_error_N']:.4f} N after convergence")
    out.append(f"{s['estimator']} wall time {s['wall_time_s']:.3f} s, real-time ratio {s['real_time_ratio']:.4f} "
               f"({'faster' if s['real_time_ratio'] < 1 else 'slower'} than real time)")
    sc = s["status_counts"]
    if set(sc) - {"ok"}:
        out.append("observer status: " + ", ".join(f"{k} {v}" for k, v in sc.items()))
    tip = s["final_tip_m"]
    out.append(f"final estimated tip: ({tip[0]:.4f}, {tip[1]:.4f}, {tip[2]:.4f}) m")
    for w in s["warnings"]:
        out.append(f"warning: {w}")
    return "\n".join(out)

