"""``tendoscope sweep``: design-study sweeps (thin layer over :mod:`tendoscope.sweep`)."""

from __future__ import annotations

import argparse
import os

from tendoscope.cli.common import (
    add_progress_arguments,
    check_output_path,
    parse_int,
    print_json,
    progress_bar,
)
from tendoscope.errors import InputError
from tendoscope.model.measurement import TENDON_LENGTH_STD_M, TENDON_MODEL_ERROR_M

_DESC = """\
Run a design-study sweep: one plant-plus-estimator task per point of the specification's
[grid] (simulate the plant, sense it, run the estimator, compute the metrics), in this
process (--workers 1), on a local Dask cluster (--workers N) or on an existing Dask
cluster (--scheduler tcp://HOST:PORT). SPEC is a sweep specification (.toml; every key in
docs/sweeps.md) or 'example' for the shipped one (12 tasks, paper-3tendon rod).

Results: one row per task (its grid coordinates, mean/RMS/max tip error [m], convergence
time [s], observability margin, detectability, status counts, wall times [s]) streamed to
--out (.parquet or .csv) as tasks finish; the file is replaced atomically after every
batch, so it is always a complete table. A rerun with the same --out skips the tasks
already in it (keyed by a hash of each task's full settings): an interrupted sweep
resumes. A failed task is recorded with its error and the sweep goes on; the exit code is
then 1 (0 when every task is ok, 2 for a bad specification or option).
"""

_UNITS = """\
units and frames: SI (m, s, N, kg); tip errors are Euclidean distances in the spatial
frame between the estimated and the true (or mocap-measured) tip; the human-readable
table shows mm. Rod clamped at the origin, rest axis +x.
"""


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("sweep", help="design-study sweeps (serial or on Dask)", description=_DESC,
                       epilog=_UNITS, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC", help="sweep specification .toml, or 'example'")
    p.add_argument("--out", metavar="RESULTS", help="result table (.parquet needs pyarrow, or .csv); "
                   "without it nothing is written and nothing resumes")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", metavar="N",
                   help="worker processes: 1 = serial in this process (no Dask needed), N > 1 = "
                        "a Dask LocalCluster (default: the CPUs available, 1 without Dask)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of an existing Dask scheduler, e.g. tcp://10.0.0.1:8786 (plain tcp:// "
                        "has no authentication: a trusted network only)")
    p.add_argument("--dashboard", action="store_true",
                   help="serve the local cluster's Dask dashboard at http://127.0.0.1:8787 (default: none)")
    p.add_argument("--batch-size", metavar="N", help="tasks per batch (default: about 4 batches "
                   "per worker; tasks sharing a plant run are batched together)")
    p.add_argument("--retry-failed", action="store_true", help="rerun tasks recorded as failed in --out")
    p.add_argument("--plot", metavar="FILE.png", help="write a heatmap of --metric over --axes")
    p.add_argument("--metric", default="mean_tip_error_m",
                   help="metric of the heatmap (default mean_tip_error_m; e.g. max_tip_error_m, "
                        "convergence_time_s, observability_margin)")
    p.add_argument("--axes", metavar="X,Y",
                   help="two result columns for the heatmap: grid axes (e.g. mismatch.E, "
                        "sensors.load_cell_sigma) or observer_ndof, observer_family, n_tendons, plant_ndof "
                        "(default: observer_ndof,n_tendons if the grid varies the basis and the "
                        "tendons, else the first two grid axes)")
    p.add_argument("--max-tasks", metavar="N", help="largest grid accepted (default "
                   "100000, tendoscope.limits MAX_SWEEP_TASKS; checked before the grid is expanded)")
    p.add_argument("--sensors", metavar="LIST",
                   help="readings every task's observer fuses, as tendoscope estimate --sensors "
                        "(tendons, base-wrench, imu; overrides the spec's estimator.sensors, "
                        "which may also be a grid axis; default the spec's, else tendons)")
    p.add_argument("--tendon-std", metavar="M",
                   help="noise of the tendon readings against the model [m] every task's observer "
                        "assumes, > 0, as tendoscope estimate --tendon-std: ONE value for every task and "
                        "tendon (overrides the spec's estimator.tendon_std; to sweep it, make it a grid "
                        "axis in the spec: [grid] estimator.tendon_std = [3e-4, 2.5e-3]; default "
                        f"{TENDON_LENGTH_STD_M:g}, with {TENDON_MODEL_ERROR_M:g} model error for ekf/ukf)")
    p.add_argument("--wrench-inertia", action="store_true", default=None,
                   help="with base-wrench among the sensors: predict the base wrench [N, N m, base "
                        "frame] with the inertial terms, as tendoscope estimate --wrench-inertia "
                        "(overrides the spec's estimator.wrench_inertia; default quasi-static)")
    p.add_argument("--json", action="store_true", help="print one JSON object: summary and rows")
    add_progress_arguments(p)
    return p


def default_workers() -> int:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def plot_axes(spec, text):
    if text:
        parts = [s.strip() for s in text.split(",")]
        if len(parts) != 2 or not all(parts):
            raise InputError("axes", text, "two comma-separated result columns X,Y")
        return parts
    axes = list(spec.axes)
    if "estimator.basis" in axes and "plant.tendons" in axes:
        return ["observer_ndof", "n_tendons"]
    if len(axes) < 2:
        raise InputError("axes", None, "--axes X,Y (the grid has fewer than two axes)")
    return axes[:2]


def run(args) -> int:
    from tendoscope.fileio import check_distinct_outputs
    from tendoscope.sweep.engine import run_sweep
    from tendoscope.sweep.spec import example_spec_path, load_spec
    from tendoscope.sweep.store import table_format
    from tendoscope.sweep.task import format_coord

    max_tasks = None if args.max_tasks is None else parse_int("max_tasks", args.max_tasks, minimum=1)
    spec_path = example_spec_path() if args.spec == "example" else args.spec
    if args.out:
        check_output_path("out", args.out)
        table_format(args.out)
    check_output_path("plot", args.plot)
    check_distinct_outputs({"out": args.out, "plot": args.plot}, {"SPEC": spec_path})
    overrides = {}
    if args.sensors is not None:
        from tendoscope.estimation.sensors import parse_sensors

        overrides["estimator.sensors"] = ",".join(parse_sensors(args.sensors))
    if args.tendon_std is not None:
        from tendoscope.cli.common import parse_floats

        stds = parse_floats("tendon-std", args.tendon_std, unit="m")
        if len(stds) != 1 or not stds[0] > 0:
            raise InputError("tendon-std", args.tendon_std, "one noise > 0 [m] for every task (to sweep "
                             "it: [grid] estimator.tendon_std = [...] in the spec)")
        overrides["estimator.tendon_std"] = stds[0]
    if args.wrench_inertia:
        overrides["estimator.wrench_inertia"] = True
    spec = load_spec(spec_path, max_tasks, overrides)
    axes = plot_axes(spec, args.axes) if args.plot else None
    if args.plot:   # check the columns now, not after the run
        from tendoscope.sweep.spec import DERIVED
        from tendoscope.sweep.task import METRICS, TIMING

        known = set(METRICS) | set(TIMING) | set(DERIVED) | set(spec.axes)
        for field, col in (("metric", args.metric), ("axes", axes[0]), ("axes", axes[1])):
            if col not in known:
                raise InputError(field, col, "a result column: " + ", ".join(sorted(known)))
    workers = default_workers() if args.workers is None else parse_int("workers", args.workers, minimum=1)
    batch = None if args.batch_size is None else parse_int("batch_size", args.batch_size, minimum=1)
    bar = progress_bar(args, f"sweep {spec.name}")
    try:
        res = run_sweep(spec, args.out, workers=workers, scheduler=args.scheduler, progress=bar,
                        retry_failed=args.retry_failed, batch_size=batch, dashboard=args.dashboard)
    finally:
        if bar is not None:
            bar.close()
    if args.plot:
        from tendoscope.plots.sweep import plot_heatmap

        order = {k: [format_coord(k, v) for v in vals] for k, vals in spec.axes.items()}
        plot_heatmap(res.rows, args.plot, args.metric, axes[0], axes[1],
                     title=f"{spec.name}: {args.metric} (mean over the other axes)", order=order)
    s = res.summary()
    if args.json:
        print_json({**s, "rows": [{k: v for k, v in r.items() if not k.startswith("_")} for r in res.rows]})
    else:
        print(format_rows(spec, res.rows))
        print(f"{s['tasks']} tasks: {s['ran']} run, {s['skipped']} already in {args.out}, "
              f"{s['failed']} failed; engine {s['engine']} ({s['workers']} worker(s), {s['batches']} "
              f"batches); wall time {s['wall_time_s']:.1f} s, task compute {s['task_compute_s']:.1f} s")
        if args.out:
            print(f"results written to {args.out}")
        if args.plot:
            print(f"heatmap written to {args.plot}")
    return 0 if s["failed"] == 0 else 1


def format_rows(spec, rows) -> str:
    """The human-readable result table (errors in mm)."""
    axes = list(spec.axes)
    head = axes + ["DoF", "tendons", "mean [mm]", "max [mm]", "conv [s]", "PBH margin", "status"]
    out = [head]

    def f(v, scale=1.0, fmt="{:.3g}"):
        return "-" if v is None else fmt.format(v * scale)

    for r in rows:
        st = r.get("status", "?")
        if st != "ok":
            st = f"failed: {r.get('error', '')}"[:70]
        elif r.get("observable") is False:
            st = "ok (not observable" + ("" if r.get("detectable") else ", not detectable") + ")"
        out.append([str(r.get(a, "")) for a in axes] + [
            f(r.get("observer_ndof"), fmt="{:.0f}"), f(r.get("n_tendons"), fmt="{:.0f}"),
            f(r.get("mean_tip_error_m"), 1e3, "{:.2f}"), f(r.get("max_tip_error_m"), 1e3, "{:.2f}"),
            f(r.get("convergence_time_s"), fmt="{:.2f}") if r.get("status") == "ok" and
            r.get("convergence_time_s") is not None else ("no" if r.get("status") == "ok" else "-"),
            f(r.get("observability_margin"), fmt="{:.1e}"), st])
    w = [max(len(row[i]) for row in out) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w[i]) for i, c in enumerate(row)).rstrip() for row in out)
