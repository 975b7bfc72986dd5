"""Latency of `tendoscope live`: a recording replayed by `tendoscope replay` (a separate
process) through a pipe, estimated in this process by the same loop as the CLI.

    PYTHONPATH=src python benchmarks/bench_live.py [--quick] [--json]

Cases: the default one-tendon observer (prototype example, identified robot, ky=3,ex=0,
5 DoF) and the three-tendon observer (paper-3tendon, ky=2,kz=2,ex=0, 7 DoF) on a 35 s
three-tendon recording simulated once (cached in benchmarks/out/); each replayed at real
time (100 Hz), at 10x (1 kHz input) and at full speed. Figures: latency p50/p99/max
(arrival of a line -> estimate ready, us), and for the timed replays the lag behind the
replay's schedule at the end and at worst (a growing lag means falling behind), and the
throughput at full speed (samples/s). `--quick`: 5 s of each recording.

`--view`: the timed replays also with a view attached and a headless Chromium (playwright,
in its own process) showing it: `thread+browser` the in-process LiveView (redraw on a
thread of the estimator's process), `process+browser` LiveViewProcess (`live --view`: the
view in its own process); then also the frames drawn and dropped. `--cases 1`: only the
one-tendon case.
"""

import json
import os
import subprocess
import sys
import time
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def three_tendon_recording(path, duration=35.0):
    from tendoscope.experiment.recording import save_recording
    from tendoscope.experiment.synthetic import RandomPull, Sensors, simulate_experiment
    from tendoscope.setups import preset

    pulls = [RandomPull(seed=s, duration=duration, T_min=0.0, T_max=4.0, T_start=0.0) for s in (1, 2, 3)]
    rec, _ = simulate_experiment(preset("paper-3tendon"), lambda t: np.array([-p.tension(t) for p in pulls]),
                                 duration, Sensors(), np.random.default_rng(0), basis="ky=3,kz=3,ex=1",
                                 gravity=(0.0, 0.0, 0.0))
    save_recording(path, rec)


def shorten(src, dst, seconds):
    lines = open(src).read().splitlines()
    head = [i for i, s in enumerate(lines) if not s.startswith("#")][0]
    out = lines[:head + 1] + [s for s in lines[head + 1:] if float(s.split(",")[0]) <= seconds + 1e-9]
    open(dst, "w").write("\n".join(out) + "\n")


BROWSER = r"""
import shutil, sys
from playwright.sync_api import sync_playwright
exe = shutil.which("chromium") or "/usr/bin/chromium"
args = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--use-gl=swiftshader", "--enable-unsafe-swiftshader"]
with sync_playwright() as pw:
    b = pw.chromium.launch(executable_path=exe, args=args, timeout=60000)
    page = b.new_page(viewport={"width": 900, "height": 600})
    page.set_default_timeout(60000)
    page.goto(sys.argv[1])
    page.wait_for_selector("canvas")
    page.wait_for_function("() => document.body.innerText.includes('time [s]')")
    print("ready", flush=True)
    sys.stdin.read()   # until the benchmark closes the pipe
    b.close()
"""


def open_browser(url):
    """A headless Chromium showing ``url``, in its own process (its client work is not ours)."""
    proc = subprocess.Popen([sys.executable, "-c", BROWSER, url], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    line = proc.stdout.readline()
    if line.strip() != "ready":
        proc.kill()
        raise RuntimeError("the headless browser did not start")
    time.sleep(1.0)   # the scene's first messages
    return proc


def _proc_cpu(scene) -> float:
    """CPU time [s] of a view's own process (0 for none)."""
    proc = getattr(scene, "_proc", None)
    if proc is None or not proc.is_alive():
        return 0.0
    with open(f"/proc/{proc.pid}/stat") as fh:
        f = fh.read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def run_case(model, path, speed, view=None):
    from tendoscope.experiment.recording import read_table
    from tendoscope.live.engine import LiveEstimator, read_preamble
    from tendoscope.live.rows import Layout
    from tendoscope.live.transport import LineSource

    header = read_table(path)[1]
    live = LiveEstimator(model, layout=Layout.from_header(header, model.n_a), warn=lambda m: None)
    live.warmup()   # before the replay starts, as `tendoscope live` does before reading samples
    scene = browser = None
    if view:
        from tendoscope.view.scene import LiveView, LiveViewProcess

        scene = (LiveView if view.startswith("thread") else LiveViewProcess)(model, port=0)
        scene.attach(live)
        if view.endswith("browser"):
            browser = open_browser(scene.url)
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "src"))
    proc = subprocess.Popen([sys.executable, "-m", "tendoscope", "replay", path, "--speed", str(speed),
                             "--no-progress"], stdout=subprocess.PIPE, text=True, env=env, bufsize=1)
    src = LineSource(proc.stdout)
    read_preamble(src)
    cpu0, view_cpu0 = time.process_time(), _proc_cpu(scene)
    t_first = a_first = None
    lags = []
    while True:
        try:
            text, arrival = src.receive()
        except EOFError:
            break
        rec = live.handle(text, arrival)
        if rec is None:
            continue
        now = time.perf_counter()
        if t_first is None:
            t_first, a_first = rec["t"], arrival
        if speed > 0:
            lags.append(now - (a_first + (rec["t"] - t_first) / speed))
    proc.wait(timeout=60)
    cpu, view_cpu = time.process_time() - cpu0, _proc_cpu(scene) - view_cpu0
    s = live.stats.summary()
    out = {k: s[k] for k in ("samples", "skipped", "latency_p50_us", "latency_p99_us", "latency_max_us")}
    # CPU time of this process (estimator, and the redraw thread of an in-process view) and of
    # a view process, per sample: figures the machine's load does not change much
    out.update(cpu_us_per_sample=1e6 * cpu / max(s["samples"], 1),
               view_process_cpu_us_per_sample=1e6 * view_cpu / max(s["samples"], 1))
    if scene is not None:
        out.update(view=view, frames_drawn=scene.frames_drawn, frames_dropped=scene.frames_dropped)
        if browser is not None:
            browser.stdin.close()
            browser.wait(timeout=60)
        scene.close()
    if speed > 0:
        out["lag_end_ms"] = 1e3 * lags[-1]
        out["lag_max_ms"] = 1e3 * max(lags)
    else:
        out["throughput_hz"] = s["samples"] / s["wall_time_s"]
    return out


def main():
    quick = "--quick" in sys.argv
    from tendoscope.experiment.synthetic import example_path
    from tendoscope.model.gvs import GVSModel, Loads
    from tendoscope.setups import preset, resolve_robot

    os.makedirs(os.path.join(HERE, "out"), exist_ok=True)
    rec3 = os.path.join(HERE, "out", "paper-3tendon-35s.csv")
    if not os.path.exists(rec3):
        print("simulating the three-tendon recording (once)...", file=sys.stderr)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            three_tendon_recording(rec3)
    cases = [("prototype 1 tendon ky=3,ex=0 (5 DoF)", GVSModel(resolve_robot(example_path("identified")),
              "ky=3,ex=0", Loads(gravity=(0, 0, -9.81))), example_path("recording")),
             ("paper-3tendon ky=2,kz=2,ex=0 (7 DoF)", GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=0"), rec3)]
    if "--cases" in sys.argv:
        cases = cases[:int(sys.argv[sys.argv.index("--cases") + 1])]
    views = (None, "thread+browser", "process+browser") if "--view" in sys.argv else (None,)
    results = []
    for name, model, path in cases:
        if quick:
            short = os.path.join(HERE, "out", "quick-" + os.path.basename(path))
            shorten(path, short, 5.0)
            path = short
        for speed, view in [(sp, v) for sp in (1, 10, 0) for v in views if not (sp == 0 and v)]:
            r = run_case(model, path, speed, view)
            r.update(case=name, speed=speed)
            results.append(r)
            tag = f" view {view}" if view else ""
            print(f"{name:40s} speed {speed:>2}{tag}: {r['samples']} samples, p50 {r['latency_p50_us']:.0f} us, "
                  f"p99 {r['latency_p99_us']:.0f} us, max {r['latency_max_us']:.0f} us"
                  + (f", lag end {r['lag_end_ms']:.2f} ms, max {r['lag_max_ms']:.2f} ms" if speed else
                     f", throughput {r['throughput_hz']:.0f} samples/s")
                  + f", CPU {r['cpu_us_per_sample']:.0f} us/sample (view process "
                  f"{r['view_process_cpu_us_per_sample']:.0f})"
                  + (f", frames drawn {r['frames_drawn']}, dropped {r['frames_dropped']}" if view else ""),
                  file=sys.stderr)
    info = {"nproc": os.cpu_count(), "loadavg": os.getloadavg(), "results": results}
    if "--json" in sys.argv:
        print(json.dumps(info))


if __name__ == "__main__":
    main()
