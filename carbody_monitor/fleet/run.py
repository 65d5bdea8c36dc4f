"""``carbody-monitor fleet analyze ARCHIVE --out STORE``: every bag of an archive analysed on Dask, into Parquet.

The unit of work is one bag (:func:`analyze_one`: the offline analysis of ``carbody-monitor analyze``,
one row per monitored item, or one row naming the error of a bag that cannot be read). Dask's
distributed scheduler runs them: an in-process ``LocalCluster`` by default (worker *processes*: the
analysis is numpy/scipy and Python, so threads would share the GIL), or a running cluster given by
``--scheduler tcp://HOST:8786`` whose workers have carbody_monitor installed and see the archive at
the same path. ``--scheduler serial`` runs the same function in this process (the reference the
tests compare with).

The rows go to the store (:mod:`carbody_monitor.fleet.store`), one Parquet part per run, new bags only.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from carbody_monitor.bag.discover import find_bags
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.fleet.rows import analyze_many, analyze_one
from carbody_monitor.fleet.store import stored_bags, write_part

SCHEDULER_TIMEOUT_S = 10.0  #: a scheduler address that does not answer within this is an error
WORKER_START_METHOD = "forkserver"  #: how the local cluster starts its worker processes (see _start_forkserver)
#: what the fork server imports once for every worker: distributed and the analysis (the rows and their bag's
#: analysis, which the rows import at their first bag: 0.3 s of each worker's first task else)
PRELOAD = ["distributed", "carbody_monitor.fleet.rows", "carbody_monitor.offline.analyze"]
PRE_SPAWN = "distributed.nanny.pre-spawn-environ"  #: Dask's key of the environment a worker process starts with
#: glibc's malloc thresholds in the workers (see worker_settings): the ceiling of glibc's dynamic mmap threshold on
#: 64-bit (32 MiB), and twice it for the trim threshold, as that dynamic rule sets it
MMAP_THRESHOLD = 32 << 20
#: the environment the workers start with (see worker_settings)
WORKER_ENVIRONMENT: dict[str, int] = {
    "MALLOC_MMAP_THRESHOLD_": MMAP_THRESHOLD, "MALLOC_TRIM_THRESHOLD_": 2 * MMAP_THRESHOLD,
    "OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1,
}
#: the periodic callbacks of the local cluster's event loops, less often than Dask's defaults (see worker_settings)
EVENT_LOOP_INTERVALS = {
    "distributed.admin.tick.interval": "1s",  # Dask's 20 ms: a health check that only logs a loop blocked > 3 s
    "distributed.admin.system-monitor.interval": "2s",  # 500 ms: psutil samples for the dashboard, which is off
    "distributed.worker.memory.monitor-interval": "500ms",  # 100 ms: the spill, pause and terminate checks
}


@dataclasses.dataclass(frozen=True)
class FleetRun:
    bags_found: int
    bags_new: int
    rows: int
    errors: list[dict[str, str]]
    part: str | None
    seconds: float
    scheduler: str

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def worker_settings() -> dict[str, Any]:
    """The Dask settings of the local cluster's workers.

    - The workers' statistical profiler (a thread sampling every 10 ms) is off: it holds the GIL of a
      Python-heavy task for nothing here.
    - glibc's malloc thresholds fixed (mallopt(3)): mmap 32 MiB, trim 64 MiB. A worker runs its tasks in a thread,
      not its main thread, and glibc gives that thread an arena of its own, whose memory went back to the system
      at the end of every bag and was faulted in again at the next: without any threshold set, one worker took
      408,000–413,000 page faults for the 280 bags of ``bench_fleet`` (1,460 a bag) and 7.6–9.3 s of CPU, against
      17,000 faults and 5.8–6.6 s in the serial process (a thread of a plain process does the same: 141,000 to
      147,000 faults for 100 bags against 6,000–10,000 in its main thread). A trim threshold alone (Dask's own is
      64 kB, so that workers give memory back) turns the dynamic mmap threshold off at 128 KiB, and every array
      over that (a PSD's segments) is mapped afresh: 461,000 faults with 64 MiB; with 64 kB a bag took 1.5x its
      CPU in one process. Both set, at the values glibc's dynamic rule reaches: 11,000–13,500 faults and 6.8–7.2 s
      (2026-12-25, the worker's own counts). The cost: a worker keeps up to 64 MiB freed at the top of a heap
      instead of returning it, and its arrays up to 32 MiB come from its heaps.
    - The event loops' periodic callbacks less often (:data:`EVENT_LOOP_INTERVALS`). A worker's event loop and
      its task run in two threads, and the loop wakes at every callback, taking the GIL from the task. At Dask's
      defaults (mostly the 20 ms tick), the loop's thread used 0.20–0.23 s of an 8 s task and the task's thread
      7.81–7.83 s; with these, 0.03–0.05 s and 7.95–7.96 s. Idle for 10 s, a worker used 0.23–0.29 s and this
      process (scheduler and nannies) 0.35–0.44 s; with these, 0.04–0.05 s and 0.08–0.10 s (2026-12-25).
    - The numerical libraries run one thread a worker (Dask's defaults, declared here because the fork server
      takes them from us: see :func:`_start_forkserver`).
    """
    return {"distributed.worker.profile.enabled": False, **EVENT_LOOP_INTERVALS,
            **{f"{PRE_SPAWN}.{k}": v for k, v in WORKER_ENVIRONMENT.items()},
            "distributed.worker.multiprocessing-method": WORKER_START_METHOD}


def worker_environment() -> dict[str, str]:
    """The environment variables the workers are given (:data:`WORKER_ENVIRONMENT`, as strings)."""
    return {k: str(v) for k, v in WORKER_ENVIRONMENT.items()}


def _start_forkserver() -> None:
    """Start the server the local workers are forked from (``forkserver``) before this process imports Dask.

    The server imports distributed and the analysis once (spawned workers each imported it again at their first
    bag, and a spawned cluster took 0.25 s to close against 0.03 s). Started here, it does so (about 1 s) while
    this process imports Dask and starts the scheduler, not after them: Dask would start it at its first worker.
    A forked worker has the server's environment, not the one the nanny sets before it starts a worker, so the
    server is given the workers' environment here. Dask's own preload list, set at its first use of the context,
    does not change a server that is running. :func:`analyze_fleet` starts it before it reads the store."""
    if WORKER_START_METHOD != "forkserver":
        return
    import multiprocessing
    from multiprocessing import forkserver

    os.environ.update(worker_environment())
    multiprocessing.get_context("forkserver").set_forkserver_preload(PRELOAD)
    forkserver.ensure_running()


def task_sizes(bags: int, workers: int) -> list[int]:
    """Bags per task, in the order they are given out: a quarter of each worker's share of the bags left, down to
    one bag at the end. Large first tasks make the scheduler's round trip per task negligible (32 tasks for
    280 bags on 2 workers); small last ones let the workers end together. Tasks of an eighth of a worker's share
    throughout (18 bags, 0.7 s) left one of two workers idle for up to 0.4 s at the end of ``bench_fleet``."""
    sizes, left = [], bags
    while left > 0:
        sizes.append(max(1, math.ceil(left / (4 * workers))))
        left -= sizes[-1]
    return sizes


def local_cluster(workers: int) -> Any:
    """The local cluster of ``workers`` worker processes of one thread each, no dashboard, its logs errors only;
    started inside ``dask.config.set(worker_settings())``, after :func:`_start_forkserver`, as :func:`analyze_fleet`
    starts it (the tests and ``bench_fleet`` start theirs here too)."""
    from dask.distributed import LocalCluster

    return LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    )


def _run(
    paths: list[str], root: str, scheduler: str, workers: int, progress: Callable[[int, int, str], None],
    config: str | None = None,
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    if scheduler == "serial":
        for i, p in enumerate(paths):
            rows.extend(analyze_one(p, root, None, config))
            progress(i + 1, len(paths), p)
        return rows
    import dask
    from dask.distributed import Client, as_completed

    with dask.config.set(worker_settings()):
        cluster = None
        if scheduler == "local":
            cluster = local_cluster(workers)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                raise CarbodyMonitorError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or workers)
            chunks, i = [], 0
            for size in task_sizes(len(paths), n_workers):
                chunks.append(paths[i : i + size])
                i += size
            futures = client.map(analyze_many, chunks, root=root, config=config, pure=False)
            index = {f.key: c for f, c in zip(futures, chunks, strict=True)}
            done = 0
            for fut in as_completed(futures):
                rows.extend(fut.result())
                done += len(index[fut.key])
                progress(done, len(paths), index[fut.key][-1])
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    return rows


def analyze_fleet(
    archive: str | Path,
    store: str | Path,
    scheduler: str = "local",
    workers: int = 2,
    progress: Callable[[int, int, str], None] | None = None,
    config: str | None = None,
) -> FleetRun:
    """Analyse the bags of ``archive`` not yet in ``store`` and add their rows as one Parquet part.

    ``config`` is the analysis parameter file (as ``analyze --config``; default the packaged one).
    """
    t0 = time.perf_counter()
    root = Path(archive).resolve()
    out = Path(store)
    out.mkdir(parents=True, exist_ok=True)
    skipped: list[dict[str, str]] = []
    bags = find_bags(root, skipped)
    if bags and scheduler == "local":
        # first: the server's imports (~1 s) run while this process reads the store (pyarrow's import, 0.4 s) and
        # imports Dask, not after them; a run with nothing new leaves it idle
        _start_forkserver()
    done = stored_bags(out)
    todo = [str(b) for b in bags if str(b.relative_to(root)) not in done]
    say = progress or (lambda i, n, p: print(f"fleet analyze: {i}/{n} {p}", file=sys.stderr, flush=True))
    rows = _run(todo, str(root), scheduler, workers, say, config) if todo else []
    part = write_part(out, rows) if rows else None
    errors = skipped + [{"bag": r["bag"], "error": r["error"]} for r in rows if r["status"] == "ERROR"]
    return FleetRun(len(bags), len(todo), len(rows), errors, part, time.perf_counter() - t0, scheduler)
