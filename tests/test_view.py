"""3D view: the drawn geometry against the model's own independent quantities (tube radius,
tendon path length vs the tendon length change y_a of eq. 12, tip), and the page in a real
headless Chromium driven by Playwright: it loads, the server's scene holds the rod, the
GUI shows the run, moving the time slider reaches the browser, and the screenshots are not
blank and change when the rod moves. In CI (env CI set) a missing browser fails the test;
elsewhere it is skipped."""

import os
import shutil
import time
import warnings

import numpy as np
import pytest

from tendoscope.model.gvs import GVSModel, Loads
from tendoscope.setups import preset
from tendoscope.view.geometry import RodGeometry

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def model3():
    return GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=0")


def test_geometry_tube_tendons_and_tip(model3):
    m = model3
    g = RodGeometry(m)
    q = np.array([0.6, -0.3, 0.1, 0.4, 0.2, -0.1, 0.01])
    R, r = g.poses(q)
    # straight rod: the centre line is the x axis from 0 to L
    np.testing.assert_allclose(g.centre_line(np.zeros(m.n))[[0, -1]], [[0, 0, 0], [m.L, 0, 0]], atol=1e-14)
    # drawn tip (drawing model, 40 nodes) vs the observer model's tip (its own nodes)
    np.testing.assert_allclose(r[-1], m.tip(q)[0], atol=1e-6 * m.L)
    # tube rings: radius r(X), in the plane normal to the centre line's tangent
    v = g.tube(q).reshape(len(g.X), g.sides, 3)
    d = v - r[:, None, :]
    np.testing.assert_allclose(np.linalg.norm(d, axis=2), np.repeat(g.radius[:, None], g.sides, 1), rtol=1e-12)
    tan = np.gradient(r, g.X, axis=0)
    tan /= np.linalg.norm(tan, axis=1)[:, None]
    cosang = np.abs(np.einsum("nsi,ni->ns", d, tan)) / g.radius[:, None]
    assert cosang[2:-2].max() < 0.02
    # tendon paths: polyline length - rest length = the model's tendon length change y_a
    # (eq. 12, an integral on the observer's Gauss points); chords converge as O(h^2),
    # so on a finer drawing model
    _, ya = m.tendons(q)
    fine = RodGeometry(m, n_gauss=160)
    paths = fine.tendon_paths(q)
    rest = fine.tendon_paths(np.zeros(m.n))
    assert len(paths) == 3
    for k in range(3):
        length = np.sum(np.linalg.norm(np.diff(paths[k], axis=0), axis=1))
        length0 = np.sum(np.linalg.norm(np.diff(rest[k], axis=0), axis=1))
        assert length - length0 == pytest.approx(ya[k], rel=3e-4, abs=1e-7)


def test_disk_tendon_paths_end_at_the_disks():
    m = GVSModel(preset("prototype"), "ky=3,ex=0")
    g = RodGeometry(m)
    q = np.array([-1.0, -2.0, -1.5, -0.5, 0.0])
    (p,) = g.tendon_paths(q)
    t = m.robot.tendons[0]
    assert len(p) == len(t.X) + 1
    np.testing.assert_allclose(p[0], [0.0, *t.base_offset])
    R, r = g.poses(q)
    i = int(np.argmin(np.abs(g.X - t.X[-1])))
    np.testing.assert_allclose(p[-1], r[i] + R[i] @ np.array([0.0, *t.offsets[-1]]))
    _, ya = m.tendons(q)
    _, y0 = m.tendons(np.zeros(m.n))
    L0 = np.sum(np.linalg.norm(np.diff(g.tendon_paths(np.zeros(m.n))[0], axis=0), axis=1))
    L1 = np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))
    assert L1 - L0 == pytest.approx(ya[0] - y0[0], rel=1e-3, abs=1e-7)


def _need_browser():
    in_ci = bool(os.environ.get("CI"))
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        if in_ci:
            pytest.fail("playwright is not installed (it is in the test extra)")
        pytest.skip("playwright not installed")
    if not os.path.exists(CHROMIUM):
        if in_ci:
            pytest.fail("chromium is not installed (.ci/run installs it with apt-get)")
        pytest.skip("chromium not installed (apt-get install chromium)")


def _variance(png_path):
    import matplotlib.image as mpimg

    img = mpimg.imread(png_path)[..., :3]
    return float(img.var()), img


def test_view_in_a_real_browser(tmp_path):
    _need_browser()
    pytest.importorskip("viser")
    from playwright.sync_api import sync_playwright

    from tendoscope.experiment.evaluation import estimate_recording
    from tendoscope.experiment.recording import load_recording
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.setups import resolve_robot
    from tendoscope.view.scene import RunView

    robot = resolve_robot(example_path("identified"))
    lines = open(example_path("recording")).read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    p = tmp_path / "rec.csv"
    p.write_text("\n".join(lines[:head + 1 + 360]) + "\n")   # 2 s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec = load_recording(p, 1, robot_length=robot.rod.L)
    model = GVSModel(robot, "ky=3,ex=0", Loads(gravity=rec.gravity))
    rep = estimate_recording(rec, model)
    view = RunView(model, rep.t, rep.q, rep.status, rec.truth_t, rec.truth_tip, port=0,
                   marker_t=rec.mocap_t, markers=rec.markers)
    try:
        # the server's scene state: every drawn node is registered and holds the rod
        nodes = view.server.scene._handle_from_node_name
        for name in ("/rod/centre_line", "/rod/tube", "/rod/tendon1", "/estimate/tip", "/mocap/tip",
                     "/mocap/markers"):
            assert name in nodes, name
        assert np.asarray(view.markers.points).shape == (2, 3)   # the example's two markers
        verts = np.asarray(view.tube.vertices)
        assert verts.shape == (len(view.geom.X) * view.geom.sides, 3)
        assert verts[:, 0].max() > 0.8 * model.L and verts[:, 0].min() < 0.01 * model.L
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, timeout=60000)
            try:
                page = browser.new_page(viewport={"width": 900, "height": 600})
                page.set_default_timeout(60000)
                page.goto(view.url)
                page.wait_for_selector("canvas")
                page.wait_for_function("() => document.body.innerText.includes('time [s]')")
                text = page.inner_text("body")
                assert robot.name in text and "ky=3,ex=0" in text and "sample" in text
                shot0 = tmp_path / "view0.png"
                deadline = time.monotonic() + 30
                while True:   # wait for the first frame with the rod drawn
                    time.sleep(1.0)
                    page.screenshot(path=str(shot0))
                    var0, img0 = _variance(shot0)
                    if var0 > 1e-3 or time.monotonic() > deadline:
                        break
                assert var0 > 1e-3, "blank screenshot"
                # move the time slider from the server: the browser shows the new time and shape
                k = len(rep.t) - 1
                view.select(k)
                want = f"{rep.t[k]:.3f}"
                page.wait_for_function(
                    "(v) => Array.from(document.querySelectorAll('input')).some(e => e.value === v)", arg=want)
                time.sleep(1.5)
                shot1 = tmp_path / "view1.png"
                page.screenshot(path=str(shot1))
                var1, img1 = _variance(shot1)
                assert var1 > 1e-3
                assert np.abs(img1 - img0).mean() > 1e-4   # the rod moved on screen
            finally:
                browser.close()
    finally:
        view.close()


def test_live_view_follows_the_estimates():
    """The redraw runs on its own thread: the estimator's callback only fills a slot, frames
    the thread had no time for are dropped (counted), the last one is always drawn."""
    pytest.importorskip("viser")
    from tendoscope.live.engine import LiveEstimator
    from tendoscope.view.scene import LiveView

    m = GVSModel(preset("prototype"), "ky=3,ex=0", Loads(gravity=(0, 0, -9.81)))
    view = LiveView(m, port=0)
    try:
        live = LiveEstimator(m, warn=lambda s: None)
        view.attach(live)
        v0 = np.asarray(view.tube.vertices).copy()
        for k in range(30):
            live.handle(f'{{"t": {k * 0.01}, "y": [{-1e-3 * k}], "u": [{-0.1 * k}]}}')
        live.handle('{"t": 0.3, "tip": [0.2, 0.0, 0.05]}')
        assert live.stats.samples == 30
        assert view.flush()   # the redraw thread has drawn the latest estimate and tip
        assert view.frames_drawn >= 1 and view.frames_drawn + view.frames_dropped == 30
        assert "/mocap/tip" in view.node_names()
        np.testing.assert_allclose(view.mocap.position, [0.2, 0.0, 0.05])
        assert np.abs(np.asarray(view.tube.vertices) - v0).max() > 1e-4   # the tube moved
        np.testing.assert_allclose(np.asarray(view.tip.position), view.geom.centre_line(view.q)[-1], atol=1e-6)
    finally:
        view.close()


def test_view_cli_serves_a_recording_and_an_estimates_file(tmp_path, capsys):
    pytest.importorskip("viser")
    from tendoscope.cli import main
    from tendoscope.experiment.synthetic import example_path

    lines = open(example_path("recording")).read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    rec = tmp_path / "rec.csv"
    rec.write_text("\n".join(lines[:head + 1 + 90]) + "\n")
    robot = example_path("identified")
    assert main(["view", str(rec), "--robot", robot, "--port", "0", "--duration", "0"]) == 0
    assert "view of" in capsys.readouterr().err
    est = tmp_path / "est.csv"
    assert main(["estimate", str(rec), "--robot", robot, "--out", str(est)]) == 0
    assert main(["view", str(est), "--robot", robot, "--recording", str(rec), "--port", "0",
                 "--duration", "0"]) == 0
    assert main(["view", str(est), "--robot", robot, "--basis", "ky=3", "--port", "0"]) == 2   # 4 DoF, not 3
    assert "basis" in capsys.readouterr().err.strip().splitlines()[-1]


def test_view_ctrl_c_exits_130(tmp_path, capsys, monkeypatch):
    """Ctrl-C while `view` serves: the server is closed and the exit code is 130 (README)."""
    pytest.importorskip("viser")
    import threading
    import time

    from tendoscope.cli import main
    from tendoscope.experiment.synthetic import example_path

    lines = open(example_path("recording")).read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    rec = tmp_path / "rec.csv"
    rec.write_text("\n".join(lines[:head + 1 + 30]) + "\n")
    real_sleep = time.sleep

    def sleep(s):
        if threading.current_thread() is threading.main_thread():
            raise KeyboardInterrupt   # what SIGINT does in the serving loop
        real_sleep(s)

    monkeypatch.setattr(time, "sleep", sleep)
    assert main(["view", str(rec), "--robot", example_path("identified"), "--port", "0"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == "tendoscope: interrupted"


def test_live_view_process_draws_the_latest_estimate():
    """``live --view``'s view runs in its own process: the callback only writes shared
    memory; the process draws the latest estimate (its tip is the model's tip of the last q)
    and the frames it had no time for are counted as dropped."""
    pytest.importorskip("viser")
    from tendoscope.live.engine import LiveEstimator
    from tendoscope.view.scene import LiveViewProcess

    m = GVSModel(preset("prototype"), "ky=3,ex=0", Loads(gravity=(0, 0, -9.81)))
    view = LiveViewProcess(m, port=0)
    try:
        assert view.url.startswith("http://127.0.0.1:")
        live = LiveEstimator(m, warn=lambda s: None)
        view.attach(live)
        last = {}
        prev = live.on_estimate

        def keep(rec, est, sample):
            last["q"] = np.array(est.q)
            prev(rec, est, sample)

        live.on_estimate = keep
        for k in range(30):
            live.handle(f'{{"t": {k * 0.01}, "y": [{-1e-3 * k}], "u": [{-0.1 * k}]}}')
        live.handle('{"t": 0.3, "tip": [0.2, 0.0, 0.05]}')
        assert live.stats.samples == 30 and view.flush()
        assert view.frames_drawn >= 1 and view.frames_drawn + view.frames_dropped == 30
        tip = m.tip(last["q"])[0]   # the drawing model has more Gauss points: within 0.1 mm
        np.testing.assert_allclose(view.drawn_tip, tip, atol=1e-4)
        assert np.linalg.norm(tip - [m.L, 0, 0]) > 1e-2   # bent: not the rod at rest
    finally:
        view.close()
    assert not view._proc.is_alive()


def test_live_cli_view_runs_the_view_in_its_own_process(monkeypatch, capsys):
    pytest.importorskip("viser")
    import io
    import sys

    from tendoscope.cli import main

    lines = "t,y1,u1\n" + "".join(f"{0.01 * k:.2f},{-1e-4 * k},-{0.1 * k}\n" for k in range(20))
    monkeypatch.setattr(sys, "stdin", io.StringIO(lines))
    assert main(["live", "--robot", "prototype", "--basis", "ky=3,ex=0", "--view", "0", "--json"]) == 0
    err = capsys.readouterr().err
    assert "tendoscope: live view at http://127.0.0.1:" in err and '"samples": 20' in err


def test_view_refuses_an_estimates_file_of_another_model(tmp_path, capsys):
    """Issue 19: the estimates file records gravity, the robot's digest and the basis fit
    settings; `view` without --recording redraws with them and refuses a mismatch with one
    line naming the field, the given and the recorded value; an old file without them still
    loads, with one warning."""
    pytest.importorskip("viser")
    from tendoscope.cli import main
    from tendoscope.experiment.estimates_file import read_estimates, robot_digest
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.robotfile import dump_robot, loads_robot
    from tendoscope.setups import preset, resolve_robot

    proto = preset("prototype")
    assert robot_digest(proto) == robot_digest(loads_robot(dump_robot(proto)))   # preset == its file
    lines = open(example_path("recording")).read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    rec = tmp_path / "rec.csv"
    rec.write_text("\n".join(lines[:head + 1 + 40]) + "\n")
    robot = example_path("identified")
    est = tmp_path / "est.csv"
    assert main(["estimate", str(rec), "--robot", robot, "--basis", "ky=1", "--gravity", "0,0.5,-9.81",
                 "--out", str(est)]) == 0
    meta = read_estimates(est)[0]
    assert meta["gravity"] == "0.0, 0.5, -9.81"
    assert meta["robot_sha256"] == robot_digest(resolve_robot(robot)) and meta["basis_fit"] == "none"
    capsys.readouterr()
    view = ["view", str(est), "--port", "0", "--duration", "0"]
    assert main(view + ["--robot", robot]) == 0                       # the recorded gravity, no --gravity
    for extra, field in ((["--robot", robot, "--gravity", "0,0,-9.81"], "gravity: got '0.0, 0.0, -9.81'"),
                         (["--robot", "prototype"], "robot_sha256: got "),
                         (["--robot", robot, "--basis", "ky=2"], "basis: got 'ky=2'")):
        assert main(view + extra) == 2
        last = capsys.readouterr().err.strip().splitlines()[-1]
        assert field in last and "expected the estimates file's" in last, last
    text = est.read_text()
    est.write_text(text.replace("# basis_fit: none", "# basis_fit: levels=6; reference_basis=ky=3"))
    assert main(view + ["--robot", robot]) == 2
    assert "basis_fit: got 'none', expected the estimates file's levels=6" in capsys.readouterr().err
    old = tmp_path / "old.csv"                                        # before issue 19: no such lines
    old.write_text("\n".join(s for s in text.splitlines()
                             if not s.startswith(("# gravity", "# robot_sha256", "# basis_fit"))) + "\n")
    assert main(["view", str(old), "--robot", robot, "--port", "0", "--duration", "0"]) == 0
    err = capsys.readouterr().err
    assert err.count("does not record gravity, robot_sha256, basis_fit") == 1, err
