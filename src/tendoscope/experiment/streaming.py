"""Per-sample estimates consumed as they come: the bounded-memory path of ``estimate``.

:class:`EstimateStream` takes the estimates of :func:`~tendoscope.experiment.evaluation.run_observer`
one sample at a time into a block of :data:`BLOCK_ROWS` rows; each full block is

- written to an :class:`~tendoscope.experiment.estimates_file.EstimatesSpool` (the body of
  the estimates file, on disk) when asked,
- compared with the recording's ground truth: the estimated tip, load and ``q`` are
  interpolated linearly at the motion-capture times that fall inside the block (with the
  previous block's last sample as the left neighbour, so every value is the one
  ``np.interp`` gives over the whole run), the tip error goes into a float64 series (one
  number per ground-truth sample: the median and the convergence rule of
  :mod:`tendoscope.experiment.evaluation` need all of them), the marker errors into running
  sums, the load error into its series,
- counted (statuses, non-finite estimates, the first diverged sample),
- and copied into whole-run arrays only with ``keep=True`` (the in-memory results of a
  short run from Python).

So without ``keep`` the memory of a run is the recording, one block and 8 bytes per
ground-truth sample, whatever its length.
"""

from __future__ import annotations

import numpy as np

from tendoscope.estimation.base import STATUS_DIVERGED, _tip_or_nan

BLOCK_ROWS = 1000
"""Estimates buffered before they are written, interpolated and counted."""

MARKER_STATIONS = 201
"""Centre-line stations at which the estimated shape is evaluated for the marker errors
(the marker point is interpolated linearly between them)."""


def _span(times, lo, hi, tol=0.0):
    """``slice`` of the sorted ``times`` in ``[lo - tol, hi + tol]``."""
    a = int(np.searchsorted(times, lo - tol, side="left"))
    b = int(np.searchsorted(times, hi + tol, side="right"))
    return slice(a, max(a, b))


def _interp(x, xp, fp):
    """``np.interp`` of every column of ``fp`` (B, m) at ``x`` -> (len(x), m)."""
    if fp.shape[1] == 0:
        return np.zeros((len(x), 0))
    return np.stack([np.interp(x, xp, fp[:, k]) for k in range(fp.shape[1])], axis=1)


class EstimateStream:
    """Sink of the per-sample estimates of one run over ``recording`` (module docstring).

    ``model``: the observer's model; ``t``: every sample time of the run [s] (sorted,
    the recording's); ``keep``: also keep whole-run arrays ``q``, ``qdot``, ``tip``,
    ``status``, ``load``, ``tip_at_truth``; ``spool``: an
    :class:`~tendoscope.experiment.estimates_file.EstimatesSpool` or ``None``.
    Call :meth:`add` per sample, then :meth:`finish` once."""

    def __init__(self, model, recording, t, keep: bool = True, spool=None, block: int = BLOCK_ROWS):
        self.model, self.keep, self.spool = model, keep, spool
        self.t = t
        K, n = len(t), model.n
        self.K, self.n, self.block = K, n, int(block)
        self._bt = np.empty(self.block)
        self._bq = np.empty((self.block, n))
        self._bqd = np.empty((self.block, n))
        self._bst: list = []
        self._bload = None
        self._i = 0
        self.k = 0                      # samples taken
        self._prev = None               # (t, q, tip, load) of the previous block's last sample
        self.status_counts: dict[str, int] = {}
        self.bad = 0                    # samples diverged or with a non-finite tip
        self.first_bad_t = None
        self.final_tip = None
        self.final_load = None
        if keep:
            self.q, self.qdot, self.tip = np.empty((K, n)), np.empty((K, n)), np.empty((K, 3))
            self.status = np.empty(K, dtype=object)
        else:
            self.q = self.qdot = self.tip = self.status = None
        self.load = None
        # ---- ground truth inside the span of the samples (views, not copies)
        t0, t1 = (float(t[0]), float(t[-1])) if K else (0.0, -1.0)
        if len(recording.tip) and bool(np.all(np.isfinite(recording.tip[:, 0]))):
            tt, ttip = recording.mocap_t, recording.tip   # every mocap row has a tip: no copy
        else:
            tt, ttip = recording.truth_t, recording.truth_tip
        s = _span(tt, t0, t1, 1e-12) if K else slice(0, 0)
        self.truth_t, self.truth_tip = tt[s], ttip[s]
        self.tip_error = np.empty(len(self.truth_t))
        self.tip_at_truth = np.empty((len(self.truth_t), 3)) if keep else None
        self._jt = 0
        # markers: mocap times inside [t0, t1] (no tolerance, as before)
        self.marker_X = list(recording.marker_X)
        self._ms = _span(recording.mocap_t, t0, t1) if (K and self.marker_X and len(recording.mocap_t)) \
            else slice(0, 0)
        self._mt = recording.mocap_t[self._ms]
        self._mk = recording.markers[self._ms] if self._mt.size else None
        self._jm = 0
        nm = len(self.marker_X)
        self._msum, self._msq, self._mcount = np.zeros(nm), np.zeros(nm), np.zeros(nm, dtype=np.int64)
        self._Xs = np.linspace(0.0, model.L, MARKER_STATIONS)
        # load truth
        self._load_rec = recording if recording.has_load_truth else None
        self.load_truth_t = self.load_error = None
        self._jl = 0

    # ------------------------------------------------------------------ input

    def add(self, t: float, q, qdot, status: str, load=None) -> None:
        """One estimate: time [s], ``q``, ``qdot`` (n,), status name, load values or ``None``."""
        i = self._i
        if load is not None and self._bload is None:
            self._start_load(len(load))
        self._bt[i] = t
        self._bq[i] = q
        self._bqd[i] = qdot
        self._bst.append(status)
        if self._bload is not None:
            self._bload[i] = load
        self._i = i + 1
        if self._i == self.block:
            self._flush()

    def _start_load(self, nw: int) -> None:
        if self.k or self._i:
            raise ValueError("load estimates must start at the first sample")
        self._bload = np.empty((self.block, nw))
        if self.keep:
            self.load = np.empty((self.K, nw))
        if self._load_rec is not None and nw >= 3:
            rec = self._load_rec
            s = _span(rec.load_truth_t, float(self.t[0]), float(self.t[-1]), 1e-12)
            self.load_truth_t, self._load_truth = rec.load_truth_t[s], rec.load_truth[s]
            self.load_error = np.empty(len(self.load_truth_t))

    # ------------------------------------------------------------------ blocks

    def _flush(self) -> None:
        B = self._i
        if B == 0:
            return
        k0 = self.k
        bt, bq, bqd, st = self._bt[:B], self._bq[:B], self._bqd[:B], self._bst
        tip = np.empty((B, 3))
        for i in range(B):
            tip[i] = _tip_or_nan(self.model, bq[i])
        load = self._bload[:B] if self._bload is not None else None
        if self.keep:
            self.q[k0:k0 + B], self.qdot[k0:k0 + B], self.tip[k0:k0 + B] = bq, bqd, tip
            self.status[k0:k0 + B] = st
            if load is not None:
                self.load[k0:k0 + B] = load
        if self.spool is not None:
            self.spool.write(bt, st, bq, bqd, tip, load)
        for name in st:
            self.status_counts[name] = self.status_counts.get(name, 0) + 1
        bad = np.array([s == STATUS_DIVERGED for s in st]) | ~np.all(np.isfinite(tip), axis=1)
        if np.any(bad):
            if self.first_bad_t is None:
                self.first_bad_t = float(bt[int(np.argmax(bad))])
            self.bad += int(bad.sum())
        # neighbours for the interpolation: the previous block's last sample, then this block
        if self._prev is None:
            xt, xtip, xq, xl = bt, tip, bq, load
        else:
            pt, pq, ptip, pl = self._prev
            xt, xtip, xq = np.r_[pt, bt], np.vstack([ptip, tip]), np.vstack([pq, bq])
            xl = None if load is None else np.vstack([pl, load])
        last = self.k + B == self.K
        self._truth(xt, xtip, last)
        self._markers(xt, xq, last)
        if xl is not None and self.load_error is not None:
            self._loads(xt, xl, last)
        self._prev = (bt[-1], bq[-1].copy(), tip[-1].copy(), None if load is None else load[-1].copy())
        self.final_tip = tip[-1].copy()
        self.final_load = None if load is None else load[-1].copy()
        self.k += B
        self._i = 0
        self._bst = []

    @staticmethod
    def _upto(times, j, xt, last):
        """End index of the times from ``j`` this block interpolates: those before its last
        sample (that one is the next block's left neighbour), all of them in the last block."""
        return len(times) if last else max(j, int(np.searchsorted(times, xt[-1], side="left")))

    def _truth(self, xt, xtip, last):
        j = self._jt
        h = self._upto(self.truth_t, j, xt, last)
        if h > j:
            est = _interp(self.truth_t[j:h], xt, xtip)
            self.tip_error[j:h] = np.linalg.norm(est - self.truth_tip[j:h], axis=1)
            if self.tip_at_truth is not None:
                self.tip_at_truth[j:h] = est
        self._jt = h

    def _markers(self, xt, xq, last):
        j = self._jm
        h = self._upto(self._mt, j, xt, last)
        if h <= j:
            return
        qi = _interp(self._mt[j:h], xt, xq)
        nm = len(self.marker_X)
        pos = np.full((h - j, nm, 3), np.nan)   # estimated marker points, one shape at a time
        for r_, q in enumerate(qi):
            if np.all(np.isfinite(q)) and np.max(np.abs(q)) <= 1e6:
                r = self.model.shape(q, MARKER_STATIONS)[1]
                for i, X in enumerate(self.marker_X):
                    pos[r_, i] = [np.interp(X, self._Xs, r[:, c]) for c in range(3)]
        meas = self._mk[j:h]
        for i in range(nm):
            good = np.all(np.isfinite(meas[:, i]), axis=1)
            d = np.linalg.norm(pos[good, i] - meas[good, i], axis=1)
            self._msum[i] += float(np.sum(d))
            self._msq[i] += float(np.sum(d**2))
            self._mcount[i] += int(good.sum())
        self._jm = h

    def _loads(self, xt, xl, last):
        j = self._jl
        h = self._upto(self.load_truth_t, j, xt, last)
        if h > j:
            F = _interp(self.load_truth_t[j:h], xt, xl[:, :3])
            self.load_error[j:h] = np.linalg.norm(F - self._load_truth[j:h], axis=1)
        self._jl = h

    # ------------------------------------------------------------------ output

    def finish(self) -> None:
        """Process the last, partial block (call once, after the last :meth:`add`)."""
        self._flush()
        if self.k != self.K:
            raise ValueError(f"{self.k} estimates for {self.K} samples")

    def marker_errors(self) -> list[dict]:
        """Per marker: ``X_m``, ``mean_error_m``, ``rms_error_m``, ``samples`` (``None``
        error without a finite measurement inside the run, or beyond the rod's length)."""
        out = []
        for i, X in enumerate(self.marker_X):
            c = int(self._mcount[i])
            if c == 0 or X > self.model.L * (1 + 1e-9):
                out.append({"X_m": X, "mean_error_m": None, "samples": 0})
                continue
            out.append({"X_m": X, "mean_error_m": float(self._msum[i] / c),
                        "rms_error_m": float(np.sqrt(self._msq[i] / c)), "samples": c})
        return out
