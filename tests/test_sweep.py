"""Design-study sweeps: same rows serially / on a LocalCluster / on a real dask scheduler +
workers, resuming after a kill, failed tasks recorded, spec validation, the plumbing of
each task checked against a hand-built plant + observer run."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from tendoscope.errors import InputError
from tendoscope.sweep.engine import run_sweep
from tendoscope.sweep.spec import SETTINGS, load_spec, parse_spec
from tendoscope.sweep.store import read_table
from tendoscope.sweep.task import TIMING, task_robots

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "src")

TINY = """
[sweep]
name = "tiny"
[plant]
robot = "paper-3tendon"
basis = "ky=2,kz=2"
[scenario]
input = "random:amp=2,bandwidth=1"
duration = {duration}
[estimator]
basis = "ky=0,kz=0"
[grid]
plant.tendons = [[1], [1, 2, 3]]
estimator.basis = ["ky=0,kz=0", "ky=1,kz=1"]
scenario.seed = {seeds}
"""


def tiny_spec(tmp_path, duration=0.3, seeds="[0]", extra=""):
    p = tmp_path / "tiny.toml"
    p.write_text(TINY.format(duration=duration, seeds=seeds) + extra)
    return load_spec(p)


def comparable(rows):
    out = {}
    for r in rows:
        out[r["key"]] = {k: v for k, v in r.items() if k not in TIMING and not k.startswith("_")}
    return out


def assert_same_rows(a, b):
    a, b = comparable(a), comparable(b)
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].keys() == b[key].keys(), key
        for c, v in a[key].items():
            w = b[key][c]
            if isinstance(v, float) and isinstance(w, float):
                # 1e-7: a worker process may run LAPACK with another thread count, whose
                # different summation order shows in the last digits of a whole run's figures
                assert math.isclose(v, w, rel_tol=1e-7, abs_tol=1e-15), (key, c, v, w)
            else:
                assert v == w, (key, c, v, w)


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    spec = tiny_spec(tmp)
    res = run_sweep(spec, tmp / "serial.csv")
    assert res.ran == 4 and res.failed == 0
    return spec, res.rows


def test_serial_sweep_matches_hand_built_run(serial_rows):
    """A row's tip error is the error of the plant + observer built by hand from the
    robot preset (tendon subset, basis, Q/R/alpha, straight start), not by the sweep."""
    from tendoscope.estimation.sdre import SDREObserver
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups import preset
    from tendoscope.simulation.inputs import Waveform
    from tendoscope.simulation.simulate import simulate
    from tendoscope.simulation.statics import solve_statics

    spec, rows = serial_rows
    row = next(r for r in rows if r["plant.tendons"] == "[1]" and r["estimator.basis"] == "ky=1,kz=1")
    full = preset("paper-3tendon")
    robot = full.replace(tendons=full.tendons[:1])
    g = (0.0, 0.0, -9.81)
    plant = GVSModel(robot, "ky=2,kz=2", Loads(gravity=g), extra_points=(0.125, 0.1875))
    w = Waveform("random", 1, amplitude=2.0, bandwidth=1.0, seed=0)
    q0 = solve_statics(plant, w(0.0)).q
    sim = simulate(plant, 0.3, u_a=w, x0=np.r_[q0, 0 * q0], dt_out=0.01, rtol=1e-6, atol=1e-9)
    obs_model = GVSModel(robot, "ky=1,kz=1", Loads(gravity=g))
    run = SDREObserver(obs_model, Q=10.0, R=0.1, alpha=1.0).run(sim.t, sim.y_a, sim.u_a)
    err = np.linalg.norm(run.tip() - sim.tip, axis=1)
    assert row["mean_tip_error_m"] == pytest.approx(err.mean(), rel=1e-6)
    assert row["max_tip_error_m"] == pytest.approx(err.max(), rel=1e-6)
    assert row["observer_ndof"] == 4 and row["n_tendons"] == 1 and row["plant_ndof"] == 6
    # one tendon on +z sees no lateral (kz) bending: the PBH test must say so, while three
    # tendons 120 deg apart see both planes
    three = next(r for r in rows if r["plant.tendons"] == "[1,2,3]" and r["estimator.basis"] == "ky=1,kz=1")
    assert row["observable"] is False and row["observability_margin"] < 1e-8
    assert three["observable"] is True and three["observability_margin"] > 1e-4


def test_local_cluster_and_csv_reread_match_serial(serial_rows, tmp_path):
    pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    spec, rows = serial_rows
    from tendoscope.sweep import engine

    made, checked = [], []
    real_client = engine._client

    def spy(*a, **k):
        client, cluster = real_client(*a, **k)
        made.append(cluster)
        return client, cluster

    def check_locked(_rows):
        """While the cluster runs: TLS on loopback; a client without its certificate (any
        other local user) is refused; the HTTP server is not on 8787 and serves nothing."""
        if checked:
            return
        from distributed import Client

        addr = made[0].scheduler_address
        assert addr.startswith("tls://127.0.0.1:")
        for bad in (addr.replace("tls://", "tcp://"), addr):
            with pytest.raises(Exception):   # noqa: B017 -- refused, however Dask says it
                Client(bad, timeout="2s")
        port = made[0].scheduler.http_server.port
        assert port != 8787
        import urllib.error
        import urllib.request

        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(f"http://127.0.0.1:{port}/json/identity.json", timeout=5)
        checked.append(True)

    mp = pytest.MonkeyPatch()
    mp.setattr(engine, "_client", spy)
    try:
        res = run_sweep(spec, tmp_path / "local.parquet", workers=2, on_batch=check_locked)
    finally:
        mp.undo()
    assert checked
    assert res.engine == "LocalCluster" and res.ran == 4
    assert_same_rows(rows, res.rows)
    assert_same_rows(rows, read_table(tmp_path / "local.parquet"))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A real `dask scheduler` and two `dask worker` processes on loopback, bounded
    lifetimes (90 s), killed in teardown."""
    pytest.importorskip("distributed")
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    if not os.path.exists(dask):
        pytest.skip("dask command not installed")
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    addr = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard", "--idle-timeout", "90s"], env=env, stdout=log,
                              stderr=subprocess.STDOUT, start_new_session=True)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                           "--no-dashboard", "--lifetime", "90s", "--host", "127.0.0.1"],
                                          env=env, stdout=log, stderr=subprocess.STDOUT,
                                          start_new_session=True, cwd=tmp_path))
        from distributed import Client

        deadline = time.time() + 60
        while True:
            try:
                with Client(addr, timeout="5s") as c:
                    if len(c.scheduler_info()["workers"]) == 2:
                        break
            except OSError:
                pass
            if time.time() > deadline:
                pytest.fail("dask scheduler + 2 workers did not start: " + (tmp_path / "dask.log").read_text()[-2000:])
            time.sleep(0.5)
        yield addr
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)
        log.close()


def test_external_scheduler_matches_serial(serial_rows, dask_cluster, tmp_path):
    spec, rows = serial_rows
    res = run_sweep(spec, tmp_path / "ext.csv", scheduler=dask_cluster)
    assert res.engine.startswith("scheduler") and res.workers == 2 and res.ran == 4
    assert_same_rows(rows, res.rows)
    assert all(not r["worker"].endswith(f":{os.getpid()}") for r in res.rows)   # ran remotely


def test_killed_sweep_resumes_only_missing_tasks(tmp_path):
    """SIGKILL the command halfway; the table on disk is complete rows only, and a rerun
    runs exactly the missing tasks."""
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(TINY.format(duration=1.0, seeds="[0, 1, 2]"))
    out = tmp_path / "res.csv"
    env = {**os.environ, "PYTHONPATH": SRC}
    p = subprocess.Popen([sys.executable, "-m", "tendoscope", "sweep", str(spec_path), "--out", str(out),
                          "--workers", "1", "--batch-size", "1", "--no-progress"], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    n_total = 12
    try:
        deadline = time.time() + 120
        while time.time() < deadline and p.poll() is None:
            if out.exists() and len(read_table(out)) >= 2:
                break
            time.sleep(0.005)
        assert p.poll() is None, "the sweep finished before it could be killed"
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(10)
    before = read_table(out)
    assert 2 <= len(before) < n_total
    assert all(r["status"] == "ok" and r["mean_tip_error_m"] > 0 for r in before)
    res = run_sweep(load_spec(spec_path), out)
    assert res.skipped == len(before) and res.ran == n_total - len(before)
    after = read_table(out)
    assert len(after) == n_total and len({r["key"] for r in after}) == n_total
    assert_same_rows(before, [r for r in after if r["key"] in {b["key"] for b in before}])
    again = run_sweep(load_spec(spec_path), out)
    assert again.ran == 0 and again.skipped == n_total


def test_failing_task_is_recorded_and_others_finish(tmp_path, monkeypatch):
    from tendoscope.estimation import registry

    def boom(model, x0, **options):
        if model.n > 2:
            raise RuntimeError("boom: estimator exploded")
        return registry.make_estimator("sdre", model, x0, **options)

    monkeypatch.setitem(registry.ESTIMATORS, "boom", boom)
    spec = parse_spec({"plant": {"basis": "ky=2,kz=2"}, "scenario": {"duration": 0.3},
                       "estimator": {"type": "boom"},
                       "grid": {"estimator": {"basis": ["ky=0,kz=0", "ky=1,kz=1"]}, "plant": {"tendons": [[1], [1, 2, 3]]}}})
    res = run_sweep(spec, tmp_path / "f.csv")
    st = {(r["estimator.basis"], r["plant.tendons"]): r for r in res.rows}
    assert res.ran == 4 and res.failed == 2
    assert st[("ky=1,kz=1", "[1]")]["status"] == "failed"
    assert "RuntimeError: boom" in st[("ky=1,kz=1", "[1]")]["error"]
    assert st[("ky=0,kz=0", "[1]")]["status"] == "ok" and st[("ky=0,kz=0", "[1]")]["mean_tip_error_m"] > 0
    # recorded failures are skipped on a rerun unless asked for
    assert run_sweep(spec, tmp_path / "f.csv").ran == 0
    assert run_sweep(spec, tmp_path / "f.csv", retry_failed=True).ran == 2


def test_serial_without_dask(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_dask(name, *a, **kw):
        if name.split(".")[0] in ("distributed", "dask"):
            raise ImportError(name)
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    spec = parse_spec({"plant": {"basis": "ky=1", "robot": "paper-1tendon"}, "scenario": {"duration": 0.2},
                       "estimator": {"basis": "ky=0"}, "grid": {"estimator": {"alpha": [0.5, 1.0]}}})
    res = run_sweep(spec, tmp_path / "s.csv", workers=1)
    assert res.ran == 2 and res.failed == 0
    with pytest.raises(InputError, match="Dask is not installed"):
        run_sweep(spec, None, workers=2)


def test_mismatch_and_subset_reach_the_observer(tmp_path):
    spec = parse_spec({"plant": {"robot": "prototype"}, "mismatch": {"E": 1.3, "rho": 0.9, "mu": 2.0, "eta": 0.5}})
    s = spec.tasks()[0]["settings"]
    plant, obs = task_robots(s)
    from tendoscope.setups.prototype import PROTOTYPE_MU, PROTOTYPE_ROD

    assert plant.rod.E == PROTOTYPE_ROD.E and obs.rod.E == pytest.approx(1.3 * 2e6)
    assert obs.rod.rho == pytest.approx(0.9 * 1121.0) and obs.rod.eta == pytest.approx(0.5 * 3.3e3)
    assert plant.tendons[0].mu == PROTOTYPE_MU and obs.tendons[0].mu == pytest.approx(0.2)
    # task keys: equal settings, equal key; any change, another key
    k = spec.tasks()[0]["key"]
    assert k == parse_spec({"plant": {"robot": "prototype"}, "mismatch": {"E": 1.3, "rho": 0.9, "mu": 2.0,
                                                                        "eta": 0.5}}).tasks()[0]["key"]
    assert k != parse_spec({"plant": {"robot": "prototype"}, "mismatch": {"E": 1.3, "rho": 0.9, "mu": 2.0,
                                                                        "eta": 0.6}}).tasks()[0]["key"]


@pytest.mark.parametrize("data, field", [
    ({"plant": {"colour": 1}}, "plant.colour"),
    ({"plant": {"kind": "pybullet"}}, "plant.kind"),
    ({"plant": {"kind": "elastica"}, "load": {"tip_mass": 0.01}}, "load.tip_mass"),
    ({"estimator": {"type": "kalman"}}, "estimator.type"),
    ({"estimator": {"Q": -1}}, "estimator.Q"),
    ({"grid": {"mismatch": {"E": []}}}, "grid.mismatch.E"),
    ({"grid": {"mismatch": {"E": [1.0, "x"]}}}, "grid.mismatch.E[1]"),
    ({"grid": {"estimator": {"basis": ["ky=1", "qq=2"]}}}, "grid.estimator.basis[1]"),
    ({"grid": {"plant": {"tendons": [[4]]}}}, "plant.tendons"),
    ({"grid": {"colour": [1]}}, "grid.colour"),
    ({"scenario": {"input": "circle"}, "plant": {"robot": "paper-1tendon"}}, "scenario.input"),
    ({"sensors": {"load_cell_sigma": float("nan")}}, "sensors.load_cell_sigma"),
    ({"plant": {"robot": "nonesuch"}}, "plant.robot"),
])
def test_bad_spec_names_the_field(data, field):
    with pytest.raises(InputError) as e:
        parse_spec(data, "s.toml")
    assert e.value.field == f"s.toml: {field}"


def test_every_setting_documented():
    doc = open(os.path.join(ROOT, "docs", "sweeps.md"), encoding="utf-8").read()
    missing = [k for k in SETTINGS if f"`{k}`" not in doc]
    assert not missing


def test_cli_sweep_errors_and_plot(tmp_path, capsys):
    from tendoscope.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nbasis = 3\n")
    assert main(["sweep", str(bad)]) == 2
    assert "plant.basis" in capsys.readouterr().err
    assert main(["sweep", "example", "--out", str(tmp_path / "r.txt")]) == 2
    assert "out" in capsys.readouterr().err
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY.format(duration=0.2, seeds="[0]"))
    assert main(["sweep", str(spec), "--plot", str(tmp_path / "m.png"), "--metric", "tip_err"]) == 2
    assert "metric: got 'tip_err'" in capsys.readouterr().err
    png = tmp_path / "map.png"
    rc = main(["sweep", str(spec), "--workers", "1", "--plot", str(png), "--json", "--no-progress"])
    assert rc == 0 and png.stat().st_size > 1000
    assert not (tmp_path / "r.txt").exists()
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["tasks"] == 4 and len(out["rows"]) == 4 and out["failed"] == 0


def test_csv_table_round_trip_keeps_types(tmp_path):
    from tendoscope.sweep.store import ResultTable

    t = ResultTable(tmp_path / "t.csv")
    t.add([{"key": "0000000000000012", "status": "ok", "x": 0.1, "n": 3, "b": True, "c": None, "s": "1"},
           {"key": "00000000000000ab", "status": "failed", "x": None, "n": 4, "b": False, "c": None, "s": "1,2"}])
    t.flush()
    rows = read_table(tmp_path / "t.csv")
    assert [r["key"] for r in rows] == ["0000000000000012", "00000000000000ab"]
    assert rows[0]["x"] == 0.1 and rows[1]["x"] is None and rows[0]["n"] == 3 and rows[1]["b"] is False
    assert rows[0]["s"] == "1" and rows[1]["s"] == "1,2" and rows[0]["c"] is None


def test_elastica_plant_axis(tmp_path):
    """The independent PyElastica plant as a grid value next to the GVS plant: both run,
    and their true tips at the start (static equilibrium under gravity, 1 tendon slack)
    agree to 10 % of the sag (the straight initial estimate's error is the sag)."""
    pytest.importorskip("elastica")
    spec = parse_spec({"plant": {"robot": "paper-1tendon", "basis": "ky=4,ex=2"},
                       "scenario": {"input": "sine:amp=1,omega=5", "duration": 0.05},
                       "estimator": {"basis": "ky=1"}, "grid": {"plant": {"kind": ["gvs", "elastica"]}}})
    res = run_sweep(spec, tmp_path / "e.csv")
    gvs, ela = res.rows
    assert gvs["status"] == "ok" and ela["status"] == "ok", ela["error"]
    assert gvs["initial_tip_error_m"] > 0.03
    assert ela["initial_tip_error_m"] == pytest.approx(gvs["initial_tip_error_m"], rel=0.1)
    assert ela["initial_tip_error_m"] != gvs["initial_tip_error_m"]


def test_filter_estimator_from_the_registry(tmp_path):
    """A sweep takes the EKF from tendoscope.estimation.registry like any estimator (the
    SDRE weights of the spec do not apply to it)."""
    spec = parse_spec({"plant": {"basis": "ky=1", "robot": "paper-1tendon"}, "scenario": {"duration": 0.3},
                       "estimator": {"basis": "ky=1"}, "grid": {"estimator": {"type": ["sdre", "ekf"]}}})
    res = run_sweep(spec, tmp_path / "k.csv", workers=1)
    assert res.ran == 2 and res.failed == 0, [r.get("error") for r in res.rows]
    err = {r["estimator.type"]: r["mean_tip_error_m"] for r in res.rows}
    assert 0 < err["ekf"] < 0.05 and err["ekf"] != err["sdre"]


def test_sensor_set_axis_and_cli_option(tmp_path, capsys):
    """``estimator.sensors`` as a grid axis (the gvs plant records its own base wrench and
    tip IMU once for both fused tasks) and ``sweep --sensors``, both checked at parse time."""
    from tendoscope.cli import main

    data = {"plant": {"basis": "ky=2", "robot": "paper-1tendon"}, "scenario": {"duration": 0.3},
            "estimator": {"basis": "ky=1", "type": "ekf", "x0": "statics"},
            "grid": {"estimator": {"sensors": ["tendons", "tendons,imu", "base-wrench,tendons"]}}}
    spec = parse_spec(data)
    assert spec.axes["estimator.sensors"] == ["tendons", "tendons,imu", "base-wrench,tendons"]
    res = run_sweep(spec, tmp_path / "s.csv", workers=1)
    assert res.ran == 3 and res.failed == 0, [r.get("error") for r in res.rows]
    rows = {r["estimator.sensors"]: r for r in res.rows}
    assert not rows["tendons,imu"]["plant_cached"] and rows["base-wrench,tendons"]["plant_cached"]
    err = [rows[k]["mean_tip_error_m"] for k in spec.axes["estimator.sensors"]]
    assert all(0 < e < 0.05 for e in err) and len(set(err)) == 3
    # the default sensor set keeps the task keys of sweeps from before the setting existed
    plain = parse_spec({k: v for k, v in data.items() if k != "grid"}).tasks()[0]
    assert "estimator.sensors" in plain["settings"]
    from tendoscope.sweep.spec import task_key

    assert plain["key"] == task_key({k: v for k, v in plain["settings"].items() if k != "estimator.sensors"})
    for bad, field in (({"estimator": {"sensors": "tendons,gps"}}, "estimator.sensors"),
                       ({"plant": {"kind": "elastica"}, "estimator": {"sensors": "tendons,base-wrench"}},
                        "estimator.sensors")):
        with pytest.raises(InputError) as e:
            parse_spec(bad, "s.toml")
        assert e.value.field == f"s.toml: {field}"
    spec_file = tmp_path / "tiny.toml"
    spec_file.write_text(TINY.format(duration=0.2, seeds="[0]"))
    assert main(["sweep", str(spec_file), "--sensors", "tendons,gps"]) == 2
    assert "sensors" in capsys.readouterr().err


def test_tendon_std_is_a_grid_axis_and_the_option_one_value(tmp_path, capsys):
    """``estimator.tendon_std`` sweeps as any setting does (it reaches the EKF: the errors
    differ); ``sweep --tendon-std`` is one value for every task, and a list there is refused
    with the way to sweep it, as is an override of the axis."""
    from tendoscope.cli import main

    data = {"plant": {"basis": "ky=2", "robot": "paper-1tendon"}, "scenario": {"duration": 0.3},
            "estimator": {"basis": "ky=1", "type": "ekf"},
            "grid": {"estimator": {"tendon_std": [3e-4, 2.5e-3]}}}
    spec = parse_spec(data)
    assert spec.axes["estimator.tendon_std"] == [3e-4, 2.5e-3]
    res = run_sweep(spec, tmp_path / "t.csv", workers=1)
    assert res.ran == 2 and res.failed == 0, [r.get("error") for r in res.rows]
    err = {r["estimator.tendon_std"]: r["mean_tip_error_m"] for r in res.rows}
    assert all(0 < e < 0.05 for e in err.values()) and err[3e-4] != err[2.5e-3]
    spec_file = tmp_path / "tiny.toml"
    spec_file.write_text(TINY.format(duration=0.2, seeds="[0]"))
    assert main(["sweep", str(spec_file), "--tendon-std", "3e-4,2.5e-3"]) == 2
    assert "[grid] estimator.tendon_std" in capsys.readouterr().err
    spec_file.write_text(TINY.format(duration=0.2, seeds="[0]") + "estimator.tendon_std = [3e-4, 2.5e-3]\n")
    assert main(["sweep", str(spec_file), "--tendon-std", "1e-3"]) == 2
    assert "grid axis" in capsys.readouterr().err
