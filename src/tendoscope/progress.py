"""A small text progress bar for long runs (stderr; no dependency)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``bar = ProgressBar("simulate"); bar(fraction); bar.close()``. Draws on stderr only
    when it is a terminal, unless ``force`` is set; ``enabled=False`` makes it silent."""

    def __init__(self, label: str, enabled: bool = True, force: bool = False, width: int = 30):
        self.label = label
        self.width = width
        self.enabled = enabled and (force or sys.stderr.isatty())
        self.t0 = time.perf_counter()
        self._last = -1

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        pct = int(100 * min(max(fraction, 0.0), 1.0))
        if pct == self._last:
            return
        self._last = pct
        filled = int(self.width * pct / 100)
        el = time.perf_counter() - self.t0
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {pct:3d}% {el:6.1f} s")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._last >= 0:
            sys.stderr.write("\n")
            sys.stderr.flush()
