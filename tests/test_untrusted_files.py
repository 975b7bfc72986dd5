"""Issue 20: files from elsewhere are untrusted. MCAP bags that decompress to too much,
HDF5 datasets of the wrong kind, of absurd declared size, or stored in other files are
refused with one-line errors before anything is allocated or read; bag times keep every
nanosecond; converted CSVs round-trip every float64; outputs never replace inputs."""

import os
import subprocess
import sys

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.errors import InputError
from tendoscope.experiment.recording import Recording, load_recording, save_recording

h5py = pytest.importorskip("h5py")
pytest.importorskip("mcap_ros2")

from tendoscope.experiment import bags  # noqa: E402


def one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tendoscope: error:"), err
    return err[0]


def small_recording(t0=0.0, K=20):
    t = t0 + 0.01 * np.arange(K)
    y = -1e-4 * (1 + np.arange(K) / K)[:, None]
    return Recording(t, y, -np.ones((K, 1)), np.zeros(0), np.zeros((0, 3)))


# ------------------------------------------------------------------ MCAP


def _bomb(path, n_bytes, compression):
    """A valid MCAP file with one chunk that decompresses to ``n_bytes`` (zeros); the chunk
    header claims 16 bytes."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk, DataEnd, Footer, Header

    if compression == "zstd":
        import zstandard

        data = zstandard.ZstdCompressor().compress(b"\0" * n_bytes)
    else:
        import lz4.frame

        data = lz4.frame.compress(b"\0" * n_bytes)
    b = RecordBuilder()
    Header(profile="ros2", library="bomb").write(b)
    Chunk(message_start_time=0, message_end_time=0, uncompressed_size=16, uncompressed_crc=0,
          compression=compression, data=data).write(b)
    DataEnd(0).write(b)
    Footer(0, 0, 0).write(b)
    magic = b"\x89MCAP0\r\n"
    with open(path, "wb") as fh:
        fh.write(magic + bytes(b.end()) + magic)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_mcap_compression_bomb_refused_before_allocating(tmp_path, capsys, compression):
    """A small file whose chunk decompresses to 160 MiB (over the 64 MiB chunk limit; the chunk
    header lies that it is 16 bytes) is refused, and reading it stays far below 160 MiB."""
    p = tmp_path / "bomb.mcap"
    _bomb(p, 160 * 2**20, compression)
    assert os.path.getsize(p) < 1_000_000
    code = ("import resource, sys; from tendoscope.cli import main; import tendoscope.experiment.bags, mcap.reader, "
            "mcap_ros2.decoder, zstandard, lz4.frame; r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss; "
            "rc = main(['convert', sys.argv[1], '-o', sys.argv[2]]); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - r0); sys.exit(rc)")
    r = subprocess.run([sys.executable, "-c", code, str(p), str(tmp_path / "o.csv")], capture_output=True,
                       text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "decompress to at most" in err[0], err
    assert int(r.stdout.strip()) < 60_000   # kB above the imports: the 160 MiB were never allocated


def test_mcap_total_size_limit(tmp_path, monkeypatch):
    p = tmp_path / "r.mcap"
    bags.write_mcap(p, small_recording())
    monkeypatch.setattr("tendoscope.limits.MAX_BAG_BYTES", 100)
    with pytest.raises(InputError, match="decompresses to at most 100 bytes"):
        bags.read_mcap(p)


def test_bag_epoch_stamps_keep_every_nanosecond(tmp_path):
    """1780000000010000000 ns is not 1780000000.009999990 s: times are relative to the first
    stamp (origin in the metadata) and the stamps come back exactly."""
    ns0 = 1_780_000_000_010_000_000
    K = 20
    rec = small_recording()
    rec.metadata["time_origin_ns"] = str(ns0)
    a = tmp_path / "a.mcap"
    bags.write_mcap(a, rec)
    csv = tmp_path / "a.csv"
    assert main(["convert", str(a), "-o", str(csv)]) == 0
    back = load_recording(csv)
    assert back.metadata["time_origin_ns"] == str(ns0)
    assert back.t[0] == 0.0 and back.t[1] == 0.01
    b = tmp_path / "b.mcap"
    assert main(["convert", str(csv), "-o", str(b)]) == 0

    from mcap.reader import make_reader

    with open(b, "rb") as fh:
        stamps = [m.log_time for _, _, m in make_reader(fh).iter_messages()]
    assert stamps == [ns0 + 10_000_000 * k for k in range(K)]


def test_converted_csv_round_trips_every_float(tmp_path):
    rng = np.random.default_rng(1)
    K = 50
    t = np.cumsum(rng.uniform(0.009, 0.011, K))
    rec = Recording(t, -rng.uniform(0, 1e-3, (K, 2)), -rng.uniform(0, 5, (K, 2)), t[::3] + 1e-4,
                    rng.uniform(-0.1, 0.1, (len(t[::3]), 3)))
    h5 = tmp_path / "r.h5"
    bags.write_hdf5(h5, rec)
    out = tmp_path / "r.csv"
    assert main(["convert", str(h5), "-o", str(out)]) == 0
    back = load_recording(out)
    for f in ("t", "y_a", "u_a", "mocap_t", "tip"):
        np.testing.assert_array_equal(getattr(back, f), getattr(rec, f), err_msg=f)


# ------------------------------------------------------------------ HDF5


def _h5(path, **datasets):
    with h5py.File(path, "w") as fh:
        for k, v in datasets.items():
            fh[k] = v


@pytest.mark.parametrize("what", ["string", "compound", "group"])
def test_hdf5_wrong_kind_of_dataset_is_one_line(tmp_path, capsys, what):
    p = tmp_path / "r.h5"
    good = {"/actuator/t": 0.01 * np.arange(10), "/actuator/y": -1e-4 * np.ones((10, 1)),
            "/actuator/u": -np.ones((10, 1))}
    with h5py.File(p, "w") as fh:
        for k, v in good.items():
            if k != "/actuator/y":
                fh[k] = v
        if what == "string":
            fh["/actuator/y"] = np.array([b"abc"] * 10)
        elif what == "compound":
            fh["/actuator/y"] = np.zeros(10, dtype=[("a", "f8"), ("b", "i4")])
        else:
            fh.create_group("/actuator/y")
    assert main(["convert", str(p), "-o", str(tmp_path / "o.csv")]) == 2
    assert "map y" in one_error_line(capsys)


def test_hdf5_declared_size_capped_before_reading(tmp_path, capsys):
    p = tmp_path / "big.h5"
    with h5py.File(p, "w") as fh:
        fh.create_dataset("/actuator/t", shape=(1_500_000_000,), dtype="f8", chunks=(1024,))
        fh["/actuator/y"] = np.zeros((3, 1))
        fh["/actuator/u"] = np.zeros((3, 1))
    assert os.path.getsize(p) < 20_000
    assert main(["convert", str(p), "-o", str(tmp_path / "o.csv")]) == 2
    assert "at most 50000000 values" in one_error_line(capsys)


def test_hdf5_external_storage_and_links_refused(tmp_path, capsys):
    secret = tmp_path / "secret.bin"
    secret.write_bytes(np.arange(10, dtype="f8").tobytes())
    other = tmp_path / "other.h5"
    _h5(other, **{"/x": 0.01 * np.arange(10)})
    for kind in ("external", "link"):
        p = tmp_path / f"{kind}.h5"
        with h5py.File(p, "w") as fh:
            if kind == "external":
                fh.create_dataset("/actuator/t", shape=(10,), dtype="f8", external=[(str(secret), 0, 80)])
            else:
                fh["/actuator/t"] = h5py.ExternalLink(str(other), "/x")
            fh["/actuator/y"] = -1e-4 * np.ones((10, 1))
            fh["/actuator/u"] = -np.ones((10, 1))
        assert main(["convert", str(p), "-o", str(tmp_path / f"{kind}.csv")]) == 2
        line = one_error_line(capsys)
        assert ("external" in line) and "map t" in line, line
        assert not (tmp_path / f"{kind}.csv").exists()


# ------------------------------------------------------------------ outputs never replace inputs


def test_convert_refuses_a_link_to_its_input_and_writes_through_symlinks(tmp_path, capsys):
    src = tmp_path / "in.csv"
    save_recording(src, small_recording())
    before = src.read_bytes()
    link = tmp_path / "link.csv"
    link.symlink_to(src)
    assert main(["convert", str(src), "-o", str(link), "--overwrite"]) == 2
    assert "other than the input" in one_error_line(capsys)
    hard = tmp_path / "hard.csv"
    os.link(src, hard)
    assert main(["convert", str(src), "-o", str(hard), "--overwrite"]) == 2
    assert src.read_bytes() == before
    # a symlink output: its target is replaced, the link stays a link (README policy)
    target = tmp_path / "target.csv"
    target.write_text("old\n")
    out = tmp_path / "out.csv"
    out.symlink_to(target)
    assert main(["convert", str(src), "-o", str(out), "--overwrite"]) == 0
    assert out.is_symlink() and load_recording(target).n_samples == 20


def test_convert_respects_the_umask_and_mentions_only_its_own_options(tmp_path, capsys):
    src = tmp_path / "in.csv"
    save_recording(src, small_recording())
    old = os.umask(0o077)
    try:
        assert main(["convert", str(src), "-o", str(tmp_path / "o.csv")]) == 0
    finally:
        os.umask(old)
    assert os.stat(tmp_path / "o.csv").st_mode & 0o777 == 0o600
    ro = tmp_path / "ro.csv"
    ro.write_text("x\n")
    ro.chmod(0o444)
    if os.geteuid() != 0 or True:
        rc = main(["convert", str(src), "-o", str(ro), "--overwrite"])
        assert rc == 2 and "--force" in one_error_line(capsys)
        assert main(["convert", str(src), "-o", str(ro), "--overwrite", "--force"]) == 0


def test_estimate_refuses_to_write_over_its_stdin(tmp_path):
    rec = tmp_path / "R.csv"
    save_recording(rec, small_recording())
    before = rec.read_bytes()
    with open(rec, "rb") as fh:
        r = subprocess.run([sys.executable, "-m", "tendoscope", "estimate", "-", "--robot", "paper-1tendon",
                            "--basis", "ky=1", "--out", str(rec)], stdin=fh, capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}, timeout=300)
    assert r.returncode == 2 and "standard input" in r.stderr, r.stderr
    assert rec.read_bytes() == before
