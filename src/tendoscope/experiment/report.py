"""The report of an estimator run over a recording: its metrics against the ground truth.

:class:`EstimationReport` holds the per-sample estimates and the errors of
:func:`tendoscope.experiment.evaluation.estimate_recording` (and of
:func:`tendoscope.experiment.streamed.estimate_file`); :func:`make_report` builds it from a
finished run, :func:`format_report` prints it with units, :func:`convergence_time` and
:func:`error_levels` are the convergence rules.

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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tendoscope.experiment.estimates_file import load_columns
from tendoscope.experiment.recording import Recording
from tendoscope.model.gvs import GVSModel
from tendoscope.setups.observers import DEFAULT_ESTIMATOR

__all__ = ["EstimationReport", "make_report", "format_report", "convergence_time", "error_levels",
           "CONVERGENCE_HOLD", "CONVERGENCE_FLOOR", "CONVERGENCE_WINDOW", "CONVERGENCE_DROP", "LOAD_SETTLING_S"]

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
    """Result of :func:`~tendoscope.experiment.evaluation.estimate_recording` (see the module
    docstring for the metrics).

    Per actuator sample: ``t`` (K,) [s] (the recording's), and, kept only with
    ``estimate_recording(..., keep=True)`` (else ``None``): ``q``/``qdot`` (K, n), ``tip``
    (K, 3) [m], ``status`` (K,) observer statuses, ``load``, ``tip_at_truth`` (M, 3) the
    interpolated estimate. Ground truth (may be empty), always: ``truth_t`` (M,),
    ``truth_tip`` (M, 3), ``tip_error`` (M,) [m]. Always: ``n_samples``, ``counts`` (status
    name -> samples), ``final_tip`` (3,) [m], ``final_load``, ``bad_samples`` (diverged or
    with a non-finite tip) and ``first_bad_t`` [s]; ``spool``: the rows of the estimates
    file when spooled (:class:`~tendoscope.experiment.estimates_file.EstimatesSpool`).
    """

    t: np.ndarray
    q: np.ndarray | None
    qdot: np.ndarray | None
    tip: np.ndarray | None
    status: np.ndarray | None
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
    n_samples: int = 0
    counts: dict = field(default_factory=dict)
    final_tip: np.ndarray | None = None
    final_load: np.ndarray | None = None
    bad_samples: int = 0
    first_bad_t: float | None = None
    spool: object = None

    # ------------------------------------------------------------------ metrics

    @property
    def samples(self) -> int:
        return self.n_samples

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
        return {k: int(self.counts[k]) for k in sorted(self.counts)}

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
            "final_tip_m": self.final_tip.tolist(),
            "warnings": list(self.warnings),
            "estimator": self.options.get("estimator", DEFAULT_ESTIMATOR),
            "load_labels": self.load_labels,
            "load_status": self.load_status,
            "final_load": None if self.final_load is None else self.final_load.tolist(),
            "mean_load_error_N": self.mean_load_error,
            "load_truth_samples": None if self.load_error is None else int(len(self.load_error)),
        }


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
    return float(np.max(e[first])), float(np.median(e[half], overwrite_input=True))   # e[half]: a copy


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


def make_report(recording, model, opts, run, stream, warn, spool) -> EstimationReport:
    """The :class:`EstimationReport` of a finished run (``stream``: its
    :class:`~tendoscope.experiment.streaming.EstimateStream`; ``warn``: run-time warnings,
    after the recording's)."""
    t = np.asarray(recording.t, dtype=float)
    tt, err = stream.truth_t, stream.tip_error
    tc, thr = convergence_time(tt, err, t0=float(t[0]))
    e0, e_late = error_levels(tt, err)
    warn = list(recording.warnings) + list(warn)
    if not len(tt):
        warn.append("no motion-capture ground truth in the recording: no errors computed")
    has_load = stream.load_error is not None and run.load_labels is not None
    return EstimationReport(
        t=t, q=stream.q, qdot=stream.qdot, tip=stream.tip, status=stream.status, messages=run.messages,
        wall_time=run.wall_time, model=model, recording=recording, options=opts, truth_t=tt,
        truth_tip=stream.truth_tip, tip_at_truth=stream.tip_at_truth, tip_error=err,
        convergence_threshold=thr, convergence_time=tc, marker_errors=stream.marker_errors(),
        warnings=warn, initial_tip_error=e0, late_tip_error=e_late, load=stream.load,
        load_labels=run.load_labels, load_status=run.load_status,
        load_error=stream.load_error if has_load else None,
        load_truth_t=stream.load_truth_t if has_load else None,
        n_samples=stream.k, counts=stream.status_counts, final_tip=stream.final_tip,
        final_load=stream.final_load, bad_samples=stream.bad, first_bad_t=stream.first_bad_t, spool=spool)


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
    if report.final_load is not None:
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
