"""benchmarks/issue19_table.py: the case plan covers the closing note of issue 19, and a run's
status is the estimator's own (status counts, exit code, the CLI's one-line message), with a
traceback named as such. No estimation here (the script itself runs them)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="module")
def table():
    path = Path(__file__).parents[1] / "benchmarks" / "issue19_table.py"
    spec = importlib.util.spec_from_file_location("issue19_table", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_plan_covers_every_part(table):
    full = table.plan(quick=False)
    for run in ("example", "prototype_random"):
        for basis in table.STIFF_BASES:
            for est in ("ekf", "ukf", "sdre"):
                assert "a" in full[(run, est, basis, None)]
    for run in ("example", "prototype_random", "paper3_circle", "load_step"):
        for est in ("sdre", "ekf", "ukf"):
            assert {"b"} <= full[(run, est, None, "tip")] and "b" in full[(run, est, None, None)]
    for basis in ("ky=3,ex=0", *table.STIFF_BASES):
        for est in ("sdre", "ekf", "ukf"):
            assert "e" in full[("example", est, basis, "tip")]
    quick = table.plan(quick=True)
    assert set(quick) < set(full) and all(k[0] in ("example", "load_step") for k in quick)
    for name, (_, robot, csv, tj) in table.RUNS.items():
        assert csv.exists(), name
        assert tj is None or tj.exists()
        assert robot is None or not robot.endswith(".toml") or Path(robot).exists()


def test_status_is_the_estimators_own(table):
    s = {"samples": 10, "status_counts": {"ok": 7, "diverged": 3}, "observer_messages": []}
    err = "tendoscope: error: estimate: got a non-finite result; ekf diverged at 3 of 10 samples"
    assert table.status_of(3, "warning\n" + err + "\n", s) == ("diverged 3/10 (rc 3)", err)
    assert table.status_of(0, "", {"samples": 5, "status_counts": {"ok": 5}}) == ("ok", "")
    tb = "Traceback (most recent call last):\n  File x\nnumpy.linalg.LinAlgError: Singular matrix\n"
    assert table.status_of(1, tb, None) == ("TRACEBACK", "numpy.linalg.LinAlgError: Singular matrix")
    assert table.status_of(2, "tendoscope: error: --basis: got x\n", None) == ("error (rc 2)",
                                                                                "tendoscope: error: --basis: got x")


def test_tips_read_from_an_estimates_file(table, tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("# tendoscope estimates v1\nt,status,q1,qd1,tip_x,tip_y,tip_z\n0.0,ok,0,0,0.25,0,0\n"
                 "0.01,diverged,nan,nan,,,\n", encoding="utf-8")
    t, tip = table.read_tips(p)
    np.testing.assert_array_equal(t, [0.0, 0.01])
    np.testing.assert_array_equal(tip[0], [0.25, 0.0, 0.0])
    assert np.all(np.isnan(tip[1]))
