"""Soak of ``tendoscope live`` / ``replay`` on their sockets (not a test; the short versions
in ``tests/test_soak_live.py`` use these functions).

    python benchmarks/soak_live.py [--duration 20] [--kinds zmq_flood,udp_flood,stalled_replay]
                                   [--src PATH] [--json FILE]

- ``zmq_flood``: a ZeroMQ PUB in this process sends valid sample messages (with ``seq`` and
  ``sent``) as fast as it can for ``--duration`` s to ``tendoscope live --input zmq+tcp://``;
- ``udp_flood``: the same over UDP to ``live --input udp://``;
- ``stalled_replay``: ``tendoscope replay --speed 0 --to zmq+tcp://`` of a long synthetic
  recording, with a SUB that subscribes and never reads.

Each reports the child's RSS [MB] over time (``/proc/PID/status`` VmRSS, every 0.5 s from its
ready line / first subscription), messages sent, and the child's summary (samples, skipped,
``lost`` seq gaps, ``os_dropped`` kernel drops, latency). ``--src`` runs another checkout's
``src`` (e.g. ``/work/main/src`` for the before figures).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "src")
ROBOT = "prototype"


def rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def free_port(kind=socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(src):
    return dict(os.environ, PYTHONPATH=os.path.abspath(src or SRC))


def _sampler(pid, every, out, stop):
    t0 = time.perf_counter()
    while not stop.is_set():
        r = rss_mb(pid)
        if r is None:
            break
        out.append((round(time.perf_counter() - t0, 2), round(r, 1)))
        stop.wait(every)


def _wait_line(proc, needle: str, timeout: float) -> bool:
    """Read the child's stderr until a line containing ``needle`` (or the old code's lack of
    a ready line: ``timeout``); the rest of stderr is drained on a thread."""
    end = time.monotonic() + timeout
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    buf = b""
    while time.monotonic() < end:
        if sel.select(0.2):
            chunk = os.read(proc.stderr.fileno(), 65536)
            if not chunk:
                return False
            buf += chunk
            if needle.encode() in buf:
                return True
    return False


def live_flood(kind: str, duration: float, src=None, payload_rate: float | None = None,
               interrupt_after: float | None = None) -> dict:
    """Flood ``live`` over ``kind`` ("zmq" or "udp") for ``duration`` s; see the module
    docstring. ``interrupt_after``: Ctrl-C (SIGINT) that many seconds after the flood
    instead of letting ``live`` drain its queue and stop on ``--idle-timeout``."""
    port = free_port(socket.SOCK_STREAM if kind == "zmq" else socket.SOCK_DGRAM)
    url = f"{'zmq+tcp' if kind == 'zmq' else 'udp'}://127.0.0.1:{port}"
    pub = None
    if kind == "zmq":
        import zmq

        pub = zmq.Context.instance().socket(zmq.PUB)
        # ZeroMQ's default high-water mark (1000): a receiver that does not bound its own
        # queue pulls everything into its memory; one that does (RCVHWM) pushes back, and
        # this publisher drops (the receiver sees seq gaps)
        pub.bind(f"tcp://127.0.0.1:{port}")
        send = pub.send
    else:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

        def send(b):
            try:
                sock.sendto(b, ("127.0.0.1", port))
            except OSError:
                pass
    proc = subprocess.Popen([sys.executable, "-m", "tendoscope", "live", "--robot", ROBOT, "--input", url,
                             "--output", "-", "--idle-timeout", "3" if interrupt_after is None else "600", "--json"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_env(src))
    ready = _wait_line(proc, "ready", 120.0 if src is None or os.path.samefile(src, SRC) else 0.0)
    if not ready:   # code without a ready line (before issue 20): give it time to start
        time.sleep(30.0)
    rss, stop = [], threading.Event()
    th = threading.Thread(target=_sampler, args=(proc.pid, 0.5, rss, stop), daemon=True)
    th.start()
    sent = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < duration:
        for _ in range(200):
            t = sent * 1e-3
            send(f'{{"t": {t:.3f}, "y": [-0.0001], "u": [-1.0], "seq": {sent}, "sent": {time.time():.6f}}}'.encode())
            sent += 1
        if payload_rate:
            time.sleep(200 / payload_rate)
    flood_s = time.perf_counter() - t0
    send(b'{"end": true}')
    if interrupt_after is not None:
        time.sleep(interrupt_after)
        import signal

        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=180)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    stop.set()
    if pub is not None:
        pub.close(0)
    text = err.decode(errors="replace").strip().splitlines()
    summary = None
    for line in reversed(text):
        if line.startswith("{"):
            summary = json.loads(line)
            break
    return {"kind": f"{kind}_flood", "ready_line": ready, "sent": sent, "flood_s": round(flood_s, 2),
            "rc": proc.returncode, "rss_mb": rss, "rss_growth_mb": _growth(rss), "summary": summary}


def _growth(rss) -> float | None:
    if len(rss) < 2:
        return None
    return round(max(r for _, r in rss) - rss[0][1], 1)


def long_recording(path: str, rows: int) -> None:
    with open(path, "w") as fh:
        fh.write("t,y1,u1\n")
        for k in range(rows):
            fh.write(f"{k * 1e-3:.3f},-0.0001,-1.0\n")


def stalled_replay(duration: float, src=None, rows: int = 1_000_000) -> dict:
    """``replay --speed 0`` to a SUB that never reads; RSS of the replay process for up to
    ``duration`` s from the moment it has loaded the recording and bound its port."""
    import zmq

    port = free_port(socket.SOCK_STREAM)
    with tempfile.TemporaryDirectory() as d:
        rec = os.path.join(d, "long.csv")
        long_recording(rec, rows)
        proc = subprocess.Popen([sys.executable, "-m", "tendoscope", "replay", rec, "--speed", "0", "--to",
                                 f"zmq+tcp://127.0.0.1:{port}", "--wait", "120", "--no-progress"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_env(src))
        sub = zmq.Context.instance().socket(zmq.SUB)
        sub.setsockopt(zmq.RCVHWM, 10)
        sub.setsockopt(zmq.RCVBUF, 4096)
        sub.setsockopt_string(zmq.SUBSCRIBE, "")
        sub.connect(f"tcp://127.0.0.1:{port}")       # ... and never reads
        # the baseline: once replay has read the recording and bound its port (it sends only then)
        t_wait = time.perf_counter()
        while proc.poll() is None and time.perf_counter() - t_wait < 300:
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.05)
        rss, stop = [], threading.Event()
        th = threading.Thread(target=_sampler, args=(proc.pid, 0.5, rss, stop), daemon=True)
        th.start()
        t0 = time.perf_counter()
        while proc.poll() is None and time.perf_counter() - t0 < duration:
            time.sleep(0.1)
        finished = proc.poll() is not None
        stop.set()
        if not finished:
            proc.kill()
        _, err = proc.communicate()
        sub.close(0)
    return {"kind": "stalled_replay", "rows": rows, "finished": finished, "rc": proc.returncode,
            "load_s": round(t0 - t_wait, 2), "elapsed_s": round(time.perf_counter() - t0, 2), "rss_mb": rss, "rss_growth_mb": _growth(rss),
            "stderr_tail": err.decode(errors="replace").strip().splitlines()[-1:]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--kinds", default="zmq_flood,udp_flood,stalled_replay")
    ap.add_argument("--src", default=None, help="the src directory to run (default this checkout's)")
    ap.add_argument("--rows", type=int, default=500_000, help="rows of the stalled_replay recording")
    ap.add_argument("--json", default=None, help="also write the results to this file")
    a = ap.parse_args(argv)
    out = []
    for k in a.kinds.split(","):
        if k == "stalled_replay":
            r = stalled_replay(a.duration, a.src, rows=a.rows)
        else:   # Ctrl-C 2 s after the flood: a receiver that queued everything would drain for minutes
            r = live_flood(k.split("_")[0], a.duration, a.src, interrupt_after=2.0)
        print(json.dumps({**r, "rss_mb": r["rss_mb"][::4] + r["rss_mb"][-1:]}), flush=True)
        out.append(r)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
