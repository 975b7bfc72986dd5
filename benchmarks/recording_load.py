"""Benchmark: peak memory and speed of ``load_recording`` on a large recording.

    python benchmarks/recording_load.py [--rows 1000000] [--keep FILE]

Writes a synthetic 3-tendon recording (1 kHz actuator rows, a motion-capture tip on every
10th row) to a temporary file, then loads it in a fresh process and reports the load time,
rows per second (wall and CPU time: the machine may be shared) and the peak resident memory (``ru_maxrss``) of that process, before and
after the load. Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def write_recording(path: str, rows: int) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("# tendoscope recording v1\n# gravity: 0, 0, -9.81\nt,y1,y2,y3,u1,u2,u3,tip_x,tip_y,tip_z\n")
        for k in range(rows):
            t = k * 1e-3
            y = -1e-4 * (1 + (k % 97) / 97)
            u = -1.0 - (k % 89) / 89
            tip = ",0.24843,0.00002,-0.02261" if k % 10 == 0 else ""
            fh.write(f"{t:.6f},{y:.7f},{y:.7f},{y:.7f},{u:.4f},{u:.4f},{u:.4f}{tip}\n")


_CHILD = r"""
import json, resource, sys, time
from tendoscope.experiment.recording import load_recording
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0, c0 = time.perf_counter(), time.process_time()
rec = load_recording(sys.argv[1], 3, robot_length=0.25, warn=False)
dt, cpu = time.perf_counter() - t0, time.process_time() - c0
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"samples": rec.n_samples, "mocap": len(rec.mocap_t), "load_s": dt, "load_cpu_s": cpu,
                  "peak_rss_mb_before_load": before / 1024, "peak_rss_mb": after / 1024}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--keep", metavar="FILE", help="write the recording here and keep it")
    a = ap.parse_args(argv)
    path = a.keep or os.path.join(tempfile.mkdtemp(prefix="tendoscope-bench-"), "big.csv")
    t0 = time.perf_counter()
    write_recording(path, a.rows)
    size = os.path.getsize(path)
    print(f"wrote {a.rows} rows, {size / 1e6:.1f} MB in {time.perf_counter() - t0:.1f} s: {path}", file=sys.stderr)
    try:
        out = subprocess.run([sys.executable, "-c", _CHILD, path], capture_output=True, text=True, check=True)
    finally:
        if not a.keep:
            os.unlink(path)
            os.rmdir(os.path.dirname(path))
    r = json.loads(out.stdout)
    r.update(rows=a.rows, file_mb=size / 1e6, rows_per_s=a.rows / r["load_s"],
             rows_per_cpu_s=a.rows / r["load_cpu_s"], load_average=os.getloadavg()[0])
    print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
