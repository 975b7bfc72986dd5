"""Per-sample estimates consumed as they come: the bounded-memory path of ``estimate``.

:class:`EstimateStream` takes the estimates of :func:`~tendoscope.experiment.evaluation.run_observer`
(or :class:`~tendoscope.experiment.evaluation.ObserverLoop`) one sample at a time into a
block of :data:`BLOCK_ROWS` rows; each full block is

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

The ground truth is a loaded recording's, or comes in block by block (:meth:`EstimateStream.truth`)
ahead of the estimates it falls between: :func:`tendoscope.experiment.streamed.estimate_file` reads a recording CSV with
:class:`~tendoscope.experiment.recording_blocks.RecordingReader` and feeds each block's ground
truth, then its samples to the observer, so nothing of the recording is kept but its sample
times.
"""

from __future__ import annotations

from array import array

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


TRUTH_TOL = 1e-12
"""[s] ground-truth times this close outside the span of the samples still count (tip, load)."""


class _Queue:
    """Ground-truth rows (sorted times with their values) waiting for the estimates around
    them: appended in time order, taken from the front (views where one part suffices)."""

    def __init__(self):
        self.parts: list = []   # [times, values, start index]

    def put(self, t, v) -> None:
        if len(t):
            self.parts.append([t, v, 0])

    def take(self, hi, side: str) -> tuple:
        """Rows with time ``< hi`` (``side="left"``) or ``<= hi`` (``"right"``)."""
        ts, vs = [], []
        while self.parts:
            t, v, a = self.parts[0]
            b = int(np.searchsorted(t, hi, side=side)) if a < len(t) else a
            b = max(a, b)
            if b > a:
                ts.append(t[a:b])
                vs.append(v[a:b])
            if b < len(t):
                self.parts[0][2] = b
                break
            self.parts.pop(0)
        if len(ts) == 1:
            return ts[0], vs[0]
        if not ts:
            return None, None
        return np.concatenate(ts), np.concatenate(vs)

    def clear(self) -> None:
        self.parts = []


class _Series:
    """A float64 series grown block by block (8 bytes per value, no list of objects)."""

    def __init__(self, width: int = 0):
        self.buf, self.width = array("d"), width

    def extend(self, x) -> None:
        self.buf.frombytes(np.ascontiguousarray(x, dtype=float).tobytes())

    def array(self) -> np.ndarray:
        a = np.frombuffer(self.buf, dtype=float) if len(self.buf) else np.zeros(0)
        return a.reshape(-1, self.width) if self.width else a


class EstimateStream:
    """Sink of the per-sample estimates of one run (module docstring).

    ``model``: the observer's model. With ``recording`` (a loaded
    :class:`~tendoscope.experiment.recording.Recording`) and ``t`` (every sample time of the
    run [s], sorted, the recording's), the ground truth is the recording's; ``keep``: also
    keep whole-run arrays ``q``, ``qdot``, ``tip``, ``status``, ``load``, ``tip_at_truth``.
    Without them (a recording read block by block, :mod:`tendoscope.experiment.recording_blocks`),
    the ground truth comes in with :meth:`truth` before the estimates it follows, the markers
    are at ``marker_X`` [m], and ``keep`` must be ``False``.
    ``spool``: an :class:`~tendoscope.experiment.estimates_file.EstimatesSpool` or ``None``;
    ``load_truth``: compare the estimated load with the recording's force truth (``False`` when
    the estimated components are not forces, e.g. load-cell offsets).
    Call :meth:`add` per sample, then :meth:`finish` once."""

    def __init__(self, model, recording=None, t=None, keep: bool = True, spool=None, block: int = BLOCK_ROWS,
                 load_truth: bool = True, marker_X=()):
        self.model, self.keep, self.spool = model, keep, spool
        if (recording is None) != (t is None):
            raise ValueError("give both recording and t, or neither")
        if keep and t is None:
            raise ValueError("keep needs the recording and its sample times")
        self.t = t
        K, n = (None if t is None else len(t)), model.n
        self.K, self.n, self.block = K, n, int(block)
        self._bt = np.empty(self.block)
        self._bq = np.empty((self.block, n))
        self._bqd = np.empty((self.block, n))
        self._bst: list = []
        self._bload = None
        self._i = 0
        self.k = 0                      # samples taken
        self._t0 = None                 # the first sample's time
        self._prev = None               # (t, q, tip, load) of the previous block's last sample
        self._last_done = False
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
        self._tq, self._mq, self._lq = _Queue(), _Queue(), _Queue()
        self._tt, self._terr = _Series(), _Series()
        self._ttip = _Series(3) if recording is not None else None   # measured tips: not in a streamed run
        self._at = _Series(3) if keep else None
        self._lt, self._lerr = _Series(), _Series()
        self._load_seen = False         # a finite ground-truth force anywhere in the recording
        self._load_on = load_truth      # still collecting load truth (until no load estimate)
        self.marker_X = list(recording.marker_X if recording is not None else marker_X)
        nm = len(self.marker_X)
        self._msum, self._msq, self._mcount = np.zeros(nm), np.zeros(nm), np.zeros(nm, dtype=np.int64)
        self._Xs = np.linspace(0.0, model.L, MARKER_STATIONS)
        self.truth_t = self.truth_tip = self.tip_error = self.tip_at_truth = None
        self.load_truth_t = self.load_error = None
        if recording is not None:
            if K:
                self.truth(recording.mocap_t, recording.tip, recording.markers,
                           recording.fext if recording.has_load_truth else None)

    # ------------------------------------------------------------------ input

    def truth(self, mocap_t, tip, markers=None, fext=None) -> None:
        """Ground-truth rows after the previous ones (as the arrays of
        :class:`~tendoscope.experiment.recording.Recording`: times [s], tip (M, 3) [m],
        markers (M, n_markers, 3) [m], ground-truth force (M, 3) [N] or ``None``, ``NaN``
        where a row has none); every row before the last sample :meth:`add` will get."""
        if not len(mocap_t):
            return
        ok = np.isfinite(tip[:, 0])
        if ok.all():
            self._tq.put(mocap_t, tip)
        elif ok.any():
            self._tq.put(mocap_t[ok], tip[ok])
        if self.marker_X and markers is not None:
            self._mq.put(mocap_t, markers)
        if fext is not None:
            ok = np.isfinite(fext[:, 0])
            if ok.any():
                self._load_seen = True
                if self._load_on:
                    self._lq.put(mocap_t[ok], fext[ok])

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
            self._flush(self.K is not None and self.k + self._i == self.K)

    def _start_load(self, nw: int) -> None:
        if self.k or self._i:
            raise ValueError("load estimates must start at the first sample")
        self._bload = np.empty((self.block, nw))
        if self.keep:
            self.load = np.empty((self.K, nw))
        if nw < 3:
            self._load_on = False

    # ------------------------------------------------------------------ blocks

    def _flush(self, last: bool) -> None:
        B = self._i
        if self._last_done or (B == 0 and not last):
            return
        if B == 0 and self._prev is None:   # no sample at all
            self._last_done = True
            return
        k0 = self.k
        bt, bq, bqd, st = self._bt[:B], self._bq[:B], self._bqd[:B], self._bst
        if self._t0 is None:
            self._t0 = float(bt[0])
        tip = np.empty((B, 3))
        for i in range(B):
            tip[i] = _tip_or_nan(self.model, bq[i])
        load = self._bload[:B] if self._bload is not None else None
        if self._bload is None or not self._load_on:   # no load estimate (or no force): no load truth
            self._load_on = False
            self._lq.clear()
        if self.keep:
            self.q[k0:k0 + B], self.qdot[k0:k0 + B], self.tip[k0:k0 + B] = bq, bqd, tip
            self.status[k0:k0 + B] = st
            if load is not None:
                self.load[k0:k0 + B] = load
        if B:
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
        self._truth(xt, xtip, last)
        self._markers(xt, xq, last)
        if self._load_on and xl is not None:
            self._loads(xt, xl, last)
        if B:
            self._prev = (bt[-1], bq[-1].copy(), tip[-1].copy(), None if load is None else load[-1].copy())
            self.final_tip = tip[-1].copy()
            self.final_load = None if load is None else load[-1].copy()
        self.k += B
        self._i = 0
        self._bst = []
        self._last_done = last

    def _take(self, q, xt, last, tol):
        """The queued rows this block interpolates: from the first sample's time (less
        ``tol``) to before its last sample (that one is the next block's left neighbour),
        to its last sample (plus ``tol``) in the last block."""
        t, v = q.take(self._t0 - tol, "left")   # before the first sample: not inside the run
        t, v = q.take(xt[-1] + tol, "right") if last else q.take(xt[-1], "left")
        return t, v

    def _truth(self, xt, xtip, last):
        tt, meas = self._take(self._tq, xt, last, TRUTH_TOL)
        if tt is None:
            return
        est = _interp(tt, xt, xtip)
        self._tt.extend(tt)
        if self._ttip is not None:
            self._ttip.extend(meas)
        self._terr.extend(np.linalg.norm(est - meas, axis=1))
        if self._at is not None:
            self._at.extend(est)

    def _markers(self, xt, xq, last):
        mt, meas = self._take(self._mq, xt, last, 0.0)
        if mt is None:
            return
        qi = _interp(mt, xt, xq)
        nm = len(self.marker_X)
        pos = np.full((len(mt), nm, 3), np.nan)   # estimated marker points, one shape at a time
        for r_, q in enumerate(qi):
            if np.all(np.isfinite(q)) and np.max(np.abs(q)) <= 1e6:
                r = self.model.shape(q, MARKER_STATIONS)[1]
                for i, X in enumerate(self.marker_X):
                    pos[r_, i] = [np.interp(X, self._Xs, r[:, c]) for c in range(3)]
        for i in range(nm):
            good = np.all(np.isfinite(meas[:, i]), axis=1)
            d = np.linalg.norm(pos[good, i] - meas[good, i], axis=1)
            self._msum[i] += float(np.sum(d))
            self._msq[i] += float(np.sum(d**2))
            self._mcount[i] += int(good.sum())

    def _loads(self, xt, xl, last):
        lt, F0 = self._take(self._lq, xt, last, TRUTH_TOL)
        if lt is None:
            return
        F = _interp(lt, xt, xl[:, :3])
        self._lt.extend(lt)
        self._lerr.extend(np.linalg.norm(F - F0, axis=1))

    # ------------------------------------------------------------------ output

    def finish(self) -> None:
        """Process the last, partial block (call once, after the last :meth:`add`); then
        ``truth_t``, ``truth_tip``, ``tip_error`` (and ``tip_at_truth`` with ``keep``), and
        with load estimates and ground-truth forces ``load_truth_t``, ``load_error``, are set."""
        self._flush(True)
        if self.K is not None and self.k != self.K:
            raise ValueError(f"{self.k} estimates for {self.K} samples")
        self.truth_t, self.tip_error = self._tt.array(), self._terr.array()
        self.truth_tip = np.zeros((0, 3)) if self._ttip is None else self._ttip.array()
        self.tip_at_truth = None if self._at is None else self._at.array()
        self._tq.clear()
        self._mq.clear()
        if self._bload is not None and self._bload.shape[1] >= 3 and self._load_seen and self._load_on:
            self.load_truth_t, self.load_error = self._lt.array(), self._lerr.array()
        self._lq.clear()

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

