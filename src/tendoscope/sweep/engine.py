"""Running a sweep: serially, on a Dask ``LocalCluster``, or on an existing Dask cluster.

:func:`run_sweep` expands the specification into tasks, drops those whose key is already
in the result table (a rerun resumes an interrupted sweep; ``retry_failed`` reruns the
failed ones), groups the rest into batches (:func:`make_batches`: tasks that share a plant
run go to the same batch, so it is simulated once), and runs the batches:

- ``workers=1`` and no ``scheduler``: in this process, in order (Dask is not needed);
- ``workers=N``: a ``distributed.LocalCluster`` of ``N`` single-threaded worker processes;
- ``scheduler="tcp://HOST:PORT"``: the workers of an existing cluster (``dask scheduler`` +
  ``dask worker``; each worker needs tendoscope installed). Nothing else changes.

Security: the local cluster listens on loopback only and speaks TLS with a certificate made
for this run (:func:`local_security`), so other users of the machine cannot submit code to
it; it serves no dashboard unless asked (``dashboard=True``, loopback only). An existing
cluster given by ``scheduler`` is used as it is: a plain ``tcp://`` Dask scheduler runs any
code anyone who can reach it sends, so keep it on a trusted network (or start it with
Dask's TLS options and pass a ``tls://`` address with a Dask configuration that holds
the certificates).

On Dask every plant run is its own task (:func:`~tendoscope.sweep.task.run_plant`), run
once and handed to the batches that need it, so batches can be small (load balance) without
repeating plants. Every batch returns one row per task (a task that raises is recorded as failed, see
:mod:`tendoscope.sweep.task`); the result table is rewritten atomically after every
finished batch. A batch lost with its worker is recorded as failed tasks, never stops the
sweep. Rows of the same task are identical whatever the engine (apart from the timing
columns :data:`~tendoscope.sweep.task.TIMING`): every task is seeded by its own settings.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from tendoscope.errors import InputError
from tendoscope.sweep.spec import SweepSpec
from tendoscope.sweep.store import ResultTable
from tendoscope.sweep.task import failed_row, format_coord, plant_key, run_batch, run_plant

BATCHES_PER_WORKER = 4
"""Default batching: about this many batches per worker slot (load balance vs. caching)."""


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the spec, the rows of the spec's tasks (grid order), the
    number of tasks run / skipped (already in the table) / failed, and the wall time [s]."""

    spec: SweepSpec
    rows: list
    ran: int
    skipped: int
    failed: int
    wall_time: float
    engine: str
    workers: int
    batches: int
    out: str | None = None
    extra: dict = field(default_factory=dict)

    def summary(self) -> dict:
        ok = [r for r in self.rows if r.get("status") == "ok"]
        compute = sum(r["wall_time_s"] for r in self.rows if r.get("_ran") and r.get("wall_time_s") is not None)
        return {"name": self.spec.name, "tasks": len(self.rows), "ran": self.ran, "skipped": self.skipped,
                "failed": sum(r.get("status") != "ok" for r in self.rows), "ok": len(ok),
                "engine": self.engine, "workers": self.workers, "batches": self.batches,
                "wall_time_s": self.wall_time, "task_compute_s": compute,
                "axes": {k: [str(v) for v in vals] for k, vals in self.spec.axes.items()},
                "out": self.out, "units": "SI (m, s, N, kg)"}


def make_batches(tasks: list[dict], slots: int, batch_size: int | None = None) -> list[list[dict]]:
    """Tasks grouped by plant run, each group cut into batches of at most ``batch_size``
    (default: about :data:`BATCHES_PER_WORKER` batches per slot), larger groups first."""
    if not tasks:
        return []
    size = batch_size or max(1, math.ceil(len(tasks) / (BATCHES_PER_WORKER * max(1, slots))))
    groups: dict[str, list] = {}
    for t in tasks:
        groups.setdefault(plant_key(t["settings"]), []).append(t)
    out = []
    for g in sorted(groups.values(), key=len, reverse=True):
        out += [g[i:i + size] for i in range(0, len(g), size)]
    return out


DASHBOARD_ADDRESS = "127.0.0.1:8787"
"""Where the local cluster's dashboard listens with ``dashboard=True`` (loopback only)."""


def local_security():
    """A :class:`distributed.security.Security` with a fresh self-signed certificate
    (``Security.temporary()``, kept in memory only): the local cluster's scheduler and
    workers speak TLS and require this certificate of every peer, so another local user
    cannot connect to them or submit code (Dask over plain TCP accepts anyone who can reach
    the port). Needs the ``cryptography`` package (extra ``sweep``)."""
    try:
        from distributed.security import Security

        return Security.temporary()
    except ImportError:
        raise InputError("workers", "cryptography not installed",
                         "--workers 1, or pip install 'tendoscope[sweep]' (the local Dask cluster "
                         "needs TLS, from the cryptography package)") from None


def _client(workers: int, scheduler: str | None, dashboard: bool = False):
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("workers" if scheduler is None else "scheduler", scheduler or workers,
                         "--workers 1 (Dask is not installed; pip install 'tendoscope[sweep]')") from None
    if scheduler is not None:
        return Client(scheduler, timeout="20s"), None
    import logging

    import dask

    sec = local_security()
    # the scheduler's HTTP server always starts: without --dashboard it gets a random
    # loopback port and no routes at all (no dashboard, no /json or /metrics views)
    cfg = {} if dashboard else {"distributed.scheduler.http.routes": []}
    with dask.config.set(cfg):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, protocol="tls://",
                               security=sec, host="127.0.0.1",
                               dashboard_address=DASHBOARD_ADDRESS if dashboard else "127.0.0.1:0",
                               silence_logs=logging.CRITICAL)
    return Client(cluster, security=sec), cluster


def run_sweep(spec: SweepSpec, out=None, workers: int = 1, scheduler: str | None = None,
              progress=None, retry_failed: bool = False, batch_size: int | None = None,
              on_batch=None, dashboard: bool = False) -> SweepResult:
    """Run ``spec`` (see the module docstring), streaming rows to ``out`` (``.parquet`` or
    ``.csv``; ``None``: no file). ``progress(fraction)`` after every batch; ``on_batch(rows)``
    too (tests); ``dashboard``: serve the local cluster's dashboard at
    :data:`DASHBOARD_ADDRESS`. Returns a :class:`SweepResult`."""
    if int(workers) < 1:
        raise InputError("workers", workers, "an integer >= 1")
    if batch_size is not None and int(batch_size) < 1:
        raise InputError("batch_size", batch_size, "an integer >= 1")
    t0 = time.perf_counter()
    table = ResultTable(out)
    tasks = spec.tasks()
    done = {k for k, r in table.rows.items() if not (retry_failed and r.get("status") != "ok")}
    todo = [t for t in tasks if t["key"] not in done]
    ran_keys = set()
    serial = scheduler is None and workers == 1
    engine = "serial" if serial else ("scheduler " + scheduler if scheduler else "LocalCluster")
    n_done = len(tasks) - len(todo)

    def finished(rows):
        nonlocal n_done
        table.add(rows)
        table.flush()
        ran_keys.update(r["key"] for r in rows)
        n_done += len(rows)
        if progress is not None:
            progress(n_done / max(1, len(tasks)))
        if on_batch is not None:
            on_batch(rows)

    if progress is not None:
        progress(n_done / max(1, len(tasks)))
    n_workers = workers
    batches = []
    if serial:
        batches = make_batches(todo, 1, batch_size)
        for b in batches:
            finished(run_batch(b))
    elif todo:
        client, cluster = _client(workers, scheduler, dashboard)
        try:
            from distributed import as_completed

            n_workers = max(1, sum(client.nthreads().values()))
            batches = make_batches(todo, n_workers, batch_size)
            # every plant once, on some worker; its batches start when it is done
            plants = {}
            for b in batches:
                pk = plant_key(b[0]["settings"])
                if pk not in plants:
                    plants[pk] = client.submit(run_plant, b[0], pure=False)
            futures = [client.submit(run_batch, b, plants[plant_key(b[0]["settings"])], pure=False)
                       for b in batches]
            which = {f.key: b for f, b in zip(futures, batches, strict=True)}
            for fut in as_completed(futures):
                try:
                    rows = fut.result()
                except Exception as e:  # noqa: BLE001  (worker lost, ...: record, go on)
                    rows = [failed_row(t, f"{type(e).__name__}: {e}") for t in which[fut.key]]
                finished(rows)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    rows = []
    for t in tasks:
        r = dict(table.rows[t["key"]])
        r.update({k: format_coord(k, v) for k, v in t["coords"].items()})   # typed as in a fresh row
        r["_ran"] = t["key"] in ran_keys
        rows.append(r)
    failed = sum(r.get("status") != "ok" for r in rows if r["_ran"])
    return SweepResult(spec, rows, len(ran_keys), len(tasks) - len(todo), failed,
                       time.perf_counter() - t0, engine, n_workers, len(batches),
                       None if out is None else str(out))
