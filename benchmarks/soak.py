"""Soak benchmark: a long run of 1 kHz readings through ``SDREObserver.update()`` (not a test).

    python benchmarks/soak.py [--duration 3600] [--rate 1000] [--chunk 10] [--json FILE]

The plant is the 7-DoF three-tendon model of the paper's Fig. 3 (``paper-3tendon``, basis
``ky=2,kz=2,ex=0``, gravity ``(0, 0, -9.81)``) under the three-tendon circle input (7 N,
5 rad/s), simulated with the stiff integrator in chunks of ``--chunk`` seconds (so memory
stays bounded however long the run) and sampled at ``--rate``. The observer (paper
weights) gets the plant's tendon length changes and forces one sample at a time, and every
``--event-every`` seconds one disturbance, in turn:

- ``dropout``: 50 ms of samples are not delivered;
- ``spike``: one sample with ``y_a`` off by 5 mm and the forces by 20 N;
- ``out_of_order``: one sample delivered again 2 ms late (time going backwards; the
  observer must refuse it with ``InputError`` and go on unchanged).

Reported (stdout JSON, progress on stderr): RSS [MB] over time, the ``update()`` time
distribution (p50, p99, p99.9, max [us]), NaN/non-finite estimate count, statuses, the tip
error against the plant per minute (drift), and for each kind of event the largest error
after it and the time to recover (error back below twice the pre-event median, sustained
for 0.1 s).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from array import array

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "src"))

from tendoscope.errors import InputError  # noqa: E402
from tendoscope.estimation.sdre import SDREObserver  # noqa: E402
from tendoscope.model.gvs import GVSModel, Loads  # noqa: E402
from tendoscope.setups import preset  # noqa: E402
from tendoscope.simulation.inputs import Waveform  # noqa: E402
from tendoscope.simulation.simulate import simulate  # noqa: E402
from tendoscope.simulation.statics import solve_statics  # noqa: E402

EVENTS = ("dropout", "spike", "out_of_order")
DROPOUT_S = 0.05
SPIKE_Y = 5e-3      # m
SPIKE_U = 20.0      # N
LATE_S = 2e-3


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=3600.0, help="simulated seconds (default one hour)")
    ap.add_argument("--rate", type=float, default=1000.0, help="sample rate [Hz] (default 1000)")
    ap.add_argument("--chunk", type=float, default=10.0, help="plant simulation chunk [s]")
    ap.add_argument("--event-every", type=float, default=7.0, help="seconds between disturbances")
    ap.add_argument("--json", metavar="FILE", help="also write the report here")
    a = ap.parse_args(argv)

    model = GVSModel(preset("paper-3tendon"), "ky=2,kz=2,ex=0", Loads(gravity=(0, 0, -9.81)))
    wave = Waveform("circle", 3)
    q0 = solve_statics(model, np.zeros(3)).q
    x = np.r_[q0, 0 * q0]
    obs = SDREObserver(model)
    obs.warmup()
    dt = 1.0 / a.rate
    upd_us = array("d")    # 8 bytes per sample: the soak's own memory stays small
    err_t = array("d")
    err = array("d")
    rss = [(0.0, rss_mb())]
    statuses: dict[str, int] = {}
    nonfinite = 0
    rejected = 0
    events: list[tuple[float, str]] = []
    next_event, ev_i = a.event_every, 0
    drop_until = -1.0
    t_chunk = 0.0
    wall0 = time.perf_counter()
    sim_wall = 0.0
    while t_chunk < a.duration - 1e-9:
        T = min(a.chunk, a.duration - t_chunk)
        s0 = time.perf_counter()
        t_off = t_chunk
        sim = simulate(model, T, u_a=lambda t, o=t_off: wave(t + o), x0=x, dt_out=dt)
        sim_wall += time.perf_counter() - s0
        x = np.r_[sim.q[-1], sim.qdot[-1]]
        first = 0 if t_chunk == 0 else 1   # the chunk's first sample is the previous chunk's last
        for k in range(first, len(sim.t)):
            t = t_chunk + sim.t[k]
            y, u = sim.y_a[k].copy(), sim.u_a[k].copy()
            if t < drop_until:
                continue
            if t >= next_event:
                kind = EVENTS[ev_i % len(EVENTS)]
                ev_i += 1
                next_event += a.event_every
                events.append((t, kind))
                if kind == "dropout":
                    drop_until = t + DROPOUT_S
                    continue
                if kind == "spike":
                    y += SPIKE_Y
                    u -= SPIKE_U
                if kind == "out_of_order" and obs.t is not None:
                    try:
                        obs.update(obs.t - LATE_S, y, u)
                    except InputError:
                        rejected += 1
            c0 = time.perf_counter()
            e = obs.update(t, y, u)
            upd_us.append(1e6 * (time.perf_counter() - c0))
            statuses[e.status] = statuses.get(e.status, 0) + 1
            if not (np.all(np.isfinite(e.q)) and np.all(np.isfinite(e.qdot))):
                nonfinite += 1
            if k % 10 == 0:   # tip error at 100 Hz (the tip costs one kinematics call)
                err_t.append(t)
                err.append(float(np.linalg.norm(model.tip(e.q)[0] - sim.tip[k])))
        t_chunk += T
        rss.append((t_chunk, rss_mb()))
        el = time.perf_counter() - wall0
        print(f"\rsoak {t_chunk:8.1f} / {a.duration:g} s simulated, {el:7.1f} s wall, RSS {rss[-1][1]:.1f} MB, "
              f"median update {np.median(np.frombuffer(upd_us)):.0f} us", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    err_t_a, err_a = np.array(err_t), np.array(err)
    u = np.frombuffer(upd_us)
    per_min = []
    for m0 in np.arange(0.0, a.duration, 60.0):
        sel = (err_t_a >= m0) & (err_t_a < m0 + 60.0) & (err_t_a > 5.0)
        if np.any(sel):
            per_min.append({"minute": int(m0 // 60), "mean_tip_error_mm": 1e3 * float(np.mean(err_a[sel])),
                            "max_tip_error_mm": 1e3 * float(np.max(err_a[sel]))})
    rec = {k: [] for k in EVENTS}
    for te, kind in events:
        pre = err_a[(err_t_a > te - 1.0) & (err_t_a < te)]
        base = float(np.median(pre)) if pre.size else float("nan")
        post_sel = (err_t_a >= te) & (err_t_a < te + min(a.event_every, 5.0))
        pt, pe = err_t_a[post_sel], err_a[post_sel]
        thr = max(2 * base, 1e-4)
        ok = pe <= thr
        rt = None
        for i in range(len(pe)):
            w = (pt >= pt[i]) & (pt < pt[i] + 0.1)
            if np.all(ok[w]) and pt[i] + 0.1 <= pt[-1]:
                rt = float(pt[i] - te)
                break
        rec[kind].append({"t": te, "pre_median_mm": 1e3 * base, "max_after_mm": 1e3 * float(pe.max()) if pe.size else None,
                          "recovery_s": rt})
    summary = {}
    for kind, lst in rec.items():
        rts = [r["recovery_s"] for r in lst if r["recovery_s"] is not None]
        summary[kind] = {"events": len(lst), "recovered": len(rts),
                         "recovery_s_median": float(np.median(rts)) if rts else None,
                         "recovery_s_max": float(np.max(rts)) if rts else None,
                         "max_error_after_mm": max((r["max_after_mm"] or 0) for r in lst) if lst else None}
    out = {
        "duration_s": a.duration, "rate_hz": a.rate, "updates": int(u.size),
        "wall_s": time.perf_counter() - wall0, "plant_sim_wall_s": sim_wall,
        "update_us": {"p50": float(np.percentile(u, 50)), "p99": float(np.percentile(u, 99)),
                      "p99.9": float(np.percentile(u, 99.9)), "max": float(u.max()), "mean": float(u.mean())},
        "real_time_ok_fraction": float(np.mean(u < 1e6 / a.rate)),
        "nonfinite_estimates": nonfinite, "statuses": statuses, "out_of_order_rejected": rejected,
        "rss_mb": {"start": rss[0][1], "end": rss[-1][1], "max": max(r for _, r in rss),
                   "samples": [(round(t, 1), round(r, 1)) for t, r in rss[:: max(1, len(rss) // 20)]]},
        "tip_error_per_minute": per_min,
        "events": summary,
        "load_average": os.getloadavg()[0],
    }
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        with open(a.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
