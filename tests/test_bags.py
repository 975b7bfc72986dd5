"""MCAP / HDF5 import and export: round trips CSV -> MCAP -> CSV and CSV -> HDF5 -> CSV
keep every value of the shipped example recording; the documented example files (made by
examples/bags/generate.py in a foreign layout) convert back, with the README's --map, to
exactly the samples they were made from; time pairing with --sync; errors name the field."""

import json
import os
import runpy
import warnings

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.experiment.recording import load_recording
from tendoscope.experiment.synthetic import example_path

pytest.importorskip("mcap_ros2")
pytest.importorskip("h5py")

from tendoscope.experiment import bags  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GEN = os.path.join(ROOT, "examples", "bags", "generate.py")
MCAP_MAP = ["--time", "log", "--map", "y=/daq/tendon_length:data", "--map", "T=/daq/tendon_tension:data",
            "--map", "tip=/vicon/tip:point"]
H5_MAP = ["--map", "t=/daq/time", "--map", "y=/daq/length", "--map", "T=/daq/tension",
          "--map", "mocap_t=/vicon/time", "--map", "tip=/vicon/tip"]


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_recording(path)


def assert_same_recording(a, b):
    for f in ("t", "y_a", "u_a", "mocap_t", "tip", "markers"):
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape, f
        np.testing.assert_array_equal(x, y, err_msg=f)
    assert a.marker_X == b.marker_X
    assert a.metadata == b.metadata


@pytest.mark.parametrize("ext", ["mcap", "h5"])
def test_round_trip_keeps_every_value(tmp_path, ext, capsys):
    src = example_path("recording")
    mid = tmp_path / f"rec.{ext}"
    back = tmp_path / "back.csv"
    assert main(["convert", src, "-o", str(mid)]) == 0
    assert main(["convert", str(mid), "-o", str(back)]) == 0
    assert "3501 actuator samples" in capsys.readouterr().out
    a, b = load(src), load(back)
    assert a.n_samples == 3501 and len(a.marker_X) == 2 and a.has_tip
    assert_same_recording(a, b)


def test_generated_examples_convert_back_with_the_documented_maps(tmp_path):
    gen = runpy.run_path(GEN)
    t, y, T, mt, tip = gen["main"](str(tmp_path))
    for name, mapping in (("example.mcap", MCAP_MAP), ("example.h5", H5_MAP)):
        for d in (tmp_path, os.path.dirname(GEN)):   # freshly generated, and the shipped files
            out = tmp_path / f"{name}.{len(str(d))}.csv"
            assert main(["convert", os.path.join(str(d), name), "-o", str(out), *mapping]) == 0
            r = load(out)
            np.testing.assert_array_equal(r.t, t)
            np.testing.assert_array_equal(r.y_a, y)
            np.testing.assert_array_equal(r.u_a, -T)
            np.testing.assert_array_equal(r.mocap_t, mt)
            np.testing.assert_array_equal(r.tip, tip)


def test_sync_pairs_lengths_and_forces(tmp_path):
    """Forces stamped 1 ms after the lengths: dropped at --sync 0, paired at --sync 0.002."""
    from mcap_ros2.writer import Writer

    gen = runpy.run_path(GEN)
    p = tmp_path / "offset.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        arr = w.register_msgdef("std_msgs/msg/Float64MultiArray", gen["FLOAT64_MULTI_ARRAY"])
        lay = {"dim": [], "data_offset": 0}
        for k in range(20):
            ns = 10_000_000 * k
            w.write_message("/len", arr, {"layout": lay, "data": [-1e-5 * k]}, log_time=ns)
            w.write_message("/ten", arr, {"layout": lay, "data": [0.1 * k]}, log_time=ns + 1_000_000)
        w.finish()
    m = ["--time", "log", "--map", "y=/len:data", "--map", "T=/ten:data"]
    assert main(["convert", str(p), "-o", str(tmp_path / "a.csv"), *m]) == 2
    assert main(["convert", str(p), "-o", str(tmp_path / "b.csv"), "--sync", "0.002", *m]) == 0
    r = load(tmp_path / "b.csv")
    np.testing.assert_array_equal(r.t, np.arange(20) * 0.01)
    np.testing.assert_allclose(r.u_a[:, 0], -0.1 * np.arange(20), rtol=0, atol=1e-12)


def test_estimate_reads_a_bag_directly(tmp_path, capsys):
    rec = load(example_path("recording"))
    k = rec.t <= 1.0
    j = rec.mocap_t <= 1.0
    from tendoscope.experiment.recording import Recording, save_recording

    short = Recording(rec.t[k], rec.y_a[k], rec.u_a[k], rec.mocap_t[j], rec.tip[j], rec.marker_X,
                      rec.markers[j], metadata=rec.metadata)
    csv = tmp_path / "short.csv"
    save_recording(csv, short)
    bags.convert(str(csv), str(tmp_path / "short.mcap"))
    out = []
    for f in (csv, tmp_path / "short.mcap"):
        assert main(["estimate", str(f), "--robot", example_path("identified"), "--json"]) == 0
        out.append(json.loads(capsys.readouterr().out))
    assert out[0]["final_tip_m"] == out[1]["final_tip_m"]
    assert out[0]["mean_tip_error_m"] == out[1]["mean_tip_error_m"]


@pytest.mark.parametrize("argv, field", [
    (["convert", "x.txt", "-o", "y.csv"], "file"),
    (["convert", "IN", "-o", "out.csv", "--map", "q=/a:b"], "map[0]"),
    (["convert", "IN", "-o", "out.csv", "--map", "y=/nope:data", "--map", "u=/tendons:effort"], "map y"),
    (["convert", "IN", "-o", "out.csv", "--map", "y=/tendons"], "map[0]"),
    (["convert", "IN", "-o", "out.csv", "--map", "y=/a:b", "--map", "y=/a:c"], "map[1]"),
    (["convert", "IN", "-o", "out.csv", "--map", "y=/tendons:name", "--map", "u=/tendons:effort"], "input"),
    (["convert", "IN", "-o", "IN"], "out"),
])
def test_convert_errors_are_one_line(tmp_path, monkeypatch, capsys, argv, field):
    monkeypatch.chdir(tmp_path)
    bags.write_mcap("in.mcap", load(example_path("recording")))
    argv = [a.replace("IN", "in.mcap") for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"tendoscope: error: {field}"), err
    assert not os.path.exists("out.csv")
