"""Sweep engine figures: `tendoscope sweep example` serial vs a 2-worker LocalCluster,
parallel efficiency, per-task overhead, and a projection of the documented study
(docs/sweeps.md, result tables docs/sweeps/*.csv) onto a 64-core cluster.

    PYTHONPATH=src python benchmarks/bench_sweep.py [--repeat 2] [--cores 64] [--spec FILE]

Each run is a fresh `python -m tendoscope sweep example --json` process (interpreter,
imports, numba cache load and, for Dask, the cluster start all included), the wall time
measured from outside. Per-task compute is the tasks' own ``wall_time_s``.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_example(workers: int, spec: str = "example") -> tuple[float, dict]:
    env = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "src")}
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "tendoscope", "sweep", spec, "--workers", str(workers),
                          "--json", "--no-progress"], env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, json.loads(out.stdout)


def startup() -> float:
    env = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "src")}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import tendoscope.sweep.engine, tendoscope.sweep.task, "
                    "tendoscope.model.gvs"], env=env, check=True)
    return time.perf_counter() - t0


def _noop(i):
    return i


def cluster_costs(workers: int, n_null: int = 400) -> dict:
    """LocalCluster start [s], scheduling cost per (null) task [s] on it, and shutdown [s]."""
    from distributed import Client, LocalCluster, wait

    t0 = time.perf_counter()
    c = LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None, host="127.0.0.1")
    cl = Client(c)
    cl.wait_for_workers(workers)
    start = time.perf_counter() - t0
    wait(cl.map(_noop, range(10), pure=False))
    t1 = time.perf_counter()
    wait(cl.map(_noop, range(n_null), pure=False))
    per_task = (time.perf_counter() - t1) * workers / n_null
    t2 = time.perf_counter()
    cl.close()
    c.close()
    return {"start_s": start, "scheduling_per_task_s": per_task, "shutdown_s": time.perf_counter() - t2}


def projection(cores: int, overhead: float, warmup: float) -> dict:
    """Projected wall time of the documented study on ``cores`` workers, from the measured
    per-task times: batches of tasks sharing a plant (the engine's batching), longest
    processing time first onto the cores, each task costing its measured CPU time (the
    machine is shared: CPU time is what a task costs on a core of its own) plus the
    measured per-task scheduling ``overhead`` [s]; the first task of every worker in the
    tables paid the worker's ``warmup`` [s] (imports, numba cache load), which on the
    cluster is paid once per worker, in parallel: it is taken off those tasks and added
    once to the wall time."""
    from tendoscope.sweep.engine import BATCHES_PER_WORKER
    from tendoscope.sweep.store import read_table

    total, tasks, per_spec = 0.0, 0, {}
    batches = []
    for path in sorted(glob.glob(os.path.join(ROOT, "docs", "sweeps", "*.csv"))):
        rows = read_table(path)
        seen = set()
        for r in rows:
            if r["worker"] not in seen:
                seen.add(r["worker"])
                r["cpu_time_s"] = max(r["cpu_time_s"] - warmup, 0.0)
        w = [r["cpu_time_s"] for r in rows]
        groups: dict = {}
        for r in rows:
            groups.setdefault(r["plant.tendons"] if "plant.tendons" in r else "-", []).append(r)
        size = max(1, math.ceil(len(rows) / (BATCHES_PER_WORKER * cores)))
        for g in groups.values():
            for i in range(0, len(g), size):
                batches.append(sum(r["cpu_time_s"] + overhead for r in g[i:i + size]))
        per_spec[os.path.basename(path)] = {"tasks": len(rows), "task_s_sum": sum(w),
                                            "task_s_max": max(w)}
        total += sum(w)
        tasks += len(rows)
    load = [0.0] * cores
    for b in sorted(batches, reverse=True):
        k = load.index(min(load))
        load[k] += b
    return {"tasks": tasks, "task_compute_s": total, "per_spec": per_spec, "batches": len(batches),
            "makespan_s": max(load), "cores": cores, "overhead_per_task_s": overhead, "warmup_s": warmup}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cores", type=int, default=64)
    ap.add_argument("--spec", default="example", help="spec to time (default: the shipped example)")
    a = ap.parse_args()
    cc = min((cluster_costs(2) for _ in range(a.repeat)), key=lambda d: d["start_s"])
    res = {"startup_s": min(startup() for _ in range(a.repeat)),
           "cluster_start_2_workers_s": cc["start_s"], "cluster_shutdown_s": cc["shutdown_s"],
           "scheduling_per_task_s": cc["scheduling_per_task_s"]}
    for w in (1, 2):  # noqa: B007
        runs = [run_example(w, a.spec) for _ in range(a.repeat)]
        wall, js = min(runs, key=lambda r: r[0])
        rows = js["rows"]
        comp = [r["wall_time_s"] for r in rows]
        cpu = [r["cpu_time_s"] for r in rows]
        by_worker: dict = {}
        for r in rows:
            by_worker.setdefault(r["worker"], []).append(r["wall_time_s"])
        res[f"workers_{w}"] = {"wall_s": wall, "all_walls_s": [r[0] for r in runs],
                               "task_compute_s": sum(comp), "task_cpu_s": sum(cpu), "tasks": len(rows),
                               "task_s_median": sorted(comp)[len(comp) // 2],
                               "first_task_per_worker_s": [v[0] for v in by_worker.values()],
                               "workers_seen": len(by_worker),
                               "_firsts": [next(r for r in rows if r["worker"] == k) for k in by_worker]}
    w1, w2 = res["workers_1"]["wall_s"], res["workers_2"]["wall_s"]
    res["speedup"] = w1 / w2
    res["parallel_efficiency"] = w1 / (2 * w2)
    res["load_average_1min"] = os.getloadavg()[0]
    n = res["workers_2"]["tasks"]
    # warm-up of a worker: its first task minus that task's plant run minus a typical task
    res["workers_1"].pop("_firsts")
    firsts = res["workers_2"].pop("_firsts")
    warm = max(0.0, sum(f["wall_time_s"] - f["plant_time_s"] for f in firsts) / len(firsts)
               - res["workers_2"]["task_s_median"])
    res["worker_warmup_s"] = warm
    # what is left of 2 x wall after the main process start, the cluster start and shutdown
    # and the tasks (warm-up included): scheduling, result transfer and idle workers
    fixed = res["startup_s"] + res["cluster_start_2_workers_s"] + res["cluster_shutdown_s"]
    rest = 2 * w2 - 2 * fixed - res["workers_2"]["task_compute_s"]
    res["idle_and_scheduling_per_task_2_workers_s"] = rest / n
    res["projection"] = projection(a.cores, res["scheduling_per_task_s"], warm)
    p = res["projection"]
    # an existing cluster: no cluster start or shutdown, only this process and the warm-up
    p["projected_wall_s"] = p["makespan_s"] + res["startup_s"] + warm
    p["projected_efficiency"] = p["task_compute_s"] / (a.cores * p["projected_wall_s"])
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
