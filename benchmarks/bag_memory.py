"""Benchmark: peak memory of reading a large ROS 2 MCAP bag (not a test).

    python benchmarks/bag_memory.py [--messages 200000] [--velocity 100] [--keep FILE]

Writes a bag in tendoscope's layout (``/tendons`` JointState, three tendons, 1 kHz; a
``/mocap/tip`` PointStamped every 10th sample) whose JointState messages also carry an
unmapped ``velocity`` array of ``--velocity`` numbers (bytes the reader decompresses and
decodes but keeps none of), then reads it with ``read_mcap`` in a fresh process and reports
the decoded messages, the reader's buffered bytes (its compact arrays), the peak resident
memory above the imports (``ru_maxrss``) and the time. Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def write_bag(path: str, messages: int, velocity: int) -> None:
    from mcap_ros2.writer import Writer

    from tendoscope.experiment.bags import JOINT_STATE_DEF, POINT_STAMPED_DEF

    with open(path, "wb") as fh:
        w = Writer(fh)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_DEF)
        ps = w.register_msgdef("geometry_msgs/msg/PointStamped", POINT_STAMPED_DEF)
        names = ["tendon1", "tendon2", "tendon3"]
        vel = [0.0] * velocity
        for k in range(messages):
            ns = 1_000_000 * k
            st = {"sec": ns // 10**9, "nanosec": ns % 10**9}
            y = -1e-4 * (1 + (k % 97) / 97)
            u = -1.0 - (k % 89) / 89
            w.write_message("/tendons", js, {"header": {"stamp": st, "frame_id": "base"}, "name": names,
                                             "position": [y, y, y], "velocity": vel, "effort": [u, u, u]},
                            log_time=ns, publish_time=ns)
            if k % 10 == 0:
                w.write_message("/mocap/tip", ps, {"header": {"stamp": st, "frame_id": "base"},
                                                   "point": {"x": 0.248, "y": 0.0, "z": -0.0226}},
                                log_time=ns, publish_time=ns)
        w.finish()


_CHILD = r"""
import json, resource, sys, time
import mcap_ros2.decoder, zstandard, lz4.frame, numpy
from tendoscope.experiment.bags import read_mcap
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
stats = {}
try:
    rec = read_mcap(sys.argv[1], stats=stats)
except TypeError:   # a reader without the stats argument (before the streaming change)
    rec = read_mcap(sys.argv[1])
dt = time.perf_counter() - t0
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"samples": rec.n_samples, "mocap": len(rec.mocap_t), "read_s": dt, **stats,
                  "peak_rss_mb_imports": before / 1024, "peak_rss_mb": after / 1024,
                  "peak_rss_above_imports_mb": (after - before) / 1024}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--messages", type=int, default=200_000)
    ap.add_argument("--velocity", type=int, default=100, help="unmapped numbers per JointState message")
    ap.add_argument("--keep", metavar="FILE", help="write the bag here and keep it (reused if present)")
    a = ap.parse_args(argv)
    path = a.keep or os.path.join(tempfile.mkdtemp(prefix="tendoscope-bagmem-"), "big.mcap")
    if not os.path.exists(path):
        t0 = time.perf_counter()
        write_bag(path, a.messages, a.velocity)
        print(f"wrote {a.messages} messages, {os.path.getsize(path) / 1e6:.1f} MB in "
              f"{time.perf_counter() - t0:.1f} s: {path}", file=sys.stderr)
    size = os.path.getsize(path)
    try:
        out = subprocess.run([sys.executable, "-c", _CHILD, path], capture_output=True, text=True, check=True)
    finally:
        if not a.keep:
            os.unlink(path)
            os.rmdir(os.path.dirname(path))
    r = json.loads(out.stdout)
    r.update(bag_mb=size / 1e6, load_average=os.getloadavg()[0])
    print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
