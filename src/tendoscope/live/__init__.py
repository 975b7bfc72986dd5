"""Live estimation from streamed readings, replay of recordings as streams.

- :mod:`tendoscope.live.transport`: stream addresses (``-``, ``udp://``, ``zmq+tcp://``,
  CSV files) with receive timeouts;
- :mod:`tendoscope.live.rows`: the message formats and the per-row check (the recording
  format's rules, one row at a time);
- :mod:`tendoscope.live.engine`: :class:`~tendoscope.live.engine.LiveEstimator` and
  :func:`~tendoscope.live.engine.run_stream` (the ``tendoscope live`` loop), with the
  rules for bad, duplicate, late and missing samples and the latency statistics;
- :mod:`tendoscope.live.replay`: ``tendoscope replay``.

No physics here: the estimator is the one ``tendoscope estimate`` runs.
"""

DEFAULT_MAX_GAP = 0.1
"""[s] a longer time between accepted actuator samples restarts the observer (10 samples at
the prototype's 100 Hz: longer than any jitter, short enough that the first-order hold
across it would invent readings)."""
