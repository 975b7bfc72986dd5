"""The 3D scene in the browser (viser): rod centre line and tube, tendon paths, measured tip.

Scene nodes (spatial frame, metres; +z up, the rod's rest axis along +x):

``/rod/centre_line``   line segments through the drawing model's nodes
``/rod/tube``          a tube of the rod's radius ``r(X)`` around it (semi-transparent)
``/rod/tendon<k>``     the path of tendon ``k`` (1-based)
``/mocap/tip``         the motion-capture tip, when the run has one (a small sphere)
``/mocap/markers``     the motion-capture markers along the rod, when the run has them
``/estimate/tip``      the estimated tip (a small sphere)

GUI: the time [s] and status; for a finished run (:class:`RunView`) a time slider and a
play checkbox (real-time playback). :class:`LiveView` redraws at most
:data:`LIVE_REDRAW_HZ` times a second so the viewer never slows the estimator.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from tendoscope.errors import InputError
from tendoscope.view.geometry import RodGeometry, segments

LIVE_REDRAW_HZ = 30.0
"""Largest redraw rate of the live view [Hz]."""

TRUTH_WINDOW = 0.05
"""[s] a measured tip or marker is shown with an estimate this close in time."""

ROD_COLOR = (90, 160, 230)
LINE_COLOR = (20, 40, 120)
TENDON_COLORS = ((220, 60, 40), (40, 170, 70), (230, 160, 20), (150, 60, 200), (20, 170, 190))
MOCAP_COLOR = (250, 40, 160)
TIP_COLOR = (20, 40, 120)


def _viser():
    try:
        import viser
    except ImportError:
        raise InputError("view", "viser not installed", "pip install 'tendoscope[viewer]' for the 3D view") from None
    return viser


class RodScene:
    """A viser server showing ``model`` (a :class:`~tendoscope.model.gvs.GVSModel`) at a
    configuration; :meth:`show` redraws it. ``port``: 0 picks a free port; the URL is
    :attr:`url` (loopback by default). The server has no authentication: anyone who can
    reach ``host:port`` sees the scene, so serve another address only on a trusted network
    (an SSH tunnel to loopback is the safer way to watch from another machine)."""

    def __init__(self, model, port: int = 8080, host: str = "127.0.0.1", title: str = "tendoscope"):
        viser = _viser()
        if port == 0:
            import socket

            s = socket.socket()
            s.bind((host, 0))
            port = s.getsockname()[1]
            s.close()
        import contextlib
        import sys

        with contextlib.redirect_stdout(sys.stderr):   # stdout may carry the estimates
            self.server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
        self.host = host
        self.geom = RodGeometry(model)
        self.model = model
        self.lock = threading.Lock()
        sc = self.server.scene
        sc.set_up_direction("+z")
        L = model.L
        self.server.initial_camera.position = (0.55 * L, -0.95 * L, 0.3 * L)
        self.server.initial_camera.look_at = (0.5 * L, 0.0, -0.05 * L)
        sc.add_grid("/grid", width=2 * L, height=2 * L, cell_size=L / 10, position=(0.5 * L, 0, -0.5 * L))
        sc.add_frame("/base", axes_length=0.2 * L, axes_radius=0.01 * L)
        q0 = np.zeros(model.n)
        poses = self.geom.poses(q0)
        self.line = sc.add_line_segments("/rod/centre_line", segments(poses[1]), LINE_COLOR,
                                         thickness=0.004 * L)
        self.tube = sc.add_mesh_simple("/rod/tube", self.geom.tube(q0, poses), self.geom.faces,
                                       color=ROD_COLOR, opacity=0.55, side="double")
        self.tendons = [sc.add_line_segments(f"/rod/tendon{k + 1}", segments(p),
                                             TENDON_COLORS[k % len(TENDON_COLORS)], thickness=0.003 * L)
                        for k, p in enumerate(self.geom.tendon_paths(q0, poses))]
        self.tip = sc.add_icosphere("/estimate/tip", radius=0.015 * L, color=TIP_COLOR,
                                    position=tuple(poses[1][-1]))
        self.mocap = None
        self.markers = None
        gui = self.server.gui
        gui.add_markdown(f"**{title}**: {model.robot.name}, basis `{model.basis.spec}` ({model.n} DoF)")
        self.time_text = gui.add_text("time [s]", initial_value="-", disabled=True)
        self.status_text = gui.add_text("status", initial_value="-", disabled=True)
        self.q = q0

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.server.get_port()}"

    def show(self, q, t=None, status=None) -> None:
        """Draw the rod at ``q`` (and label it with time ``t`` [s] and ``status``)."""
        q = np.asarray(q, dtype=float)
        with self.lock:
            poses = self.geom.poses(q)
            self.line.points = segments(poses[1]).astype(np.float32)
            self.tube.vertices = self.geom.tube(q, poses).astype(np.float32)
            for h, p in zip(self.tendons, self.geom.tendon_paths(q, poses), strict=True):
                h.points = segments(p).astype(np.float32)
            self.tip.position = tuple(poses[1][-1])
            self.q = q
            if t is not None:
                self.time_text.value = f"{t:.3f}"
            if status is not None:
                self.status_text.value = str(status)

    def show_mocap(self, tip) -> None:
        """Draw the measured tip [m] (hidden when ``None`` or not finite)."""
        with self.lock:
            ok = tip is not None and bool(np.all(np.isfinite(tip)))
            if self.mocap is None:
                if not ok:
                    return
                self.mocap = self.server.scene.add_icosphere("/mocap/tip", radius=0.012 * self.model.L,
                                                             color=MOCAP_COLOR, position=tuple(tip))
            self.mocap.visible = ok
            if ok:
                self.mocap.position = tuple(float(v) for v in tip)

    def show_markers(self, points) -> None:
        """Draw measured marker positions ``(k, 3)`` [m] (rows with NaN are not drawn)."""
        with self.lock:
            p = np.asarray(points, dtype=float).reshape(-1, 3)
            p = p[np.all(np.isfinite(p), axis=1)]
            if self.markers is None:
                if not len(p):
                    return
                self.markers = self.server.scene.add_point_cloud(
                    "/mocap/markers", p.astype(np.float32), MOCAP_COLOR, point_size=0.02 * self.model.L,
                    point_shape="circle")
            self.markers.visible = bool(len(p))
            if len(p):
                self.markers.points = p.astype(np.float32)
                self.markers.colors = np.tile(np.array(MOCAP_COLOR, dtype=np.uint8), (len(p), 1))

    def node_names(self) -> list[str]:
        """Names of the drawn scene nodes (for checks)."""
        names = ["/rod/centre_line", "/rod/tube", "/estimate/tip"] + [f"/rod/tendon{k + 1}"
                                                                       for k in range(len(self.tendons))]
        return names + (["/mocap/tip"] if self.mocap is not None else []) + \
            (["/mocap/markers"] if self.markers is not None else [])

    def close(self) -> None:
        import contextlib
        import sys

        with contextlib.redirect_stdout(sys.stderr):
            self.server.stop()


class LiveView(RodScene):
    """The view of ``tendoscope live --view``: :meth:`attach` to a
    :class:`~tendoscope.live.engine.LiveEstimator`. The estimator's callback only stores
    the latest estimate (and measured tip) in a slot, which takes microseconds; a redraw
    thread draws the slot at most :data:`LIVE_REDRAW_HZ` times a second and *drops* the
    frames it had no time for (``frames_drawn``, ``frames_dropped``), so a slow browser or
    a slow redraw never delays an estimate."""

    def __init__(self, model, port: int = 8080, host: str = "127.0.0.1"):
        super().__init__(model, port, host, title="tendoscope live")
        self._slot = None          # (q, t, status) of the latest estimate not drawn yet
        self._tip_slot = None      # (tip,) of the latest measured tip not drawn yet
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self.frames_drawn = 0
        self.frames_dropped = 0
        self._busy = False
        self._drawer = threading.Thread(target=self._draw_loop, name="tendoscope-live-view", daemon=True)
        self._drawer.start()

    def attach(self, live) -> None:
        def on_estimate(rec, est, sample):
            with self._cond:
                if self._slot is not None:
                    self.frames_dropped += 1
                self._slot = (np.array(est.q, dtype=float), rec["t"], rec["status"])
                if sample.tip is not None:
                    self._tip_slot = (np.array(sample.tip, dtype=float),)
                self._cond.notify()

        def on_mocap(t, tip):
            with self._cond:
                self._tip_slot = (None if tip is None else np.array(tip, dtype=float),)
                self._cond.notify()

        live.on_estimate = on_estimate
        live.on_mocap = on_mocap

    def _draw_loop(self):
        period = 1.0 / LIVE_REDRAW_HZ
        while not self._stop.is_set():
            with self._cond:
                while self._slot is None and self._tip_slot is None and not self._stop.is_set():
                    self._cond.wait(0.2)
                frame, tip = self._slot, self._tip_slot
                self._slot = self._tip_slot = None
                self._busy = frame is not None or tip is not None
            start = time.perf_counter()
            try:
                if frame is not None:
                    self.show(*frame)
                    self.frames_drawn += 1
                if tip is not None:
                    self.show_mocap(tip[0])
            except Exception:   # noqa: BLE001 -- a failed redraw (browser gone) never stops the run
                pass
            finally:
                self._busy = False
            rest = period - (time.perf_counter() - start)
            if rest > 0:
                self._stop.wait(rest)

    def flush(self, timeout: float = 2.0) -> bool:
        """Wait until the latest estimate has been drawn (for checks); ``False`` on timeout."""
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            with self._cond:
                if self._slot is None and self._tip_slot is None and not self._busy:
                    return True
            time.sleep(0.005)
        return False

    def close(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify()
        self._drawer.join(timeout=2.0)
        super().close()


class RunView(RodScene):
    """A finished run: estimates ``t`` (K,) [s], ``q`` (K, n), ``status`` (K,), optional
    measured tip ``truth_t`` (M,), ``truth_tip`` (M, 3) [m] and markers ``marker_t`` (M',),
    ``markers`` (M', n_markers, 3) [m]; a time slider picks the sample shown (the measured
    tip and markers shown are the nearest in time, within :data:`TRUTH_WINDOW`), and the
    play checkbox plays the run in real time."""

    def __init__(self, model, t, q, status=None, truth_t=None, truth_tip=None, port: int = 8080,
                 host: str = "127.0.0.1", title: str = "tendoscope view", marker_t=None, markers=None):
        super().__init__(model, port, host, title=title)
        self.t = np.asarray(t, dtype=float)
        self.qs = np.asarray(q, dtype=float).reshape(len(self.t), model.n)
        self.status = ["ok"] * len(self.t) if status is None else list(status)
        self.truth_t = np.zeros(0) if truth_t is None else np.asarray(truth_t, dtype=float)
        self.truth_tip = np.zeros((0, 3)) if truth_tip is None else np.asarray(truth_tip, dtype=float)
        self.marker_t = np.zeros(0) if marker_t is None or markers is None else np.asarray(marker_t, dtype=float)
        self.marker_pos = None if markers is None else np.asarray(markers, dtype=float).reshape(len(self.marker_t), -1, 3)
        gui = self.server.gui
        K = len(self.t)
        self.slider = gui.add_slider("sample", min=0, max=max(K - 1, 1), step=1, initial_value=0)
        self.play = gui.add_checkbox("play", initial_value=False)
        self.slider.on_update(lambda _: self._draw(int(self.slider.value)))
        self._stop = threading.Event()
        self._player = threading.Thread(target=self._play_loop, daemon=True)
        self._player.start()
        self.select(0)

    def select(self, k: int) -> None:
        """Show sample ``k`` (and move the slider there)."""
        k = int(np.clip(k, 0, len(self.t) - 1))
        self._draw(k)
        if int(self.slider.value) != k:
            self.slider.value = k

    def _draw(self, k: int) -> None:
        k = int(np.clip(k, 0, len(self.t) - 1))
        self.index = k
        self.show(self.qs[k], self.t[k], self.status[k])
        if len(self.truth_t):
            j = int(np.argmin(np.abs(self.truth_t - self.t[k])))
            self.show_mocap(self.truth_tip[j] if abs(self.truth_t[j] - self.t[k]) <= TRUTH_WINDOW else None)
        if len(self.marker_t) and self.marker_pos.shape[1]:
            j = int(np.argmin(np.abs(self.marker_t - self.t[k])))
            near = abs(self.marker_t[j] - self.t[k]) <= TRUTH_WINDOW
            self.show_markers(self.marker_pos[j] if near else np.zeros((0, 3)))

    def _play_loop(self):
        while not self._stop.wait(1.0 / LIVE_REDRAW_HZ):
            if not self.play.value or len(self.t) < 2:
                continue
            k = self.index
            target = self.t[k] + 1.0 / LIVE_REDRAW_HZ
            k2 = int(np.searchsorted(self.t, target))
            if k2 >= len(self.t):
                k2 = 0
            self.select(k2)

    def close(self) -> None:
        self._stop.set()
        super().close()


# --------------------------------------------------------------------------- the view in its own process

_SEQ, _T, _TIP_SEQ, _TIP_OK, _TIP = 0, 1, 2, 3, 4   # slots of the shared buffer; q from _Q on
_Q = 7
_STATUS_BYTES = 64
_DRAWN, _DRAWN_SEQ, _STOP = 0, 1, 2                 # counters written by the view / the estimator


class LiveViewProcess:
    """The view of ``tendoscope live --view`` in a separate process, so the redraw, the
    scene encoding and the browser's websocket never take the estimator's interpreter lock
    (on the same thread or another). The estimator's callback writes the latest estimate
    (``q``, time, status) and measured tip into shared memory, a few microseconds under a
    sequence counter; the view process reads it at most :data:`LIVE_REDRAW_HZ` times a
    second and draws it with :class:`RodScene`, dropping the frames it had no time for
    (``frames_drawn``, ``frames_dropped``). Same interface as :class:`LiveView`
    (:meth:`attach`, :attr:`url`, :meth:`flush`, :meth:`close`); ``timeout`` [s]: longest
    wait for the view process to start (its imports and the server)."""

    def __init__(self, model, port: int = 8080, host: str = "127.0.0.1", timeout: float = 120.0):
        import multiprocessing as mp
        import pickle

        _viser()   # a missing extra is an InputError here, not in the child
        ctx = mp.get_context("spawn")   # no fork of a process with threads and sockets
        self.n = model.n
        self._raw = ctx.RawArray("d", _Q + self.n)
        self._status = ctx.RawArray("c", _STATUS_BYTES)
        self._counters = ctx.RawArray("q", 3)
        self._drawn_tip = ctx.RawArray("d", 3)
        self._slots = np.frombuffer(self._raw, dtype=float)
        self._count = np.frombuffer(self._counters, dtype=np.int64)
        self.frames_sent = 0
        recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_live_view_main, name="tendoscope-live-view", daemon=True,
                                 args=(pickle.dumps(model), port, host, self._raw, self._status,
                                       self._counters, self._drawn_tip, send))
        self._proc.start()
        send.close()
        msg = recv.recv() if recv.poll(timeout) else ("error", "view", "no answer", "a view process that starts")
        recv.close()
        if msg[0] != "ok":
            self._proc.join(5.0)
            if self._proc.is_alive():
                self._proc.terminate()
            raise InputError(*msg[1:4])
        self._url = msg[1]

    @property
    def url(self) -> str:
        return self._url

    @property
    def frames_drawn(self) -> int:
        return int(self._count[_DRAWN])

    @property
    def frames_dropped(self) -> int:
        return max(self.frames_sent - self.frames_drawn, 0)

    @property
    def drawn_tip(self) -> np.ndarray:
        """The estimated tip [m] of the last frame the view process drew (for checks)."""
        return np.array(self._drawn_tip[:])

    def _write(self, t, q, status) -> None:
        b = self._slots
        seq = b[_SEQ] + 1.0        # odd while writing
        b[_SEQ] = seq
        b[_T] = t
        b[_Q:] = q
        s = str(status).encode("utf-8", "replace")[:_STATUS_BYTES - 1]
        self._status.value = s
        b[_SEQ] = seq + 1.0
        self.frames_sent += 1

    def _write_tip(self, tip) -> None:
        b = self._slots
        seq = b[_TIP_SEQ] + 1.0
        b[_TIP_SEQ] = seq
        ok = tip is not None and bool(np.all(np.isfinite(tip)))
        b[_TIP_OK] = 1.0 if ok else 0.0
        if ok:
            b[_TIP:_TIP + 3] = tip
        b[_TIP_SEQ] = seq + 1.0

    def attach(self, live) -> None:
        """Draw the estimates (and measured tips) of ``live``, a
        :class:`~tendoscope.live.engine.LiveEstimator`."""
        def on_estimate(rec, est, sample):
            self._write(rec["t"], est.q, rec["status"])
            if sample.tip is not None:
                self._write_tip(sample.tip)

        def on_mocap(t, tip):
            self._write_tip(tip)

        live.on_estimate = on_estimate
        live.on_mocap = on_mocap

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait until the latest estimate has been drawn (for checks); ``False`` on timeout."""
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            if self._count[_DRAWN_SEQ] >= int(self._slots[_SEQ]) and self._proc.is_alive():
                return True
            time.sleep(0.01)
        return False

    def close(self) -> None:
        self._count[_STOP] = 1
        self._proc.join(5.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(2.0)


def _live_view_main(model_bytes, port, host, raw, status, counters, drawn_tip, conn):
    """The view process of :class:`LiveViewProcess`."""
    import os
    import pickle
    import signal
    import sys

    sys.stdout = sys.stderr                         # the parent's stdout may carry estimates
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the parent's; it closes us
    parent = os.getppid()
    try:
        model = pickle.loads(model_bytes)
        scene = RodScene(model, port, host, title="tendoscope live")
    except InputError as e:
        conn.send(("error", e.field, e.value, e.expected))
        return
    except Exception as e:   # noqa: BLE001 -- e.g. the port is taken
        conn.send(("error", "view", f"{type(e).__name__}: {e}", f"a free port on {host} for the view"))
        return
    conn.send(("ok", scene.url))
    conn.close()
    b = np.frombuffer(raw, dtype=float)
    count = np.frombuffer(counters, dtype=np.int64)
    period = 1.0 / LIVE_REDRAW_HZ
    drawn_seq = tip_seq = 0
    try:
        while not count[_STOP] and os.getppid() == parent:
            start = time.perf_counter()
            seq = int(b[_SEQ])
            if seq != drawn_seq and seq % 2 == 0:
                t, q, st = float(b[_T]), b[_Q:].copy(), status.value.decode("utf-8", "replace")
                if int(b[_SEQ]) == seq:     # not overwritten while copied
                    try:
                        scene.show(q, t, st)
                    except Exception:   # noqa: BLE001 -- a failed redraw (browser gone) never stops the view
                        pass
                    drawn_seq = seq
                    drawn_tip[:] = [float(v) for v in scene.tip.position]
                    count[_DRAWN] += 1
                    count[_DRAWN_SEQ] = seq
            ts = int(b[_TIP_SEQ])
            if ts != tip_seq and ts % 2 == 0:
                ok, tip = b[_TIP_OK] > 0, b[_TIP:_TIP + 3].copy()
                if int(b[_TIP_SEQ]) == ts:
                    try:
                        scene.show_mocap(tip if ok else None)
                    except Exception:   # noqa: BLE001
                        pass
                    tip_seq = ts
            rest = period - (time.perf_counter() - start)
            time.sleep(rest if rest > 0 else 0.0)
    finally:
        scene.close()
