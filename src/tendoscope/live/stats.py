"""Counters of a live run, bounded whatever its length: counts per skip reason, resets,
losses, and latency histograms (no per-sample lists).

:class:`LatencyHistogram` keeps latencies in logarithmic bins of
:data:`LATENCY_BIN_RATIO` width from :data:`LATENCY_MIN_US` to :data:`LATENCY_MAX_US`
(about 2 300 integers), so a percentile is exact to within one bin (1 %) and the maximum is
exact, for a run of any length.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from tendoscope.live.rows import SKIP_REASONS

LATENCY_MIN_US = 0.1
"""[us] lower edge of the latency histogram (smaller values fall in its first bin)."""
LATENCY_MAX_US = 1e9
"""[us] upper edge of the latency histogram (1000 s; larger values fall in its last bin)."""
LATENCY_BIN_RATIO = 1.01
"""Ratio of the upper to the lower edge of one latency bin (1 % resolution)."""


class LatencyHistogram:
    """Latencies [us] in logarithmic bins: :meth:`add`, :meth:`percentile`, ``count``,
    ``max``. Memory is fixed (:data:`LATENCY_MIN_US`..:data:`LATENCY_MAX_US`)."""

    _LOG_RATIO = math.log(LATENCY_BIN_RATIO)
    _NBINS = int(math.ceil(math.log(LATENCY_MAX_US / LATENCY_MIN_US) / math.log(LATENCY_BIN_RATIO))) + 1

    def __init__(self):
        self.bins = np.zeros(self._NBINS, dtype=np.int64)
        self.count = 0
        self.max = None

    def add(self, us: float) -> None:
        if not math.isfinite(us):
            return
        k = 0 if us <= LATENCY_MIN_US else min(int(math.log(us / LATENCY_MIN_US) / self._LOG_RATIO) + 1,
                                                self._NBINS - 1)
        self.bins[k] += 1
        self.count += 1
        self.max = us if self.max is None else max(self.max, us)

    def percentile(self, p: float) -> float | None:
        """The ``p``-th percentile [us] (geometric centre of its bin; ``None`` if empty)."""
        if not self.count:
            return None
        rank = max(1, math.ceil(p / 100.0 * self.count))
        k = int(np.searchsorted(np.cumsum(self.bins), rank))
        if k == 0:
            return min(LATENCY_MIN_US, self.max)
        lo = LATENCY_MIN_US * LATENCY_BIN_RATIO ** (k - 1)
        return min(lo * math.sqrt(LATENCY_BIN_RATIO), self.max)


@dataclass
class LiveStats:
    """Counts and latencies of a live run (latencies in microseconds).

    ``samples`` estimates written; ``skipped`` per reason (:data:`~tendoscope.live.rows.SKIP_REASONS`);
    ``resets`` gap resets; ``resyncs`` clock resynchronisations; ``diverged`` estimates
    replaced by an observer restart (see :mod:`tendoscope.live.engine`); ``statics_failed``
    starts from the straight state because ``x0 = "statics"`` did not converge under the
    first forces; ``lost`` messages
    missing from the ``"seq"`` numbers; ``os_dropped`` datagrams the kernel dropped on a
    full receive buffer (Linux ``SO_RXQ_OVFL``; ``None`` where not available);
    ``reconnects`` ZeroMQ connections dropped (an oversized message) and made again;
    ``latency`` from the sender's ``"sent"`` stamp when messages carry one, else from
    arrival; ``processing`` always from arrival."""

    samples: int = 0
    mocap: int = 0
    skipped: dict = field(default_factory=lambda: {r: 0 for r in SKIP_REASONS})
    resets: int = 0
    resyncs: int = 0
    diverged: int = 0
    statics_failed: int = 0
    clipped_forces: int = 0
    non_finite: int = 0
    lost: int = 0
    os_dropped: int | None = None
    reconnects: int = 0
    latency: LatencyHistogram = field(default_factory=LatencyHistogram)
    processing: LatencyHistogram = field(default_factory=LatencyHistogram)
    sender_stamped: int = 0
    interrupted: int = 0
    started: float = field(default_factory=time.perf_counter)

    @property
    def skipped_total(self) -> int:
        return sum(self.skipped.values())

    def percentile(self, p: float) -> float | None:
        return self.latency.percentile(p)

    def summary(self) -> dict:
        lat, proc = self.latency, self.processing
        src = "sender" if self.sender_stamped == self.samples and self.samples else (
            "mixed" if self.sender_stamped else "arrival")
        return {"samples": self.samples, "skipped": self.skipped_total, **{f"skipped_{k}": v for k, v in
                self.skipped.items()}, "resets": self.resets, "resyncs": self.resyncs,
                "diverged": self.diverged, "statics_failed": self.statics_failed, "mocap": self.mocap,
                "clipped_forces": self.clipped_forces, "non_finite": self.non_finite,
                "lost": self.lost, "os_dropped": self.os_dropped, "reconnects": self.reconnects,
                "latency_from": src, "latency_p50_us": lat.percentile(50), "latency_p99_us": lat.percentile(99),
                "latency_max_us": lat.max, "processing_p50_us": proc.percentile(50),
                "processing_p99_us": proc.percentile(99), "processing_max_us": proc.max,
                "wall_time_s": time.perf_counter() - self.started}

    def summary_line(self) -> str:
        s = self.summary()

        def us(v):
            return "n/a" if v is None else f"{v:.0f} us"

        sk = ", ".join(f"{v} {k.replace('_', '-')}" for k, v in self.skipped.items() if v)
        loss = []
        if s["lost"]:
            loss.append(f"{s['lost']} lost (seq gaps)")
        if s["os_dropped"]:
            loss.append(f"{s['os_dropped']} dropped by the OS (receive buffer full)")
        if s["reconnects"]:
            loss.append(f"{s['reconnects']} ZeroMQ reconnects (oversized message)")
        return (f"live: {s['samples']} samples, {s['skipped']} skipped{f' ({sk})' if sk else ''}, "
                f"{s['resets']} gap resets, {s['resyncs']} clock resyncs, {s['mocap']} mocap"
                + (f", {'; '.join(loss)}" if loss else "")
                + (", statics start not converged (started straight)" if s["statics_failed"] else "")
                + (f", {s['diverged']} DIVERGED (observer restarted)" if s["diverged"] else "")
                + (f", {s['non_finite']} NON-FINITE or diverged estimates" if s["non_finite"] else "")
                + f"; latency (from {s['latency_from']}) p50 {us(s['latency_p50_us'])}, "
                f"p99 {us(s['latency_p99_us'])}, max {us(s['latency_max_us'])}")
