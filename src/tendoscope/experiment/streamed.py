"""``estimate`` over a recording read block by block: memory that does not grow with it.

:func:`estimate_file` reads a recording CSV with
:class:`~tendoscope.experiment.recording_blocks.RecordingReader`, and for each block feeds its
ground truth to an :class:`~tendoscope.experiment.streaming.EstimateStream`, then its samples
to the observer (:class:`~tendoscope.experiment.evaluation.ObserverLoop`): the same estimates,
figures and estimates file as :func:`~tendoscope.experiment.evaluation.estimate_recording` on
the loaded recording, while nothing of the recording is kept but its sample times.
:class:`~tendoscope.experiment.length_sign.LengthSign` checks the tendon lengths' sign over
such blocks. Memory: the process, one block of rows and estimates, and 8 bytes per actuator sample
plus 16 per ground-truth sample (their times and the tip errors), whatever the length.
"""

from __future__ import annotations

from tendoscope.errors import InputError
from tendoscope.experiment.evaluation import (
    DEFAULT_MAX_GAP,
    ObserverLoop,
    _settings,
    check_max_gap,
    make_report,
    observer_for,
)
from tendoscope.experiment.length_sign import LengthSign
from tendoscope.experiment.recording_blocks import BLOCK_ROWS as READ_ROWS
from tendoscope.experiment.recording_blocks import RecordingReader
from tendoscope.experiment.recording_types import RecordingHead
from tendoscope.experiment.streaming import EstimateStream


def estimate_file(path, robot, settings=None, *, gravity=None, progress=None,
                  max_gap: float | None = DEFAULT_MAX_GAP,
                  should_stop=None, spool: bool = False, spool_dir=None, block: int | None = None,
                  recording_options: dict | None = None, waiting=None, **options):
    """:func:`~tendoscope.experiment.evaluation.estimate_recording` over a recording CSV read
    block by block (:class:`~tendoscope.experiment.recording_blocks.RecordingReader`, ``block``
    actuator rows at a time, default its :data:`~tendoscope.experiment.recording_blocks.BLOCK_ROWS`;
    ``recording_options``: its keyword arguments, as those of
    :func:`~tendoscope.experiment.recording.load_recording`): the same estimates, figures and
    estimates file, with memory that does not grow with the recording beyond 8 bytes per
    actuator sample and 16 per ground-truth sample (their times and the tip errors, which the
    median and convergence rules need). The report keeps no per-sample arrays (``q`` ...
    ``None``, ``truth_tip`` empty) and its ``recording`` is a
    :class:`~tendoscope.experiment.recording_blocks.StreamedRecording`.

    The observer reads the tendon lengths only (``settings.sensors`` ``("tendons",)``; other
    sensors need the whole recording: :class:`~tendoscope.errors.InputError`); it is built
    from the header's metadata and the first sample (a
    :class:`~tendoscope.experiment.recording_types.RecordingHead`), so a ``# tendon_std:``
    sets the tendons' noise as in the whole-file estimate (``settings.tendon_std`` wins). A bad line stops
    the run where it is read, with the whole-file loader's message; the whole-file rules are
    checked before the first sample when the file fits in one block, else after the last
    one (module docstring of :mod:`tendoscope.experiment.recording_blocks`).
    ``progress(fraction)``: by the part of the file read (not called for stdin or a pipe).
    ``waiting``: an object (a :class:`~tendoscope.live.stream.StopRequest`) whose ``waiting``
    attribute is ``True`` while the file is read and ``False`` while compiled code runs."""
    from tendoscope.experiment.estimates_file import EstimatesSpool

    settings = _settings(settings, options)
    if tuple(settings.sensors) != ("tendons",):
        raise InputError("sensors", ",".join(settings.sensors),
                         "tendon readings only when the recording is read block by block "
                         "(estimate_recording reads it whole)")
    check_max_gap(max_gap)
    n_tendons = robot.n_tendons if hasattr(robot, "n_tendons") else robot.n_a
    reader = RecordingReader(path, n_tendons, block=block or READ_ROWS,
                             **(recording_options or {}))
    sp = None
    def read(it):
        if waiting is None:
            return next(it, None)
        waiting.waiting = True   # no compiled code while reading: a signal may stop it at once
        try:
            return next(it, None)
        finally:
            waiting.waiting = False

    with reader:
        blocks = iter(reader)
        first = read(blocks)
        if first is None or reader.done:
            reader.finish()   # the whole file in one block: its rules before any sample
        if first is None:
            raise AssertionError("finish raises for a recording without samples")
        # the observer of the whole-file estimate: the preamble's settings (# tendon_std: ...) by
        # the same road (build_observer's recording), from the header and the first sample
        head = RecordingHead(reader.path, reader.metadata, first.t[:1], first.u_a[:1])
        obs, opts, model = observer_for(robot, settings, reader.n_tendons, gravity, reader.gravity,
                                        first.u_a[0], head)
        meas = getattr(obs, "measurement", None)
        if meas is not None and list(meas.columns) != [f"y{k + 1}" for k in range(reader.n_tendons)]:
            raise InputError("measurement", ",".join(meas.columns),
                             "the tendon lengths y1..yn when the recording is read block by block")
        sp = EstimatesSpool(spool_dir) if spool else None
        try:
            forces = not hasattr(getattr(obs, "load", None), "offset_drift")   # offsets are not forces
            stream = EstimateStream(model, keep=False, spool=sp, load_truth=forces, marker_X=reader.marker_X)
            loop = ObserverLoop(obs, max_gap, should_stop, sink=stream)
            sign = LengthSign(reader.n_tendons)
            shown = -1
            blk = first
            while blk is not None:
                stream.truth(blk.mocap_t, blk.tip, blk.markers, blk.fext)   # before the estimates it follows
                sign.add(blk.y_a, blk.u_a)
                loop.feed(blk.t, blk.y_a, blk.u_a)
                f = reader.fraction()
                if progress is not None and f is not None and int(100 * f) > shown:
                    shown = int(100 * f)
                    progress(f)
                blk = read(blocks)
            rec = reader.finish()
            stream.finish()
        except BaseException:
            if sp is not None:
                sp.close()
            raise
    run, caught, _ = loop.result(rec.t)
    return make_report(rec, model, opts, run, stream, sign.warnings() + caught, sp)
