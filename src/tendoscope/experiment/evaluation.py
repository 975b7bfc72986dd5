"""Run the SDRE observer over a recording and compare it with the ground truth.

:func:`estimate_recording` feeds every actuator sample of a
:class:`~tendoscope.experiment.recording.Recording` (``t``, ``y_a``, ``u_a``) to the
observer that :func:`tendoscope.estimation.setup.build_observer` builds (default the
:class:`~tendoscope.estimation.sdre.SDREObserver`) at the recording's own sample times, and
returns an :class:`~tendoscope.experiment.report.EstimationReport`: per-sample estimates (``t``, ``q``, ``qdot``, tip
position, status) and, where the recording has motion-capture ground truth, the errors.
The metrics and the report: :mod:`tendoscope.experiment.report` (its names are importable
from here too).

The same run over a recording CSV read block by block (bounded memory, ``tendoscope estimate``
without ``--plot``): :func:`tendoscope.experiment.streamed.estimate_file`.
Plots are in :mod:`tendoscope.plots.experiment` (matplotlib is imported only there).
:func:`write_estimates` writes the per-sample estimates as CSV, atomically.
"""

from __future__ import annotations

import warnings

import numpy as np

from tendoscope.errors import InputError
from tendoscope.experiment.estimates_file import (  # noqa: F401  (re-exported)
    WRITE_CHUNK_ROWS,
    load_columns,
    read_estimates,
    write_estimates,
)
from tendoscope.experiment.length_sign import check_length_sign
from tendoscope.experiment.recording import Recording, measurement_readings
from tendoscope.experiment.report import (  # noqa: F401  (re-exported)
    CONVERGENCE_DROP,
    CONVERGENCE_FLOOR,
    CONVERGENCE_HOLD,
    CONVERGENCE_WINDOW,
    LOAD_SETTLING_S,
    EstimationReport,
    convergence_time,
    error_levels,
    format_report,
    make_report,
)

DEFAULT_MAX_GAP = 0.1
"""[s] a longer time between actuator samples restarts the observer from its current
estimate (with a warning), as ``tendoscope live`` does (its ``--max-gap`` default; the
first-order hold across a longer gap would invent readings)."""

STATUS_RESET = "reset"
"""Status of the first sample after a gap longer than ``max_gap`` (as in ``live``)."""

MAX_KEPT_WARNINGS = 20
"""Distinct run-time warnings kept for the report (a warning repeated at every sample must
not grow a list with the recording)."""


def run_observer(obs, t, y_a, u_a, progress=None, max_gap: float | None = DEFAULT_MAX_GAP,
                 should_stop=None, keep_rates: bool = True, sink=None):
    """Feed the samples to ``obs`` one by one (the batch path of ``estimate``) and return
    ``(EstimationRun, warnings, resets)``.

    A gap longer than ``max_gap`` [s] (``None``: never) restarts the observer from its last
    estimate, the sample's status is :data:`STATUS_RESET` and a warning says where, as in
    ``tendoscope live``. ``should_stop()`` is polled after every sample: a signal handler
    sets it instead of interrupting compiled code, and the loop then raises
    :class:`KeyboardInterrupt` between samples. Memory: the estimates in compact arrays
    (statuses as shared strings); ``keep_rates=False`` drops ``qdot``. With ``sink`` (an
    :class:`~tendoscope.experiment.streaming.EstimateStream`) every estimate goes to
    ``sink.add(t, q, qdot, status, load)`` instead and the run's ``q``, ``qdot``,
    ``status`` are ``None``. The same loop fed block by block: :class:`ObserverLoop`."""
    t = np.asarray(t, dtype=float)
    loop = ObserverLoop(obs, max_gap, should_stop, sink=sink, K=len(t), keep_rates=keep_rates)
    loop.feed(t, y_a, u_a, progress, len(t))
    return loop.result(t)


class ObserverLoop:
    """The sample loop of :func:`run_observer`, fed in consecutive blocks with :meth:`feed`
    (the gap rule and the counters run across blocks), then :meth:`result`. Without
    ``sink`` the estimates are kept in arrays of ``K`` samples."""

    def __init__(self, obs, max_gap: float | None = DEFAULT_MAX_GAP, should_stop=None, *, sink=None,
                 K: int | None = None, keep_rates: bool = True):
        self.obs, self.max_gap, self.should_stop, self.sink = obs, max_gap, should_stop, sink
        n = obs.model.n
        own = sink is None
        if own and K is None:
            raise ValueError("ObserverLoop without a sink needs K")
        self.Q = np.empty((K, n)) if own else None
        self.Qd = np.empty((K, n)) if own and keep_rates else None
        self.st = np.empty(K, dtype=object) if own else None
        self.names: dict = {}
        self.msgs, self.loads, self.last_load = [], [], None
        self.warned: dict[str, None] = {}
        self.resets = 0
        self.k = 0
        self.t_prev = None
        self.x_last = None
        self.wall = 0.0
        obs.jit_time = obs.warmup()

    def feed(self, t, y_a, u_a, progress=None, total: int | None = None) -> None:
        """The next samples: times ``t`` (B,) [s], readings ``y_a``, forces ``u_a`` (B, n).
        ``progress(fraction)``: with ``total`` (the run's samples) about 100 times over the run."""
        import time

        from tendoscope.estimation.base import STATUS_OK

        obs, max_gap, sink, names, msgs, warned = self.obs, self.max_gap, self.sink, self.names, self.msgs, self.warned
        own = sink is None
        Q, Qd, st = self.Q, self.Qd, self.st
        should_stop = self.should_stop
        every = max(1, total // 100) if total else 0
        with warnings.catch_warnings(record=True) as wl:
            warnings.simplefilter("always", RuntimeWarning)
            for i in range(len(t)):
                k = self.k
                reset = max_gap is not None and k > 0 and t[i] - self.t_prev > max_gap
                if reset:
                    obs.reset(self.x_last)
                    self.resets += 1
                    if len(warned) < MAX_KEPT_WARNINGS:
                        warned[f"gap of {t[i] - self.t_prev:.4g} s > max-gap {max_gap:g} s after t = "
                               f"{self.t_prev:.6g} s: observer restarted from its current estimate"] = None
                t0 = time.perf_counter()
                e = obs.update(t[i], y_a[i], u_a[i])
                self.wall += time.perf_counter() - t0
                self.x_last = e.x
                name = STATUS_RESET if reset and e.status == STATUS_OK else str(e.status)
                name = names.setdefault(name, name)
                if e.load is not None:
                    self.last_load = e.load
                if own:
                    Q[k] = e.q
                    if Qd is not None:
                        Qd[k] = e.qdot
                    st[k] = name
                    if e.load is not None:
                        self.loads.append(e.load.values)
                else:
                    sink.add(t[i], e.q, e.qdot, name, None if e.load is None else e.load.values)
                if e.status != STATUS_OK and (not msgs or msgs[-1][1] != e.message) and len(msgs) < 1000:
                    msgs.append((e.t, e.message))
                if wl:
                    for w in wl:
                        if len(warned) < MAX_KEPT_WARNINGS:
                            warned[str(w.message)] = None
                    wl.clear()
                self.t_prev = t[i]
                self.k = k + 1
                if progress is not None and every and (k % every == 0 or k == total - 1):
                    progress((k + 1) / total)
                if should_stop is not None and should_stop():
                    raise KeyboardInterrupt

    def result(self, t):
        """``(EstimationRun, warnings, resets)`` as :func:`run_observer` (``t``: every sample time)."""
        from tendoscope.estimation.base import EstimationRun

        n = self.obs.model.n
        if self.sink is None:
            run = EstimationRun(t, self.Q, self.Qd if self.Qd is not None else np.zeros((0, n)), self.st,
                                self.msgs, self.wall, self.obs.model)
        else:
            run = EstimationRun(t, None, None, None, self.msgs, self.wall, self.obs.model)
        if self.last_load is not None:
            run.load_labels, run.load_status = self.last_load.labels, self.last_load.status
            if self.sink is None:
                run.load = np.array(self.loads)
        return run, list(self.warned), self.resets


def _settings(settings, options):
    from tendoscope.estimation.setup import ObserverSettings

    if settings is None:
        return ObserverSettings.from_options(**options)
    if options:
        k = next(iter(options))
        raise InputError(k, options[k], "no observer option besides settings (ObserverSettings)")
    if not isinstance(settings, ObserverSettings):
        raise InputError("settings", type(settings).__name__, "an ObserverSettings")
    return settings


def estimate_recording(recording: Recording, model, settings=None, *, gravity=None, progress=None,
                       max_gap: float | None = DEFAULT_MAX_GAP, should_stop=None, keep: bool = True,
                       spool: bool = False, spool_dir=None, **options) -> EstimationReport:
    """Run an estimator (default the SDRE observer, paper eqs. 16-18) over ``recording``.

    ``model``: the observer's :class:`~tendoscope.model.gvs.GVSModel`, or a
    :class:`~tendoscope.model.robot.Robot`, whose model is then built from the settings'
    ``basis`` (any spec, ``pod:dof=N`` included; default by tendon count) under ``gravity``
    [m/s^2] (default: the recording's, else
    :data:`~tendoscope.setups.observers.DEFAULT_GRAVITY`).
    ``settings``: an :class:`~tendoscope.estimation.setup.ObserverSettings`, or its fields as
    keyword ``options`` (``Q``, ``R``, ``alpha``, ``x0``, ``substeps``, ``estimator``,
    ``load_points``, ``load_noise``, ``process_noise``, ``measurement_noise``, ``P0``, or
    these three in a ``filter_options`` dict); defaults: :mod:`tendoscope.setups.observers`
    (the paper's weights 10, 0.1, 1; the straight rod at rest).
    ``progress(fraction)`` is called about 100 times. ``max_gap`` [s]: a longer gap between
    samples restarts the observer from its estimate (``None``: never; default
    :data:`DEFAULT_MAX_GAP`, as ``live``); ``should_stop``: see :func:`run_observer`.
    A tendon whose length rises with its tension gets a warning (:func:`check_length_sign`).

    Memory: the estimates stream through an
    :class:`~tendoscope.experiment.streaming.EstimateStream` (errors and counts as they
    come). ``keep`` (default) also keeps the per-sample arrays in the report (``q``,
    ``qdot``, ``tip``, ``status``, ``load``: about ``8 (2n + 4)`` bytes per sample), for
    short runs from Python; ``keep=False`` does not, so memory does not grow with the run
    beyond the recording and 8 bytes per ground-truth sample. ``spool=True`` writes the
    estimates-file rows to an anonymous temporary file in ``spool_dir`` (default the system
    temporary directory) as they come, for :func:`write_estimates` to copy.
    """
    settings = _settings(settings, options)
    obs, opts, model = observer_for(model, settings, recording.n_tendons, gravity, recording.gravity,
                                    recording.u_a[0], recording)
    check_max_gap(max_gap)
    meas = getattr(obs, "measurement", None)   # the readings it takes (default the y columns)
    y = recording.y_a if meas is None else measurement_readings(recording, meas)
    from tendoscope.experiment.estimates_file import EstimatesSpool
    from tendoscope.experiment.streaming import EstimateStream

    t = np.asarray(recording.t, dtype=float)
    sp = EstimatesSpool(spool_dir) if spool else None
    try:
        forces = not hasattr(getattr(obs, "load", None), "offset_drift")   # offsets are not forces
        stream = EstimateStream(model, recording, t, keep=keep, spool=sp, load_truth=forces)
        run, caught, _ = run_observer(obs, t, y, recording.u_a, progress, max_gap, should_stop, sink=stream)
        stream.finish()
    except BaseException:
        if sp is not None:
            sp.close()
        raise
    return make_report(recording, model, opts, run, stream, check_length_sign(recording) + caught, sp)


def observer_for(model, settings, n_tendons: int, gravity, recording_gravity, u_a0, recording=None):
    """``(estimator, options record, model)`` for a run over a recording of ``n_tendons``
    tendons whose first force sample is ``u_a0`` [N] (:func:`estimate_recording`'s rules for
    ``model`` and ``gravity``; ``recording_gravity``: its ``# gravity:`` or ``None``)."""
    from tendoscope.estimation.setup import build_observer
    from tendoscope.model.robot import Robot

    if isinstance(model, Robot):
        g = gravity if gravity is not None else (recording_gravity or None)
        if n_tendons != model.n_tendons:
            raise InputError("recording", f"{n_tendons} tendon(s)",
                             f"one y/u column pair per tendon of robot {model.name!r} ({model.n_tendons})")
        obs = build_observer(model, settings, g, u_a0=u_a0, recording=recording)
        model = obs.model
    else:
        if gravity is not None:
            raise InputError("gravity", gravity, "no gravity with a given model (its loads hold it)")
        if n_tendons != model.n_a:
            raise InputError("recording", f"{n_tendons} tendon(s)",
                             f"one y/u column pair per tendon of robot {model.robot.name!r} ({model.n_a})")
        obs = build_observer(model.robot, settings, u_a0=u_a0, model=model, recording=recording)
    return obs.estimator, obs.record, model


def check_max_gap(max_gap) -> None:
    if max_gap is not None and not (isinstance(max_gap, int | float) and max_gap > 0 and np.isfinite(max_gap)):
        raise InputError("max_gap", max_gap, "a time > 0 [s]")
