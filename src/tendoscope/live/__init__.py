"""Live estimation from streamed readings, replay of recordings as streams.

- :mod:`tendoscope.live.transport`: stream addresses (``-``, ``udp://``, ``zmq+tcp://``,
  CSV files) with receive timeouts;
- :mod:`tendoscope.live.rows`: the message formats and the per-row check (the recording
  format's rules, one row at a time);
- :mod:`tendoscope.live.engine`: :class:`~tendoscope.live.engine.LiveEstimator`, with the
  rules for bad, duplicate, late and missing samples, clock jumps, several senders and
  divergence;
- :mod:`tendoscope.live.stream`: :func:`~tendoscope.live.stream.run_stream` (the
  ``tendoscope live`` loop), the output formats and the stdin preamble;
- :mod:`tendoscope.live.stats`: the run's bounded counters and latency histograms;
- :mod:`tendoscope.live.replay`: ``tendoscope replay``.

No physics here: the estimator is the one ``tendoscope estimate`` runs.
"""

DEFAULT_MAX_GAP = 0.1
"""[s] a longer time between accepted actuator samples restarts the observer (10 samples at
the prototype's 100 Hz: longer than any jitter, short enough that the first-order hold
across it would invent readings)."""

CLOCK_JUMP_FACTOR = 100.0
"""A sample more than this many ``max_gap`` after the last accepted one (10 s at the default
``max_gap``) is a clock jump, trusted only once :data:`RESYNC_SAMPLES` samples agree on it
(a shorter gap just restarts the observer). Longer than any pause of a running sender that
should pass unnoticed; short enough that one wild stamp (``t = 1e300``) cannot take the
stream's clock away."""

RESYNC_SAMPLES = 3
"""Agreeing samples (increasing, spaced by at most ``max_gap``) after a clock jump before the
stream is resynchronised on them: one stray packet never moves the clock, a restarted
sender costs two samples."""

DIVERGENCE_STRAIN = 1.0
"""Largest plausible strain of an estimate: surface bending / twist strain ``r |kappa|`` and
stretch / shear, at every node. Beyond 1 (100 %) the centre line curls tighter than the
rod's own radius or doubles its length: not a rod, an observer that has diverged."""
