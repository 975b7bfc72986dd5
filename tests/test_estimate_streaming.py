"""Issue 20: ``estimate`` streams its per-sample output (bounded memory).

The streamed figures (tip errors interpolated block by block, marker errors as running sums,
status counts, the spooled estimates file) must equal the in-memory computation over the
whole-run arrays: here the reference is recomputed independently with ``np.interp`` over
every sample at once and the shapes of every motion-capture sample, on the shipped example
recording (mean tip error 2.3222 mm)."""

import dataclasses
import json
import os

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.experiment.evaluation import (
    convergence_time,
    error_levels,
    estimate_recording,
    read_estimates,
    write_estimates,
)
from tendoscope.experiment.recording import load_recording
from tendoscope.experiment.streaming import EstimateStream
from tendoscope.experiment.synthetic import example_path
from tendoscope.setups import resolve_robot


@pytest.fixture(scope="module")
def example():
    robot = resolve_robot(example_path("identified"))
    rec = load_recording(example_path("recording"), robot.n_tendons, robot_length=robot.rod.L, warn=False)
    rep = estimate_recording(rec, robot, keep=True, spool=True)
    return rec, rep


def in_memory_figures(rec, model, t, q, tip):
    """The figures from the whole-run arrays at once (the pre-streaming computation)."""
    tt = rec.truth_t
    inside = (tt >= t[0] - 1e-12) & (tt <= t[-1] + 1e-12)
    tt, meas = tt[inside], rec.truth_tip[inside]
    est = np.stack([np.interp(tt, t, tip[:, k]) for k in range(3)], axis=1)
    err = np.linalg.norm(est - meas, axis=1)
    tc, thr = convergence_time(tt, err, t0=float(t[0]))
    mt = rec.mocap_t
    ok = (mt >= t[0]) & (mt <= t[-1])
    qi = np.stack([np.interp(mt[ok], t, q[:, j]) for j in range(model.n)], axis=1)
    Xs = np.linspace(0.0, model.L, 201)
    markers = []
    for i, X in enumerate(rec.marker_X):
        pos = np.array([[np.interp(X, Xs, model.shape(qq, 201)[1][:, c]) for c in range(3)] for qq in qi])
        d = np.linalg.norm(pos - rec.markers[ok, i], axis=1)
        markers.append((float(np.mean(d)), float(np.sqrt(np.mean(d**2))), len(d)))
    return {"err": err, "est": est, "mean": float(np.mean(err)), "rms": float(np.sqrt(np.mean(err**2))),
            "max": float(np.max(err)), "tc": tc, "thr": thr, "levels": error_levels(tt, err),
            "markers": markers}


def test_streamed_summary_equals_the_in_memory_figures(example):
    rec, rep = example
    ref = in_memory_figures(rec, rep.model, rep.t, rep.q, rep.tip)
    s = rep.summary()
    assert round(s["mean_tip_error_m"] * 1e3, 4) == 2.3222
    # the tip is interpolated exactly as np.interp over the whole run: the same bits
    assert np.array_equal(rep.tip_error, ref["err"]) and np.array_equal(rep.tip_at_truth, ref["est"])
    for k, r in (("mean_tip_error_m", "mean"), ("rms_tip_error_m", "rms"), ("max_tip_error_m", "max"),
                 ("convergence_time_s", "tc"), ("convergence_threshold_m", "thr")):
        assert s[k] == pytest.approx(ref[r], rel=1e-12), k
    assert (s["initial_tip_error_m"], s["late_tip_error_m"]) == pytest.approx(ref["levels"], rel=1e-12)
    assert len(s["marker_errors"]) == 2
    for me, (mean, rms, n) in zip(s["marker_errors"], ref["markers"], strict=True):
        assert me["samples"] == n == 3151
        assert me["mean_error_m"] == pytest.approx(mean, rel=1e-11)
        assert me["rms_error_m"] == pytest.approx(rms, rel=1e-11)
    assert s["final_tip_m"] == rep.tip[-1].tolist() and s["samples"] == len(rep.t) == 3501
    vals, counts = np.unique(rep.status, return_counts=True)
    assert s["status_counts"] == {str(v): int(c) for v, c in zip(vals, counts, strict=True)}


@pytest.mark.parametrize("block", [1, 7, 5000])
def test_any_block_size_gives_the_same_figures(example, block):
    """The whole-run estimates fed through a stream with small blocks (no observer): the
    block boundaries change nothing."""
    rec, rep = example
    st = EstimateStream(rep.model, rec, rep.t, keep=False, block=block)
    for k in range(len(rep.t)):
        st.add(rep.t[k], rep.q[k], rep.qdot[k], rep.status[k])
    st.finish()
    assert st.q is None and st.tip is None
    assert np.array_equal(st.tip_error, rep.tip_error)
    for a, b in zip(st.marker_errors(), rep.marker_errors, strict=True):
        assert a["samples"] == b["samples"]
        assert a["mean_error_m"] == pytest.approx(b["mean_error_m"], rel=1e-12)
    assert st.status_counts == rep.counts and np.array_equal(st.final_tip, rep.tip[-1])


def test_stream_counts_diverged_and_non_finite_samples(example):
    """What ``estimate``'s exit code reads: samples diverged or with a non-finite tip, and
    the time of the first."""
    rec, rep = example
    st = EstimateStream(rep.model, rec, rep.t[:50], keep=False, block=7)
    for k in range(50):
        q = np.full(rep.model.n, np.nan) if k == 30 else rep.q[k]
        st.add(rep.t[k], q, rep.qdot[k], "diverged" if k in (12, 40) else "ok")
    st.finish()
    assert st.bad == 3 and st.first_bad_t == rep.t[12]
    assert st.status_counts == {"ok": 48, "diverged": 2} and np.all(np.isfinite(st.final_tip))


def test_spooled_file_is_the_in_memory_file(example, tmp_path):
    _, rep = example
    write_estimates(tmp_path / "kept.csv", rep)
    write_estimates(tmp_path / "spooled.csv", dataclasses.replace(rep, q=None, qdot=None, tip=None, status=None))
    assert (tmp_path / "kept.csv").read_bytes() == (tmp_path / "spooled.csv").read_bytes()
    _, t, q, qd, st = read_estimates(tmp_path / "spooled.csv")
    assert np.array_equal(t, rep.t) and np.array_equal(q, rep.q) and np.array_equal(qd, rep.qdot)


def test_cli_estimate_streams_and_reports_the_same(example, tmp_path, capsys):
    _, rep = example
    out = tmp_path / "est.csv"
    assert main(["estimate", "example", "--json", "--no-progress", "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    ref = rep.summary()
    for k in ("mean_tip_error_m", "rms_tip_error_m", "max_tip_error_m", "convergence_time_s"):
        assert s[k] == pytest.approx(ref[k], rel=1e-9), k
    assert s["samples"] == 3501 and round(s["mean_tip_error_m"] * 1e3, 4) == 2.3222
    _, t, q, _, st = read_estimates(out)
    assert np.array_equal(t, rep.t) and np.allclose(q, rep.q, rtol=1e-9, atol=1e-12)
    assert [p.name for p in tmp_path.iterdir()] == ["est.csv"]   # the spool left nothing behind


# ------------------------------------------------------------------ the chunked reader


def _example_lines():
    with open(example_path("recording"), encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if ln and not ln.startswith("#")]
    return head, body[0], body[1:]


def _act_index(rows):
    """Row index -> actuator-sample index (rows with an actuator cell)."""
    return [i for i, r in enumerate(rows) if r.split(",")[1] != ""]


@pytest.fixture(scope="module")
def rough(tmp_path_factory):
    """The example's first 700 rows with what the loader forgives: a 0.5 s gap (> --max-gap:
    an observer reset) after actuator sample 200, an isolated bad actuator row, a mocap dropout
    (incomplete triple), a force within the noise above zero, a mocap row before the first
    actuator row. Returns the path and the index of the first kept sample after the gap (199:
    the bad row before it is skipped)."""
    head, header, rows = _example_lines()
    rows = rows[:700]
    act = _act_index(rows)
    g = act[200]
    moc = [i for i, r in enumerate(rows) if r.split(",")[1] == "" and len(r.split(",")) >= 6]
    out = []
    for i, r in enumerate(rows):
        c = r.split(",")
        t = float(c[0]) + (0.5 if i >= g else 0.0) + 0.02
        c[0] = f"{t:.5f}"
        if i == act[120]:
            c[2] = "abc"            # bad actuator row (skipped)
        if i == act[300]:
            c[2] = "0.01"           # pushing force within the tolerance: clipped to zero
        if i in (moc[50], moc[51]):
            c[4] = ""               # incomplete tip triple: mocap dropout
        out.append(",".join(c))
    first = f"{0.00001:.5f},,,0.21080,0.00033,0.05826"   # ground truth before the first sample
    p = tmp_path_factory.mktemp("rough") / "rough.csv"
    p.write_text("\n".join(head + [header, first] + out) + "\n", encoding="utf-8")
    return p, 199


def _body(path):
    """The estimates file without its timing line."""
    return [ln for ln in path.read_text().splitlines() if not ln.startswith("# real_time_ratio")]


@pytest.mark.parametrize("block", [1, 7, 198, 199, 200, 5000])
def test_reader_blocks_equal_the_whole_file(rough, block):
    from tendoscope.experiment.recording_blocks import RecordingReader

    path, _ = rough
    rec = load_recording(path, 1, robot_length=0.25, warn=False)
    with RecordingReader(path, 1, robot_length=0.25, block=block) as rd:
        blocks = list(rd)
        s = rd.finish()
    assert all(len(b.t) == block for b in blocks[:-1]) and rd.done
    for name in ("t", "y_a", "u_a", "mocap_t", "tip", "markers"):
        got = np.concatenate([getattr(b, name) for b in blocks])
        assert np.array_equal(got, getattr(rec, name), equal_nan=True), name
    assert np.array_equal(s.t, rec.t) and s.skipped == rec.skipped and s.warnings == rec.warnings
    assert (s.skipped_samples, s.skipped_mocap, s.clipped_forces) == (1, 2, 1) == \
        (rec.skipped_samples, rec.skipped_mocap, rec.clipped_forces)
    assert s.sample_rate == rec.sample_rate and s.marker_X == rec.marker_X


@pytest.mark.parametrize("block", [1, 198, 199, 200, 1000])
def test_streamed_estimate_equals_the_in_memory_one(rough, block, tmp_path):
    """Block boundaries before, at and after the gap that resets the observer: the same
    summary (statuses and resets included) and the same estimates file."""
    from tendoscope.experiment.streamed import estimate_file

    path, g = rough
    robot = resolve_robot(example_path("identified"))
    rec = load_recording(path, 1, robot_length=robot.rod.L, warn=False)
    ref = estimate_recording(rec, robot, keep=False, spool=True)
    got = estimate_file(path, robot, spool=True, block=block, recording_options={"robot_length": robot.rod.L})
    a, b = ref.summary(), got.summary()
    for k in ("wall_time_s", "real_time_ratio"):
        a.pop(k), b.pop(k)
    assert a == b
    assert a["status_counts"]["reset"] == 1 and a["skipped_samples"] == 1 and a["clipped_forces"] == 1
    assert rec.t[g] - rec.t[g - 1] > 0.5   # the gap is where the blocks 199 and 200 put a boundary
    assert any("max-gap" in w for w in a["warnings"])
    assert np.array_equal(got.tip_error, ref.tip_error) and np.array_equal(got.truth_t, ref.truth_t)
    write_estimates(tmp_path / "ref.csv", ref)
    write_estimates(tmp_path / "got.csv", got)
    assert _body(tmp_path / "ref.csv") == _body(tmp_path / "got.csv")
    assert got.q is None and got.recording.n_samples == len(rec.t)


def _error(fn):
    from tendoscope.errors import InputError

    with pytest.raises(InputError) as e:
        fn()
    return str(e.value)


@pytest.mark.parametrize("what", ["time", "mm", "consecutive", "too_many"])
def test_streamed_errors_are_the_whole_file_loaders(what, tmp_path):
    """A bad line (per-row error) or a whole-file rule broken, with the block boundary
    before, at and after the bad line: the loader's message, line and column."""
    from tendoscope.experiment.streamed import estimate_file

    head, header, rows = _example_lines()
    rows = rows[:400]
    act = _act_index(rows)
    j = act[150]
    c = rows[j].split(",")
    if what == "time":
        c[0] = rows[j - 2].split(",")[0]          # not increasing
    elif what == "mm":
        c[1] = "-19.18"                           # a length change in mm
    elif what == "consecutive":
        c[2] = ""
        d = rows[act[151]].split(",")
        d[2] = "x"
        rows[act[151]] = ",".join(d)
    rows[j] = ",".join(c)
    if what == "too_many":                        # 5 isolated bad rows of 250: more than 1 %
        for i in (10, 50, 90, 130, 170):
            d = rows[act[i]].split(",")
            d[2] = "nan"
            rows[act[i]] = ",".join(d)
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(head + [header] + rows) + "\n", encoding="utf-8")
    robot = resolve_robot(example_path("identified"))
    want = _error(lambda: load_recording(p, 1, robot_length=robot.rod.L, warn=False))
    assert "line" in want
    for block in (149, 150, 151, 1000):
        got = _error(lambda b=block: estimate_file(p, robot, block=b, recording_options={"robot_length": robot.rod.L}))
        assert got == want, block


def test_length_sign_streamed_equals_corrcoef():
    from tendoscope.experiment.streamed import LengthSign

    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(size=(500, 2)), axis=0) * 1e-4
    u = -5.0 + 0.3 * (y / 1e-4) + rng.normal(size=(500, 2))   # tendon 1, 2: T falls as y rises... and rises
    u[:, 1] = -5.0 - 0.3 * (y[:, 1] / 1e-4)
    for block in (1, 3, 64, 500):
        ls = LengthSign(2)
        for a in range(0, 500, block):
            ls.add(y[a:a + block], u[a:a + block])
        for k in range(2):
            c = np.corrcoef(np.diff(y[:, k]), np.diff(-u[:, k]))[0, 1]
            assert ls.cxy[k] / np.sqrt(ls.m2[0, k] * ls.m2[1, k]) == pytest.approx(c, rel=1e-12, abs=1e-14)
        assert len(ls.warnings()) == 1 and ls.warnings()[0].startswith("tendon 2:")


# ------------------------------------------------------------------ MCAP reader


def test_mcap_reader_keeps_only_the_mapped_numbers(tmp_path):
    """The reader streams: its buffers hold 8 bytes per mapped number and stamp, whatever
    else the messages carry (an unmapped 300-number velocity array here), and the values
    come out exactly."""
    pytest.importorskip("mcap_ros2")
    import runpy
    from pathlib import Path

    from tendoscope.experiment.bags import read_mcap

    gen = runpy.run_path(str(Path(__file__).resolve().parents[1] / "benchmarks" / "bag_memory.py"))
    sizes = {}
    for vel in (0, 300):
        p = tmp_path / f"v{vel}.mcap"
        gen["write_bag"](str(p), 1000, vel)
        stats = {}
        rec = read_mcap(p, stats=stats)
        sizes[vel] = (os.path.getsize(p), stats["buffered_bytes"])
        K, M = 1000, 100
        assert stats["messages"] == K + M and rec.n_samples == K and len(rec.mocap_t) == M
        # y and u (3 numbers each) with their stamps; the tip (3) with its stamp
        assert stats["buffered_bytes"] == 2 * K * 8 * (1 + 3) + M * 8 * (1 + 3)
        k = np.arange(K)
        np.testing.assert_array_equal(rec.t, (k * 1_000_000) / 1e9)   # integer ns, one rounding
        np.testing.assert_array_equal(rec.y_a[:, 1], -1e-4 * (1 + (k % 97) / 97))
        np.testing.assert_array_equal(rec.u_a[:, 2], -1.0 - (k % 89) / 89)
        np.testing.assert_array_equal(rec.truth_tip[:, 0], np.full(M, 0.248))
    assert sizes[300][1] == sizes[0][1]
