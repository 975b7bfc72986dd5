"""Make the small example bag and HDF5 file of the README from the shipped recording.

    python examples/bags/generate.py [OUT_DIR]      (default: this directory)

Writes, from the first DURATION seconds of tendoscope's example recording
(``tendoscope/data/example_recording.csv``), files laid out as a lab's DAQ might write
them (not tendoscope's own layout, so that they show ``--map``):

``example.mcap`` (ROS 2, CDR; message definitions inline in tendoscope.experiment.bags)
    ``/daq/tendon_length``   std_msgs/Float64MultiArray, data = [y1] [m], log time = t
    ``/daq/tendon_tension``  std_msgs/Float64MultiArray, data = [T1] [N] (T = -u >= 0), log time = t
    ``/vicon/tip``           geometry_msgs/PointStamped, point = tip [m], header stamp = log time = t

``example.h5``
    ``/daq/time`` (K,) [s], ``/daq/length`` (K, 1) [m], ``/daq/tension`` (K, 1) [N],
    ``/vicon/time`` (M,) [s], ``/vicon/tip`` (M, 3) [m]

Convert them back to a recording CSV with::

    tendoscope convert examples/bags/example.mcap --time log \\
        --map y=/daq/tendon_length:data --map T=/daq/tendon_tension:data \\
        --map tip=/vicon/tip:point -o example.csv
    tendoscope convert examples/bags/example.h5 --map t=/daq/time --map y=/daq/length \\
        --map T=/daq/tension --map mocap_t=/vicon/time --map tip=/vicon/tip -o example.csv
"""

import os
import sys
import warnings

import h5py
import numpy as np
from mcap_ros2.writer import Writer

from tendoscope.experiment.bags import FLOAT64_MULTI_ARRAY_DEF, POINT_STAMPED_DEF
from tendoscope.experiment.recording import load_recording
from tendoscope.experiment.synthetic import example_path

DURATION = 5.0
"""[s] length of the example excerpt."""

# the ROS 2 message definitions, inline (the text of the bag's schema records)
FLOAT64_MULTI_ARRAY = FLOAT64_MULTI_ARRAY_DEF
POINT_STAMPED = POINT_STAMPED_DEF


def excerpt():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = load_recording(example_path("recording"))
    k = rec.t <= rec.t[0] + DURATION + 1e-9
    j = (rec.mocap_t <= rec.t[0] + DURATION + 1e-9) & np.isfinite(rec.tip[:, 0])
    return rec.t[k], rec.y_a[k], -rec.u_a[k], rec.mocap_t[j], rec.tip[j]


def ns(t):
    return int(round(float(t) * 1e9))


def write_mcap(path, t, y, T, mt, tip):
    with open(path, "wb") as fh:
        w = Writer(fh)
        arr = w.register_msgdef("std_msgs/msg/Float64MultiArray", FLOAT64_MULTI_ARRAY)
        pt = w.register_msgdef("geometry_msgs/msg/PointStamped", POINT_STAMPED)
        layout = {"dim": [], "data_offset": 0}
        events = sorted([(ns(x), 0, k) for k, x in enumerate(t)] + [(ns(x), 1, k) for k, x in enumerate(mt)])
        for stamp, kind, k in events:
            if kind == 0:
                w.write_message("/daq/tendon_length", arr, {"layout": layout, "data": [float(v) for v in y[k]]},
                                log_time=stamp, publish_time=stamp)
                w.write_message("/daq/tendon_tension", arr, {"layout": layout, "data": [float(v) for v in T[k]]},
                                log_time=stamp, publish_time=stamp)
            else:
                sec, nsec = divmod(stamp, 1_000_000_000)
                w.write_message("/vicon/tip", pt, {
                    "header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": "base"},
                    "point": {"x": float(tip[k, 0]), "y": float(tip[k, 1]), "z": float(tip[k, 2])}},
                    log_time=stamp, publish_time=stamp)
        w.finish()


def write_h5(path, t, y, T, mt, tip):
    with h5py.File(path, "w") as fh:
        fh["/daq/time"] = t
        fh["/daq/length"] = y
        fh["/daq/tension"] = T
        fh["/vicon/time"] = mt
        fh["/vicon/tip"] = tip
        fh.attrs["gravity"] = "0, 0, -9.81"


def main(out_dir):
    data = excerpt()
    write_mcap(os.path.join(out_dir, "example.mcap"), *data)
    write_h5(os.path.join(out_dir, "example.h5"), *data)
    return data


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__)))
