"""``tendoscope live`` honours a stream preamble's settings exactly as ``tendoscope estimate``
honours a recording's comments: the same observer (built by
``build_observer`` from a ``RecordingHead``), on a recording written by ``convert crl`` (a
synthetic run in the dataset's layout, tests/test_crl.py) with its base-wrench comments
(``# base_wrench_sign:``, ``# tension_feedthrough:``, ``# base_wrench_std:``,
``# tendon_std:``) and the base sensor's offset from the first samples; the block-by-block
``estimate`` takes ``# tendon_std:`` as the whole-file one does."""

from __future__ import annotations

import io
import json
import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_crl import _write_run  # noqa: E402 (tests/test_crl.py: a synthetic CRL run folder)

from tendoscope.cli import main
from tendoscope.experiment.estimates_file import read_estimates
from tendoscope.experiment.recording_types import OBSERVER_METADATA
from tendoscope.setups.sensors import BIAS_SAMPLES

ROBOT = "crl-tdcr"
BASIS = "ky=1,kz=1,ex=0"          # no run-time POD fit: quick
FUSED = ["--robot", ROBOT, "--basis", BASIS, "--estimator", "ekf", "--sensors", "tendons,base-wrench"]
N_ROWS = 30                        # actuator rows kept: past the held first BIAS_SAMPLES
BENCH = ("base_wrench_sign", "tension_feedthrough", "base_wrench_std", "tendon_std")


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    """``convert crl`` of a synthetic run (6.5 s of it, enough rest samples for its frame),
    cut to its first N_ROWS actuator rows: its comments as convert writes them."""
    root = tmp_path_factory.mktemp("crl")
    run = _write_run(root / "run")
    for f in (run / "processed").iterdir():
        a = np.loadtxt(f, delimiter=",")
        np.savetxt(f, a[:650], delimiter=",", fmt="%.12g")
    out = root / "run.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["convert", "crl", str(run), "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    for key in BENCH:   # what this test is about: the file carries them
        assert any(s.startswith(f"# {key}:") for s in lines[:head]), key
    p = root / "short.csv"
    p.write_text("\n".join(lines[:head + 1 + N_ROWS]) + "\n")
    return p


def _live(path, monkeypatch, capsys, *extra):
    monkeypatch.setattr(sys, "stdin", io.StringIO(Path(path).read_text()))
    assert main(["live", *FUSED, *extra]) == 0
    out = capsys.readouterr()
    return [json.loads(s) for s in out.out.splitlines()], out.err


def _estimate(path, tmp_path, capsys, *extra):
    out = tmp_path / f"est{len(list(tmp_path.iterdir()))}.csv"
    assert main(["estimate", str(path), *FUSED, "--out", str(out), "--no-progress", *extra]) == 0
    capsys.readouterr()
    _, t, q, qd, _ = read_estimates(out)
    return t, q, qd


def _same(records, est):
    t, q, qd = est
    np.testing.assert_array_equal([r["t"] for r in records], t)
    np.testing.assert_allclose([r["q"] for r in records], q, rtol=0, atol=1e-12 * max(1.0, np.abs(q).max()))
    np.testing.assert_allclose([r["qdot"] for r in records], qd, rtol=0, atol=1e-10 * max(1.0, np.abs(qd).max()))


def _without(path, tmp_path, keys):
    p = tmp_path / ("no-" + "-".join(keys) + ".csv")
    p.write_text("\n".join(s for s in Path(path).read_text().splitlines()
                           if not any(s.startswith(f"# {k}:") for k in keys)) + "\n")
    return p


def test_live_equals_estimate_on_a_converted_file_with_base_wrench_comments(converted, tmp_path, monkeypatch,
                                                                            capsys):
    """On the same converted file, `live` on stdin and `estimate` give the same fused EKF
    estimate (the first BIAS_SAMPLES held, then released together), with and without a
    --tendon-std override; each bench comment moves the estimate (so none is ignored)."""
    got, err = _live(converted, monkeypatch, capsys)
    assert len(got) == N_ROWS > BIAS_SAMPLES and f"live: {N_ROWS} samples" in err
    _same(got, _estimate(converted, tmp_path, capsys))
    q = np.array([r["q"] for r in got])
    for key in BENCH:   # equal to round-off (1e-15) with it, apart without (the sign's part is
        # small here: the offset estimated at rest takes up the flip of a constant wrench)
        other, _ = _live(_without(converted, tmp_path, [key]), monkeypatch, capsys)
        assert np.abs(np.array([r["q"] for r in other]) - q).max() > 1e-8, key
    over, _ = _live(converted, monkeypatch, capsys, "--tendon-std", "1e-3")   # the option wins, as in estimate
    _same(over, _estimate(converted, tmp_path, capsys, "--tendon-std", "1e-3"))


def test_a_stream_shorter_than_the_held_samples_is_estimated_at_its_end(converted, tmp_path, monkeypatch, capsys):
    """Fewer than BIAS_SAMPLES samples: the offset comes from those there are, as estimate
    takes it from a recording that short; their estimates come out at the end of input."""
    lines = converted.read_text().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    short = tmp_path / "few.csv"
    short.write_text("\n".join(lines[:head + 1 + BIAS_SAMPLES // 2]) + "\n")
    got, _ = _live(short, monkeypatch, capsys)
    assert len(got) == BIAS_SAMPLES // 2
    _same(got, _estimate(short, tmp_path, capsys))


def test_bad_bench_comment_is_one_line_error(converted, tmp_path, monkeypatch, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text(re.sub(r"# base_wrench_sign: .*", "# base_wrench_sign: 2", converted.read_text()))
    monkeypatch.setattr(sys, "stdin", io.StringIO(bad.read_text()))
    assert main(["live", *FUSED]) == 2
    assert "metadata base_wrench_sign: got '2'" in capsys.readouterr().err


def test_a_setting_comment_after_the_preamble_is_ignored_with_a_warning(converted, monkeypatch, capsys):
    """After the header a comment is no setting (as in a file): one warning names it."""
    lines = converted.read_text().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    late = "\n".join(lines[:head + 3] + ["# tendon_std: 1e-3", "# a note: fine"] + lines[head + 3:]) + "\n"
    monkeypatch.setattr(sys, "stdin", io.StringIO(late))
    assert main(["live", "--robot", ROBOT, "--basis", BASIS, "--estimator", "ekf"]) == 0
    err = capsys.readouterr().err
    said = [s for s in err.splitlines() if "ignored" in s]
    assert len(said) == 1 and "'# tendon_std:'" in said[0]


def test_observer_metadata_lists_what_sensor_measurement_reads():
    """OBSERVER_METADATA (the keys live warns about) is every key estimation.sensors reads
    from a recording's metadata, plus gravity."""
    import tendoscope.estimation.sensors as S

    src = Path(S.__file__).read_text()
    read = set(re.findall(r'_meta_numbers\(meta, "(\w+)"', src))
    assert {"tendon_std", "base_wrench_sign", "tension_feedthrough", "base_wrench_std"} <= read
    assert set(OBSERVER_METADATA) == read | {"gravity"}


def test_block_by_block_estimate_takes_the_tendon_std_comment(tmp_path):
    """`estimate` without --plot reads a file block by block; it takes '# tendon_std:' as the
    whole-file estimate does (it used to build its observer without the header)."""
    from tendoscope.estimation.setup import ObserverSettings
    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording
    from tendoscope.experiment.streamed import estimate_file
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.setups import resolve_robot

    lines = open(example_path("recording"), encoding="utf-8").read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    body = lines[1:head + 1 + 120]
    p, q = tmp_path / "declared.csv", tmp_path / "plain.csv"
    p.write_text("\n".join([lines[0], "# tendon_std: 2.5e-3", *body]) + "\n")
    q.write_text("\n".join([lines[0], *body]) + "\n")
    robot = resolve_robot(example_path("identified"))
    s = ObserverSettings(estimator="ekf", basis="ky=3,ex=0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        whole = estimate_recording(load_recording(str(p), robot.n_tendons, robot_length=robot.rod.L), robot, s)
        blocks = estimate_file(str(p), robot, s, recording_options={"robot_length": robot.rod.L})
        plain = estimate_file(str(q), robot, s, recording_options={"robot_length": robot.rod.L})
    np.testing.assert_allclose(blocks.final_tip, whole.final_tip, rtol=0, atol=1e-12)
    assert np.abs(np.asarray(blocks.final_tip) - np.asarray(plain.final_tip)).max() > 1e-6


class _InterruptedAtEnd(io.StringIO):
    """stdin whose end is a Ctrl-C (or SIGTERM) while live waits for the next line."""

    def readline(self, *a):
        line = super().readline(*a)
        if line == "":
            raise KeyboardInterrupt
        return line


def test_held_samples_are_estimated_on_ctrl_c(converted, tmp_path, monkeypatch, capsys):
    """Ctrl-C before the last held sample arrives: the held samples are estimated (as at the
    end of the stream), not lost; the run still ends as interrupted (130)."""
    lines = converted.read_text().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    text = "\n".join(lines[:head + 1 + BIAS_SAMPLES // 2]) + "\n"
    monkeypatch.setattr(sys, "stdin", _InterruptedAtEnd(text))
    assert main(["live", *FUSED]) == 130
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == BIAS_SAMPLES // 2
    assert f"live: {BIAS_SAMPLES // 2} samples" in out.err
