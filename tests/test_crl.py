"""The CRL dataset importer (``tendoscope convert crl``): a synthetic run folder with a known
frame, signs and motion-capture lead; then the development subset of the real dataset
(skipped where ../shared/data/crl-tdcr is absent; no licence, so nothing of it is copied here)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from tendoscope.cli import main
from tendoscope.errors import InputError
from tendoscope.experiment import crl
from tendoscope.experiment.recording import load_recording, save_recording
from tendoscope.setups import crl as C

L = C.CRL_LENGTH
DT = 0.01


def _rot(axis, ang):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K


# a lab frame: base -> lab rotation (the rod hangs along a tilted direction, turned about it)
R_LAB = _rot([0.3, -0.5, 0.8], 2.4)
ORIGIN_LAB = np.array([0.85, -0.001, 0.148])


def _y(t):
    """Tendon displacements [m] (K, 4): the 1-3 pair sweeps in 0..12 s, the 2-4 pair in 12..24 s."""
    y = np.zeros((len(t), 4))
    a = 0.04 * np.sin(2 * np.pi * t / 6.0)
    first, second = (t >= 0) & (t < 12), (t >= 12) & (t < 24)
    y[first, 0], y[first, 2] = -a[first], a[first]
    y[second, 1], y[second, 3] = -a[second], a[second]
    return y


def _shape(y, gain=4.0):
    """Positions (K, 5, 3) of the tracked disks in the base frame: the tip moves toward hole k
    when tendon k is reeled in (lateral = -gain/2 sum_k y_k h_k), quadratically along X."""
    h = np.array([[math.cos(math.radians(a)), math.sin(math.radians(a))] for a in C.CRL_HOLE_ANGLES_DEG])
    lat = -0.5 * gain * y @ h                               # (K, 2) at the tip [m]
    out = np.zeros((len(y), 5, 3))
    for i, X in enumerate(C.CRL_TRACKED_X):
        f = (X / L) ** 2
        out[:, i, 1:] = f * lat
        out[:, i, 0] = X - 0.5 * f * np.sum(lat ** 2, axis=1) / L
    return out


def _write_run(root: Path, lead=0.037, ringing=0.03, wrench=True, t_lead=0.0) -> Path:
    """A run folder in the dataset's layout with the tip leading the motors by ``lead`` s and
    the tensions (and the wrench's axial force, 1.5 N + half of their sum) by ``t_lead`` s."""
    t = np.arange(0.0, 24.0, DT)
    y = _y(t)
    theta0 = np.array([0.07, -0.002, 0.03, 0.01])
    theta = theta0 + y / (np.array(C.CRL_MOTOR_SIGNS) * C.CRL_SPOOL_RADIUS)
    T = 0.8 + 120.0 * np.maximum(-_y(t + t_lead), 0)        # [N]
    F = -T
    F[5, 1] = ringing                                       # filter ringing above zero
    base = _shape(_y(t + lead))                             # mocap leads: shows y(t + lead)
    lab = base @ R_LAB.T + ORIGIN_LAB
    proc = root / "processed"
    proc.mkdir(parents=True)
    np.savetxt(proc / "angles.csv", np.column_stack([t, theta]), delimiter=",", fmt="%.12g")
    np.savetxt(proc / "cable_tensions.csv", np.column_stack([t, F]), delimiter=",", fmt="%.12g")
    cols = []
    for i in range(5):
        cols += [t, lab[:, i, 0], lab[:, i, 1], lab[:, i, 2], np.zeros_like(t), np.zeros_like(t), np.full_like(t, 3.0)]
    np.savetxt(proc / "vicon_frames.csv", np.column_stack(cols), delimiter=",", fmt="%.12g")
    if wrench:
        Fb_base = np.tile([1.5, 0.1, -0.2], (len(t), 1))
        if t_lead:
            Fb_base[:, 0] += 0.5 * T.sum(axis=1)
        Mb_base = np.tile([0.001, 0.02, -0.03], (len(t), 1))
        Rs = np.asarray(C.CRL_SENSOR_ROTATION)    # the sensor's own axes (fixed on the base plate)
        np.savetxt(proc / "base_wrench.csv", np.column_stack([t, Fb_base @ Rs, Mb_base @ Rs]),
                   delimiter=",", fmt="%.12g")
    return root


def test_synthetic_run_frame_signs_and_lead(tmp_path):
    run = crl.read_run(_write_run(tmp_path / "run"))
    imp = crl.to_recording(run)
    # derived frame = the known one: lab -> base is R_LAB^T, origin at disk 0
    assert np.allclose(imp.frame.R, R_LAB.T, atol=2e-2), imp.frame.R @ R_LAB
    assert np.allclose(imp.frame.origin, ORIGIN_LAB, atol=1e-9)
    for k, a in imp.frame.azimuth_deg.items():
        d = (a - C.CRL_HOLE_ANGLES_DEG[k - 1] + 180) % 360 - 180
        assert abs(d) < 3.0, (k, a)
    rec = imp.recording
    # signs: reeled in <=> y < 0, tensions >= 0 with the ringing cell clipped and counted
    t = rec.t
    assert np.allclose(rec.y_a, _y(t), atol=1e-12)
    assert np.all(rec.u_a <= 0) and rec.u_a[5, 1] == 0.0 and imp.clipped == 1
    assert np.isclose(-rec.u_a[100, 0], 0.8 + 120 * max(-_y(t[100:101])[0, 0], 0))
    # lead found to a fraction of a sample
    assert abs(imp.lead - 0.037) < 0.003, imp.lead
    # the tip at rest is at L along +x; gravity along +x; markers at the tracked disks
    rest = np.argmin(np.abs(t - 3.0))                      # y(3 s + lead) ~ 0: straight
    assert np.allclose(rec.tip[rest], _shape(_y(t[rest:rest + 1] + 0.037))[0, -1], atol=1e-3)
    assert rec.gravity == C.CRL_GRAVITY
    assert rec.marker_X == C.CRL_TRACKED_X[1:-1]
    # the wrench is rotated into the base frame
    assert np.allclose(rec.base_wrench[0], [1.5, 0.1, -0.2, 0.001, 0.02, -0.03], atol=5e-3)


def test_delay_applied_aligns_and_round_trips(tmp_path):
    run = crl.read_run(_write_run(tmp_path / "run", lead=0.04))
    imp = crl.to_recording(run, mocap_delay=0.04)          # whole samples: one row per stamp
    rec = imp.recording
    out = tmp_path / "r.csv"
    save_recording(out, rec, tension_columns=True)
    back = load_recording(out, 4, robot_length=L)
    assert np.allclose(back.base_wrench[np.isfinite(back.base_wrench[:, 0])][0],
                       [1.5, 0.1, -0.2, 0.001, 0.02, -0.03], atol=5e-3)
    # after the shift the tip at time t is the shape of y(t)
    tt, tip = back.truth_t, back.truth_tip
    want = _shape(_y(tt))[:, -1]
    assert np.max(np.abs(tip - want)) < 1e-3                 # frame-fit error only
    unshifted = _shape(_y(tt - 0.04))[:, -1]
    assert np.max(np.abs(tip - unshifted)) > 3e-3              # what the lead alone would leave
    assert imp.dropped_mocap == 4


def test_tension_lead_estimated_and_delay_applied(tmp_path):
    """Tensions and wrench leading the encoders by 60 ms: the lead is found, and
    ``tension_delay`` puts both on the encoders' time (the mocap untouched)."""
    run = crl.read_run(_write_run(tmp_path / "run", lead=0.0, t_lead=0.06))
    imp = crl.to_recording(run)
    assert abs(imp.tension_lead - 0.06) < 0.003, imp.tension_lead
    assert float(imp.recording.metadata["tension_lead_s"]) == pytest.approx(imp.tension_lead, abs=1e-4)
    imp2 = crl.to_recording(run, tension_delay=0.06)
    rec = imp2.recording
    t = rec.t
    later = t > 0.2                                           # before: held at the first sample
    want = 0.8 + 120.0 * np.maximum(-_y(t), 0)
    assert np.max(np.abs(-rec.u_a[later] - want[later])) < 1e-6
    fx = rec.base_wrench[np.isfinite(rec.base_wrench[:, 0]), 0]
    assert np.max(np.abs(fx[later] - (1.5 + 0.5 * want[later].sum(axis=1)))) < 1e-6
    assert np.allclose(rec.tip, imp.recording.tip, equal_nan=True)   # the mocap is not moved
    assert rec.metadata["tension_delay_applied_s"] == "0.06" and imp2.tension_delay == 0.06
    with pytest.raises(InputError, match="tension_delay"):
        crl.to_recording(run, tension_delay=float("nan"))
    for bad in (np.array([0.01, 0.02]), "soon"):   # an array once failed the "auto" test itself
        with pytest.raises(InputError, match="mocap_delay"):
            crl.to_recording(run, mocap_delay=bad)
    # no lead: none found
    assert abs(crl.to_recording(crl.read_run(_write_run(tmp_path / "r0", lead=0.0))).tension_lead) < 0.003


def test_lead_at_the_window_edge_is_said_and_never_applied(tmp_path, capsys):
    """Tensions leading by 0.45 s, beyond the +-0.3 s search window: the best fit is the
    window's bound, not a lead. Reported, it warns naming the value and the window; asked to
    apply it ("auto") the import stops with an InputError; a delay in seconds still works.
    An interior lead (60 ms) warns of nothing, and "auto" applies it."""
    import warnings

    run = crl.read_run(_write_run(tmp_path / "run", lead=0.0, t_lead=0.45))
    y = crl.tendon_displacement(run.theta)
    T, _ = crl.tensions(run.F, "cable_tensions.csv")
    with pytest.warns(crl.LeadWarning, match=r"tension lead estimate \+0\.3000 s .*\[-0\.3, 0\.3\] s"):
        assert crl.estimate_tension_lead(run.t, y, T) == pytest.approx(C.CRL_MAX_LAG)
    with pytest.warns(crl.LeadWarning, match="edge of its search window"):
        imp = crl.to_recording(run)
    assert imp.tension_lead == pytest.approx(C.CRL_MAX_LAG) and imp.tension_delay == 0.0
    with pytest.raises(InputError, match=r"tension_delay: got 'auto', .*\[-0\.3, 0\.3\] s .*\+0\.3000 s"):
        crl.to_recording(run, tension_delay="auto")
    with pytest.warns(crl.LeadWarning):
        assert crl.to_recording(run, tension_delay=0.45).tension_delay == 0.45
    out = tmp_path / "run.csv"
    assert main(["convert", "crl", str(tmp_path / "run"), "-o", str(out), "--tension-delay", "auto"]) == 2
    err = capsys.readouterr().err
    assert "tension_delay" in err and "edge" in err and not out.exists()
    assert main(["convert", "crl", str(tmp_path / "run"), "-o", str(out)]) == 0
    assert "warning: the tension lead estimate +0.3000 s is at the edge" in capsys.readouterr().err
    run = crl.read_run(_write_run(tmp_path / "r60", lead=0.0, t_lead=0.06))
    with warnings.catch_warnings():
        warnings.simplefilter("error", crl.LeadWarning)
        imp = crl.to_recording(run, mocap_delay="auto", tension_delay="auto")
    assert abs(imp.tension_delay - 0.06) < 0.003 and imp.tension_delay == imp.tension_lead
    assert imp.delay == imp.lead


def test_fusion_study_delays_the_wrench_by_the_library_tension_lead(tmp_path, monkeypatch):
    """benchmarks/crl_fusion_study.py's ``wdelay=auto`` takes the lead from
    ``crl.estimate_tension_lead`` (not a copy of it) and delays the wrench with
    ``crl_wrench.delayed``: on a synthetic run whose tensions and wrench lead by 60 ms."""
    import importlib.util

    from tendoscope.experiment.crl_wrench import delayed

    _write_run(tmp_path / "20260127" / "run", lead=0.0, t_lead=0.06)
    spec = importlib.util.spec_from_file_location(
        "crl_fusion_study", Path(__file__).parents[1] / "benchmarks" / "crl_fusion_study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    monkeypatch.setattr(study, "data_dir", lambda: tmp_path)
    calls = []
    lib = crl.estimate_tension_lead
    monkeypatch.setattr(crl, "estimate_tension_lead", lambda *a, **k: calls.append(a) or lib(*a, **k))
    plain = study.recording("run")
    rec = study.recording("run", wdelay="auto")
    assert len(calls) == 1
    d = lib(*calls[0])
    assert abs(d - 0.06) < 0.003, d
    fx = np.asarray(plain.sensors["Fb_x"], dtype=float)
    np.testing.assert_allclose(rec.sensors["Fb_x"], delayed(plain.t, fx, d), atol=1e-12)


def test_cli_convert_crl(tmp_path, capsys):
    src = _write_run(tmp_path / "run")
    out = tmp_path / "run.csv"
    assert main(["convert", "crl", str(src), "-o", str(out), "--mocap-delay", "auto"]) == 0
    text = capsys.readouterr().out
    assert "mocap lead over the actuators: 37" in text or "mocap lead over the actuators: 36" in text
    rec = load_recording(out, 4, robot_length=L)
    assert rec.force_columns == "T" and rec.base_wrench is not None
    assert main(["convert", "crl", str(src), "-o", str(out)]) == 2   # exists


@pytest.mark.parametrize("damage, where", [
    ("ringing", "cable_tensions.csv:6 column 3 (F2)"),
    ("columns", "angles.csv:3"),
    ("time", "vicon_frames.csv:4 column 8 (disk1_t)"),
    ("missing", "vicon_frames.csv"),
    ("nan", "cable_tensions.csv:2 column 2 (F1)"),
])
def test_bad_run_errors_name_file_and_column(tmp_path, damage, where):
    root = _write_run(tmp_path / "run", ringing=0.5 if damage == "ringing" else 0.03)
    proc = root / "processed"
    if damage in ("columns", "time", "nan"):
        name = {"columns": "angles.csv", "time": "vicon_frames.csv", "nan": "cable_tensions.csv"}[damage]
        lines = (proc / name).read_text().splitlines()
        i = {"columns": 2, "time": 3, "nan": 1}[damage]
        cells = lines[i].split(",")
        if damage == "columns":
            cells = cells[:-1]
        elif damage == "time":
            cells[7] = "99"
        else:
            cells[1] = "nan"
        lines[i] = ",".join(cells)
        (proc / name).write_text("\n".join(lines) + "\n")
    if damage == "missing":
        os.remove(proc / "vicon_frames.csv")
    with pytest.raises(InputError) as e:
        crl.to_recording(crl.read_run(root))
    msg = str(e.value)
    assert where in msg and "\n" not in msg, msg


def test_mirrored_holes_are_refused(tmp_path):
    run = crl.read_run(_write_run(tmp_path / "run"))
    with pytest.raises(InputError, match="hole angle"):
        crl.to_recording(run, hole_angles_deg=(0.0, 270.0, 180.0, 90.0))


# --------------------------------------------------------------------------- the real dataset

from crl_data import DATA, RUNS, needs_data  # noqa: E402,F401 (tests/crl_data.py)


@needs_data
@pytest.mark.parametrize("run, pair", [("plane_x_angle_150_speed_1", (1, 3)),
                                       ("circle_angle_150_speed_1", (1, 2, 3, 4))])
def test_real_runs_convert_in_the_base_frame(run, pair):
    imp = crl.to_recording(crl.read_run(RUNS / run))
    rec = imp.recording
    # at rest (start-up) the tip hangs about L along +x (the circle run's processed frame is turned)
    assert abs(rec.tip[0, 0] - L) < 0.01 and np.hypot(*rec.tip[0, 1:]) < 0.03
    assert np.all(np.linalg.norm(rec.tip, axis=1) < 1.01 * L)
    # the pulled tendons move the tip toward their holes
    assert set(imp.frame.azimuth_deg) == set(pair)
    for k, a in imp.frame.azimuth_deg.items():
        assert abs((a - C.CRL_HOLE_ANGLES_DEG[k - 1] + 180) % 360 - 180) < 10.0
    if run.startswith("plane_x"):
        lat = rec.tip[:, 1:]
        big = np.hypot(lat[:, 0], lat[:, 1]) > 0.05
        assert np.all(np.abs(lat[big, 1]) < 0.35 * np.abs(lat[big, 0]))   # along the x pair's azimuth
    assert 0.0 < imp.lead < 0.1
    assert np.all(rec.u_a <= 0)
    # the base sensor's axes are the bench's, whatever the processed mocap frame: the axial
    # force rises by about half of every tendon's pull (feed-through, mount-on-rod sign: the
    # reading grows toward +x) in every run, the circle's turned frame included; before,
    # the circle's wrench was turned with its motion capture and fell by 0.49 N/N
    Fx = rec.base_wrench[:, 0]
    ok = np.isfinite(Fx)
    T = -rec.u_a[ok]
    slope = np.linalg.lstsq(np.c_[np.ones(len(T)), T.sum(axis=1)], Fx[ok], rcond=None)[0][1]
    assert 0.4 < slope < 0.6, slope
    if run.startswith("plane"):   # an unturned run: its derived frame is the sensor's axes
        Rd = imp.frame.R @ np.asarray(C.CRL_SENSOR_ROTATION).T
        assert math.degrees(math.acos(min(1.0, (np.trace(Rd) - 1) / 2))) < 3.0


def test_hole_angles_of_a_robot_description():
    from tendoscope.setups import preset

    r = preset("prototype")                  # one disk-guided tendon, holes at (0, +z)
    assert crl.hole_angles(r) == (90.0,)
    with pytest.raises(InputError, match="one hole azimuth per tendon"):
        crl.derive_frame(np.zeros(3), np.zeros((3, 4)), np.zeros((3, 5, 3)), hole_angles_deg=(90.0,))
