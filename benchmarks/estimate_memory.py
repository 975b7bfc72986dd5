"""Benchmark: peak memory and time of ``tendoscope estimate`` on long recordings (not a test).

    python benchmarks/estimate_memory.py [--samples 100000 1000000] [--truth markers tip] [--keep DIR]

Builds each recording by tiling the shipped example recording (one tendon, 100 Hz actuator
rows, 90 Hz motion capture of the tip and two markers; every copy shifted by 35.01 s so
the 100 Hz clock runs on; ``--truth tip`` drops the marker columns, and the mocap rows left
without a tip), then runs ``tendoscope estimate FILE --robot
data/prototype-identified.toml --json --out EST.csv`` in a fresh process and reports its
peak resident memory (``ru_maxrss`` from ``wait4``), wall time, the observer's real-time
ratio and the mean tip error. A second child only loads the recording (the loader's own
peak). Figures are for the machine it ran on (``nproc``, load average reported beside).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from tendoscope.experiment.synthetic import data_path, example_path

PERIOD_S = 35.01
"""[s] shift of each copy of the example (its 3501 actuator rows span 0..35 s at 100 Hz)."""


def write_tiled(path: str, samples: int, truth: str = "markers") -> int:
    """Write ``samples`` actuator rows (plus the mocap rows between them; ``truth``
    ``"markers"``: the example's tip and two markers, ``"tip"``: the tip only); returns the
    rows written."""
    with open(example_path("recording"), encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if ln and not ln.startswith("#")]
    if truth == "tip":   # t, y1, u1, tip_x, tip_y, tip_z; rows with neither actuator nor tip cells go
        head = [ln for ln in head if not ln.startswith("# markers:")]
        body = [",".join(r.split(",")[:6]) for r in body]
        body = [r for r in body if r.strip(",").count(",") > 0]
    header, rows = body[0], [(float(r.split(",", 1)[0]), r.split(",", 1)[1]) for r in body[1:]]
    n_act = sum(1 for _, r in rows if not r.startswith(","))
    written = act = 0
    with open(path, "w", encoding="utf-8") as out:
        out.write("\n".join(head) + "\n" + header + "\n")
        c = 0
        while act < samples:
            off = c * PERIOD_S
            chunk = []
            for t, rest in rows:
                is_act = not rest.startswith(",")
                if is_act and act >= samples:
                    break
                act += is_act
                chunk.append(f"{t + off:.5f},{rest}\n")
            out.write("".join(chunk))
            written += len(chunk)
            c += 1
    assert act == samples and n_act > 0
    return written


_LOAD_ONLY = r"""
import resource, sys
from tendoscope.experiment.recording import load_recording
rec = load_recording(sys.argv[1], 1, robot_length=0.25, warn=False)
print(rec.n_samples)
"""


def measure(cmd: list[str], cpu: list | None = None, timeout: float | None = None) -> tuple[float, float, str]:
    """``(peak RSS [MB], wall time [s], stdout)`` of one child process (its own
    ``ru_maxrss``); its CPU time [s] (user + system) appended to ``cpu`` if given; the child
    is killed after ``timeout`` [s]."""
    import threading

    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    timer = threading.Timer(timeout, p.kill) if timeout else None
    if timer:
        timer.start()
    out = p.stdout.read()
    if timer:
        timer.cancel()
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if cpu is not None:
        cpu.append(ru.ru_utime + ru.ru_stime)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:5])} failed with exit {p.returncode}")
    return ru.ru_maxrss / 1024, wall, out.decode()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--truth", nargs="+", default=["markers"], choices=("markers", "tip"),
                    help="ground truth in the recording: tip and two markers (dense), or the tip only")
    ap.add_argument("--timeout", type=float, default=None, help="[s] give up on a child after this long")
    ap.add_argument("--keep", metavar="DIR", help="write the recordings here and keep them")
    ap.add_argument("--no-load-only", action="store_true", help="skip the loader-only child")
    a = ap.parse_args(argv)
    d = a.keep or tempfile.mkdtemp(prefix="tendoscope-estmem-")
    robot = data_path("prototype-identified.toml")
    results = []
    runs = [(n, tr) for tr in a.truth for n in a.samples]
    for n, tr in runs:
        rec = os.path.join(d, f"tiled-{tr}-{n}.csv")
        if not os.path.exists(rec):
            rows = write_tiled(rec, n, tr)
            print(f"wrote {rec}: {n} actuator rows, {rows} rows, {os.path.getsize(rec) / 1e6:.1f} MB",
                  file=sys.stderr)
        est = os.path.join(d, f"est-{tr}-{n}.csv")
        r: dict = {"samples": n, "truth": tr, "file_mb": os.path.getsize(rec) / 1e6}
        if not a.no_load_only:
            r["load_only_peak_rss_mb"], r["load_only_s"], _ = measure([sys.executable, "-c", _LOAD_ONLY, rec],
                                                                      timeout=a.timeout)
        cpu: list = []
        rss, wall, out = measure([sys.executable, "-m", "tendoscope", "estimate", rec, "--robot", robot,
                                  "--json", "--no-progress", "--out", est], cpu, timeout=a.timeout)
        s = json.loads(out)
        r.update(peak_rss_mb=rss, wall_s=wall, cpu_s=cpu[0], observer_wall_s=s["wall_time_s"],
                 real_time_ratio=s["real_time_ratio"], mean_tip_error_m=s["mean_tip_error_m"],
                 truth_samples=s["truth_samples"], estimates_mb=os.path.getsize(est) / 1e6,
                 load_average=os.getloadavg()[0], nproc=os.cpu_count())
        if not a.keep:
            os.unlink(est)
        print(json.dumps(r), flush=True)
        results.append(r)
    if not a.keep:
        for n, tr in runs:
            os.unlink(os.path.join(d, f"tiled-{tr}-{n}.csv"))
        os.rmdir(d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
