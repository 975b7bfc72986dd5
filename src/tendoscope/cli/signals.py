"""Signals deferred around compiled code, shared by ``tendoscope live`` and ``estimate``.

Ctrl-C (SIGINT) or SIGTERM landing inside numba-compiled code (or its cache loading) can end
in ``SystemError: CPUDispatcher(...) returned a result with an exception set``. So a long
command installs :func:`stop_on_signals`: the handler only sets a
:class:`~tendoscope.live.stream.StopRequest`, which the loop polls between samples (and
raises ``KeyboardInterrupt`` there: exit 130, outputs untouched); only while the command waits
for input or reads files (``stop.waiting``) does the handler raise at once.
"""

from __future__ import annotations


def stop_on_signals():
    """Ctrl-C (SIGINT) and SIGTERM end the run with the summary line, even when the process
    was started with SIGINT ignored (a background job). Returns ``(restore, stop)``:
    ``restore()`` puts the previous handlers back; ``stop`` is the
    :class:`~tendoscope.live.stream.StopRequest` the loop polls. The handler interrupts only
    a wait for input; during an update (compiled code) it just sets the request, which the
    loop honours after that sample."""
    import signal
    import threading

    from tendoscope.live.stream import StopRequest

    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        return (lambda: None), stop

    def handler(signum, frame):
        stop.requested = True
        stop.signal = int(signum)
        if stop.waiting:
            raise KeyboardInterrupt

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore():
        for s, h in old.items():
            signal.signal(s, h)

    return restore, stop
