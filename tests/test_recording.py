"""Recording CSV format: round trip, and every kind of bad recording gives its documented
error (InputError naming line and column) or warning (isolated bad rows skipped and
counted). The files are written by hand here, not by the code under test."""

import os
import warnings

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.experiment.recording import (
    Recording,
    RecordingWarning,
    load_recording,
    save_recording,
)

HEAD = "t,y1,u1,tip_x,tip_y,tip_z"


def write(tmp_path, text, name="rec.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def rows(n=200, bad=None, fam="u"):
    """A clean one-tendon recording at 100 Hz (``n`` rows); ``bad`` maps row index -> a
    replacement line."""
    out = [f"t,y1,{fam}1,tip_x,tip_y,tip_z"]
    for k in range(n):
        t = k * 0.01
        y = -0.001 * np.sin(t)
        f = -1.0 - 0.5 * np.sin(2 * t)
        f = -f if fam == "T" else f
        line = f"{t:.2f},{y:.6f},{f:.3f}" + (f",0.24,0.0,{0.01 * np.sin(t):.5f}" if k % 2 == 0 else "")
        out.append((bad or {}).get(k, line))
    return "\n".join(out) + "\n"


def load_quiet(p, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RecordingWarning)
        return load_recording(p, 1, robot_length=0.25, **kw)


def expect_error(tmp_path, text, *words):
    p = write(tmp_path, text)
    with pytest.raises(InputError) as ei:
        load_quiet(p)
    msg = str(ei.value)
    for w in words:
        assert w in msg, (w, msg)
    return msg


# --------------------------------------------------------------------------- good files


def test_round_trip_merges_rates_and_keeps_values(tmp_path):
    ta = np.arange(0, 2.0 + 1e-9, 0.01)          # 100 Hz actuators
    tm = np.arange(0, 2.0 + 1e-9, 1 / 90)        # 90 Hz mocap
    y = -0.002 * np.sin(ta)[:, None]
    u = (-1.0 - 0.3 * np.cos(ta))[:, None]
    tip = np.stack([0.24 + 0 * tm, 0 * tm, 0.02 * np.sin(tm)], axis=1)
    mk = np.stack([tip * 0.5, tip * 0.75], axis=1)
    tip[5] = np.nan                               # a dropout
    rec = Recording(ta, y, u, tm, tip, (0.125, 0.1875), mk, metadata={"gravity": "0, 0, -9.81"})
    p = tmp_path / "r.csv"
    save_recording(p, rec)
    text = p.read_text()
    assert text.startswith("# tendoscope recording v1")
    assert "# markers: 0.125, 0.1875" in text
    back = load_recording(p, 1, robot_length=0.25)
    assert back.n_samples == len(ta)
    np.testing.assert_allclose(back.t, ta, atol=1e-5)
    np.testing.assert_allclose(back.y_a, y, atol=1e-7)
    np.testing.assert_allclose(back.u_a, u, atol=1e-4)
    # shared time stamps (every 0.1 s) merged into one row: 201 + 181 - 21 data rows
    assert len([ln for ln in text.splitlines() if ln and not ln.startswith("#")]) - 1 == 201 + 181 - 21
    np.testing.assert_allclose(back.mocap_t, tm, atol=1e-5)
    assert np.isnan(back.tip[5]).all() and back.skipped_mocap == 0
    np.testing.assert_allclose(back.truth_tip, np.delete(tip, 5, axis=0), atol=1e-5)
    np.testing.assert_allclose(back.markers, mk, atol=1e-5)
    assert back.marker_X == (0.125, 0.1875)
    assert back.gravity == (0.0, 0.0, -9.81)
    assert back.skipped == [] and back.skipped_samples == 0
    # tension columns: u = -T on reading
    save_recording(p, rec, tension_columns=True)
    assert "T1" in p.read_text().splitlines()[3]
    np.testing.assert_allclose(load_recording(p, 1).u_a, u, atol=1e-4)


def test_hand_written_file_with_tensions_comments_and_short_rows(tmp_path):
    p = write(tmp_path, "# robot: prototype\n# gravity: 0,0,-9.81\n\n t , y1 , T1 , tip_x,tip_y,tip_z\n"
              "0.00, -0.001, 1.5, 0.24, 0.0, 0.01\n"
              "# a comment in the data\n"
              "0.01, -0.0011, 1.6\n"
              "0.0111, , , 0.2401, 0.0, 0.0102\n"
              "0.02, -0.0012, 1.7,,,\n")
    r = load_recording(p, 1)
    np.testing.assert_allclose(r.t, [0, 0.01, 0.02])
    np.testing.assert_allclose(r.u_a[:, 0], [-1.5, -1.6, -1.7])
    np.testing.assert_allclose(r.mocap_t, [0.0, 0.0111])
    assert r.force_columns == "T" and r.metadata["robot"] == "prototype"
    np.testing.assert_array_equal(r.lines, [5, 7, 9])


def test_tip_only_round_trip_with_5_percent_dropouts(tmp_path):
    """A tip-only recording (no markers) whose mocap drops 5 % of its samples: the dropouts
    are not written as bare ``t`` rows (which would read as actuator gaps), so it loads."""
    ta = np.arange(0, 3.0 + 1e-9, 0.01)
    tm = np.arange(0, 3.0 + 1e-9, 1 / 90)
    rng = np.random.default_rng(1)
    tip = np.stack([0.24 + 0 * tm, 0 * tm, 0.02 * np.sin(tm)], axis=1)
    drop = rng.choice(len(tm), size=int(round(0.05 * len(tm))), replace=False)
    drop[0] = 9          # t = 0.1 s: a dropout at a time shared with an actuator sample
    tip[drop] = np.nan
    rec = Recording(ta, -0.001 * np.sin(ta)[:, None], (-1.0 - 0 * ta)[:, None], tm, tip)
    p = tmp_path / "tip.csv"
    save_recording(p, rec)
    text = p.read_text()
    data = [ln for ln in text.splitlines() if ln and not ln.startswith("#")][1:]
    assert all(len(ln.split(",")) >= 3 for ln in data)        # no row with nothing but t
    with warnings.catch_warnings():
        warnings.simplefilter("error", RecordingWarning)     # nothing to warn about
        back = load_recording(p, 1, robot_length=0.25)
    assert back.n_samples == len(ta) and back.skipped == []
    keep = np.isfinite(tip[:, 0])
    np.testing.assert_allclose(back.truth_t, tm[keep], atol=1e-5)
    np.testing.assert_allclose(back.truth_tip, tip[keep], atol=1e-5)
    # the shared-time dropout is an actuator row with empty tip cells
    assert any(ln.startswith("0.10000,") and ln.count(",") == 2 for ln in data)


def test_mocap_row_without_usable_triple_is_a_mocap_dropout(tmp_path):
    """Mocap-only rows whose triple is incomplete or bad (occlusion) are mocap skips, counted
    once each, never actuator gaps -- even when there are more than 1 % of them."""
    out = [HEAD]
    bad_lines = []
    for k in range(200):
        t = k * 0.01
        out.append(f"{t:.4f},-0.001,-1.0")
        if k % 10 == 5:                            # 20 mocap rows, all unusable (10 %)
            out.append(f"{t + 0.005:.4f},,,0.24,,0.01" if k % 20 == 5 else f"{t + 0.005:.4f},,,nan,0,0")
            bad_lines.append(len(out))
        elif k % 10 == 7:
            out.append(f"{t + 0.005:.4f},,,0.24,0.0,0.01")
    p = write(tmp_path, "\n".join(out) + "\n")
    with pytest.warns(RecordingWarning, match=r"dropped 20 bad motion-capture.*line 8 \(t = 0.055 s\), column tip_y"):
        r = load_recording(p, 1, robot_length=0.25)
    assert r.n_samples == 200 and r.skipped_samples == 0 and r.skipped_mocap == 20
    assert [s.line for s in r.skipped] == bad_lines
    assert {s.column for s in r.skipped} == {"tip_y", "tip_x"}
    assert all(s.kind == "mocap" for s in r.skipped)
    assert len(r.mocap_t) == 20 and r.has_tip       # only the usable mocap rows
    np.testing.assert_allclose(r.mocap_t, [k * 0.01 + 0.005 for k in range(7, 200, 10)])


# --------------------------------------------------------------------------- structural errors


def test_missing_and_duplicated_columns(tmp_path):
    expect_error(tmp_path, "t,u1\n0,-1\n0.01,-1\n", "y1", "missing")
    expect_error(tmp_path, "y1,u1\n0,-1\n0.01,-1\n", "column t", "missing")
    expect_error(tmp_path, "t,y1\n0,0\n0.01,0\n", "u1", "missing")
    expect_error(tmp_path, "t,y1,u1,y1\n0,0,-1,0\n", "line 1, column y1", "twice")
    expect_error(tmp_path, "t,y1,u1,T1\n0,0,-1,1\n", "both u and T")
    expect_error(tmp_path, "t,y1,y2,u1,u2\n0,0,0,-1,-1\n", "y2", "unexpected")   # robot has 1 tendon
    expect_error(tmp_path, "t,y1,u1,tip_x,tip_z\n0,0,-1,0.2,0\n", "tip_y", "missing")
    expect_error(tmp_path, "t,y1,u1,m1_x,m1_y,m1_z\n0,0,-1,0.1,0,0\n", "# markers:")
    expect_error(tmp_path, "# nothing but comments\n", "no header")


def test_bad_time_column(tmp_path):
    expect_error(tmp_path, "t,y1,u1\n0,0,-1\nabc,0,-1\n0.02,0,-1\n", "line 3, column t", "'abc'")
    expect_error(tmp_path, "t,y1,u1\n0,0,-1\n,0,-1\n", "line 3, column t")
    expect_error(tmp_path, "t,y1,u1\n0,0,-1\nnan,0,-1\n", "line 3, column t")
    msg = expect_error(tmp_path, "t,y1,u1\n0,0,-1\n0.02,0,-1\n0.01,0,-1\n", "line 4, column t",
                       "strictly increasing")
    assert "line 3" in msg
    expect_error(tmp_path, "t,y1,u1\n0,0,-1\n0,0,-1\n", "line 3, column t")  # duplicate time


def test_too_many_cells(tmp_path):
    expect_error(tmp_path, "t,y1,u1\n0,0,-1\n0.01,0,-1,7\n", "line 3", "at most 3 cells")


def test_values_that_look_like_millimetres(tmp_path):
    expect_error(tmp_path, rows(bad={50: "0.50,-12.5,-1.0"}), "line 52, column y1", "millimetres")
    expect_error(tmp_path, rows(bad={40: "0.40,-0.001,-1.0,240.0,0.0,10.0"}), "line 42, column tip_x",
                 "millimetres")


# --------------------------------------------------------------------------- bad actuator rows


@pytest.mark.parametrize("line, column, reason", [
    ("0.50,abc,-1.0", "y1", "not a number"),
    ("0.50,nan,-1.0", "y1", "not finite"),
    ("0.50,,-1.0", "y1", "gap"),
    ("0.50,-0.001,+1.0", "u1", "pushing"),
    ("0.50", "y1", "gap"),
])
def test_isolated_bad_actuator_row_is_skipped_with_warning(tmp_path, line, column, reason):
    p = write(tmp_path, rows(bad={50: line}))
    with pytest.warns(RecordingWarning, match="skipped 1 isolated bad actuator row"):
        r = load_recording(p, 1, robot_length=0.25)
    assert r.n_samples == 199 and r.skipped_samples == 1
    s = r.skipped[0]
    assert (s.line, s.column, s.kind) == (52, column, "actuator") and reason in s.reason
    assert not np.any(np.isclose(r.t, 0.50))


def test_negative_tension_row_is_skipped(tmp_path):
    p = write(tmp_path, rows(fam="T", bad={10: "0.10,-0.001,-2.0"}))
    with pytest.warns(RecordingWarning):
        r = load_recording(p, 1)
    assert r.skipped_samples == 1 and "negative tension" in r.skipped[0].reason
    assert np.all(r.u_a <= 0)


def test_consecutive_bad_rows_are_an_error(tmp_path):
    expect_error(tmp_path, rows(bad={50: "0.50,,-1.0", 51: "0.51,,-1.0"}), "line 52, column y1",
                 "consecutive")
    expect_error(tmp_path, rows(bad={50: "0.50,-0.001,2.0", 51: "0.51,-0.001,2.0"}), "column u1",
                 "pushing")


def test_too_many_isolated_bad_rows_are_an_error(tmp_path):
    bad = {k: f"{k * 0.01:.2f},x,-1.0" for k in range(10, 200, 20)}   # 10 of 200 rows (5 %)
    expect_error(tmp_path, rows(bad=bad), "line 12, column y1", "more than")
    # allowed when the caller accepts more
    r = load_quiet(write(tmp_path, rows(bad=bad)), max_skip_fraction=0.1)
    assert r.skipped_samples == 10


def test_force_within_noise_of_zero_is_clipped(tmp_path):
    p = write(tmp_path, rows(bad={20: "0.20,-0.001,0.02"}))
    with pytest.warns(RecordingWarning, match="read as zero tension"):
        r = load_recording(p, 1)
    assert r.clipped_forces == 1 and r.skipped_samples == 0
    assert r.u_a[20, 0] == 0.0
    with pytest.raises(InputError, match="consecutive|pushing"):
        load_quiet(write(tmp_path, rows(bad={20: "0.20,-0.001,0.02", 21: "0.21,-0.001,0.03"})),
                   force_tolerance=0.0)


def test_bad_mocap_triple_is_dropped_with_warning(tmp_path):
    p = write(tmp_path, rows(bad={10: "0.10,-0.001,-1.0,0.24,,0.01", 12: "0.12,-0.001,-1.0,0.24,zz,0.01"}))
    with pytest.warns(RecordingWarning, match="dropped 2 bad motion-capture"):
        r = load_recording(p, 1)
    assert r.n_samples == 200 and r.skipped_mocap == 2
    assert {(s.line, s.column) for s in r.skipped} == {(12, "tip_y"), (14, "tip_y")}
    assert len(r.truth_t) == 100 - 2


# --------------------------------------------------------------------------- atomic writing


def test_save_is_atomic(tmp_path, monkeypatch):
    p = tmp_path / "r.csv"
    p.write_text("old contents\n")
    rec = Recording(np.array([0.0, 0.01]), np.zeros((2, 1)), -np.ones((2, 1)))

    def boom(a, b):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        save_recording(p, rec)
    assert p.read_text() == "old contents\n"
    assert sorted(os.listdir(tmp_path)) == ["r.csv"]   # no temporary file left behind


def test_save_does_not_create_directories(tmp_path):
    rec = Recording(np.array([0.0, 0.01]), np.zeros((2, 1)), -np.ones((2, 1)))
    (tmp_path / "afile").write_text("x")
    for bad in (tmp_path / "no" / "such" / "r.csv", tmp_path / "afile" / "r.csv", tmp_path):
        with pytest.raises(InputError, match="a file path in an existing directory|not a directory"):
            save_recording(bad, rec)
    assert sorted(os.listdir(tmp_path)) == ["afile"]
