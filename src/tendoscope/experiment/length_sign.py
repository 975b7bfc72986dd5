"""The sign check of the tendon length readings: a pulled tendon is reeled in, so its length
change ``y_k`` falls as its tension ``T_k = -u_k`` rises. :class:`LengthSign` accumulates the
correlation of the sample-to-sample changes block by block (a streamed recording);
:func:`check_length_sign` applies it to a loaded recording."""

from __future__ import annotations

import numpy as np


class LengthSign:
    """:func:`check_length_sign` over readings that come block by block: the correlation of ``dy_k`` and ``dT_k`` merged from per-block means and
    co-moments (Chan et al.'s pairwise update), so no reading is kept."""

    def __init__(self, n: int):
        self.n = n
        self.count = 0                  # differences so far
        self.K = 0                      # samples so far
        self.mean = np.zeros((2, n))
        self.m2 = np.zeros((2, n))      # sums of squared deviations (dy, dT)
        self.cxy = np.zeros(n)          # sum of co-deviations
        self.lo = np.full((2, n), np.inf)
        self.hi = np.full((2, n), -np.inf)
        self._last = None

    def add(self, y_a, u_a) -> None:
        """The next samples: ``y_a``, ``u_a`` (B, n) [m], [N]."""
        if not len(y_a):
            return
        self.K += len(y_a)
        v = np.stack([y_a, -u_a])       # (2, B, n)
        if self._last is not None:
            v = np.concatenate([self._last[:, None, :], v], axis=1)
        self._last = v[:, -1, :].copy()
        d = np.diff(v, axis=1)          # (2, B', n)
        m = d.shape[1]
        if m == 0:
            return
        self.lo = np.minimum(self.lo, d.min(axis=1))
        self.hi = np.maximum(self.hi, d.max(axis=1))
        mb = d.mean(axis=1)
        dev = d - mb[:, None, :]
        m2b = np.sum(dev**2, axis=1)
        cb = np.sum(dev[0] * dev[1], axis=0)
        na, N = self.count, self.count + m
        delta = mb - self.mean
        self.m2 += m2b + delta**2 * na * m / N
        self.cxy += cb + delta[0] * delta[1] * na * m / N
        self.mean += delta * m / N
        self.count = N

    def warnings(self, min_corr: float = 0.3) -> list[str]:
        out = []
        if self.K < 10:
            return out
        for k in range(self.n):
            if not (self.hi[0, k] > self.lo[0, k] and self.hi[1, k] > self.lo[1, k]):
                continue   # no variation: not judged
            c = float(self.cxy[k] / np.sqrt(self.m2[0, k] * self.m2[1, k]))
            c = min(1.0, max(-1.0, c))
            if c > min_corr:
                out.append(length_sign_warning(k, c))
        return out


def check_length_sign(recording, min_corr: float = 0.3) -> list[str]:
    """Warnings for tendons whose length change ``y_k`` *rises* with their tension
    ``T_k = -u_k``: the correlation of the sample-to-sample changes ``dy_k`` and ``dT_k``
    is above ``min_corr``. A pulled tendon is reeled in, so ``y_k`` falls as ``T_k`` rises
    (negative correlation); a positive one means the sign of ``y`` is flipped (an encoder
    counting the other way). Tendons with no variation are not judged."""
    sign = LengthSign(recording.n_tendons)
    sign.add(recording.y_a, recording.u_a)
    return sign.warnings(min_corr)


def length_sign_warning(k: int, c: float) -> str:
    """The warning of :func:`check_length_sign` for tendon index ``k`` with correlation ``c``."""
    return (f"tendon {k + 1}: its length change y{k + 1} rises with its tension (correlation of "
            f"dy and dT {c:+.2f}); a pulled tendon is reeled in (y falls): is the sign of "
            f"y{k + 1} flipped?")
