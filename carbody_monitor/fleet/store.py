"""``carbody-monitor fleet analyze ARCHIVE --out STORE``: every bag of an archive analysed on Dask, into Parquet.

The unit of work is one bag (:func:`analyze_one`: the offline analysis of ``carbody-monitor analyze``,
one row per monitored item, or one row naming the error of a bag that cannot be read). Dask's
distributed scheduler runs them: an in-process ``LocalCluster`` by default (worker *processes*: the
analysis is numpy/scipy and Python, so threads would share the GIL), or a running cluster given by
``--scheduler tcp://HOST:8786`` whose workers have carbody_monitor installed and see the archive at
the same path. ``--scheduler serial`` runs the same function in this process (the reference the
tests compare with).

The store is a Parquet dataset (a folder of ``part-*.parquet``, pyarrow): each run adds one part with
the rows of the bags not yet in the store, so a second run over the same archive does nothing new.
Bags are keyed by their path relative to the archive.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from carbody_monitor.contract import CustomKey
from carbody_monitor.errors import CarbodyMonitorError

#: the columns of the store, in order, with their Arrow types
SCHEMA: tuple[tuple[str, str], ...] = (
    ("bag", "string"),
    ("train", "string"),
    ("car", "string"),  # the car's identity (its fleet number or namespace)
    ("vehicle_car", "string"),  # the car of the vehicle configuration the bag was judged with
    ("item", "string"),
    ("time_s", "float64"),  # bag start, s since the epoch
    ("stream_start_ns", "int64"),  # the stream's first sample (ns since the epoch): the bag's times count from it
    ("stream_start_utc", "string"),
    ("operating_hours", "float64"),
    ("speed_kmh", "float64"),  # median speed of the bag
    ("frequency_hz", "float64"),
    ("sensor", "string"),  # the channel the estimate comes from
    ("amplitude_equipment", "float64"),  # 1x, m/s^2 0-pk
    ("amplitude_floor", "float64"),
    ("unbalance_gm", "float64"),
    ("unbalance_std_gm", "float64"),
    ("unbalance_bound_gm", "float64"),  # not detectable: upper bound
    ("model_rel", "float64"),  # the estimate's relative model (tolerance) uncertainty
    ("status", "string"),
    ("confirmed", "bool"),  # the state held long enough to be confirmed (a short bag may not)
    ("first_warn_s", "float64"),  # data time from the stream start of the first confirmed WARN or ERROR
    ("first_error_s", "float64"),
    ("mount_hz", "float64"),
    ("mount_configured_hz", "float64"),
    ("mount_status", "string"),
    ("sensor_faults", "string"),  # channels whose status is not OK, "ch:STATUS,..."
    ("lost_messages", "int64"),
    ("duration_s", "float64"),
    ("truth_gm", "float64"),  # the simulator's truth when the bag has one
    ("error", "string"),
)


EMPTY: dict[str, Any] = {"float64": math.nan, "int64": 0, "string": "", "bool": False}


def empty_row(**values: Any) -> dict[str, Any]:
    """A store row with every column at its empty value (nan, 0, "", False), updated with ``values``."""
    return {name: EMPTY[kind] for name, kind in SCHEMA} | values


def _f(x: Any) -> float:
    try:
        return float(x) if x is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


def find_bags(archive: str | Path) -> list[Path]:
    """Every rosbag2 bag folder (``metadata.yaml``) and loose ``.mcap`` file under ``archive``, sorted."""
    root = Path(archive)
    if not root.is_dir():
        raise CarbodyMonitorError(f"{root}: not an archive folder")
    folders = sorted(p.parent for p in root.rglob("metadata.yaml"))
    inside = set(folders)
    loose = sorted(p for p in root.rglob("*.mcap") if p.parent not in inside and not any(
        q in inside for q in p.parents))
    # a folder of .mcap files without metadata.yaml (a crashed recording) is one bag too
    crashed = sorted({p.parent for p in loose if len(list(p.parent.glob("*.mcap"))) > 1})
    return folders + crashed + [p for p in loose if p.parent not in crashed]


def analyze_one(
    path: str, root: str, overrides: dict[str, Any] | None = None, config: str | None = None
) -> list[dict[str, Any]]:
    """The rows of one bag (never raises for a bad bag: one row with its ``error``)."""
    from carbody_monitor.bag.reader import open_bag
    from carbody_monitor.offline.analyze import analyze_bag

    rel = str(Path(path).relative_to(root)) if Path(path).is_relative_to(root) else path
    empty = empty_row()
    try:
        res = analyze_bag(path, config, None, overrides)
        custom = open_bag(path).custom_data  # the operating hours: metadata.yaml, no second read of the data
    except CarbodyMonitorError as exc:
        return [dict(empty, bag=rel, status="ERROR", error=str(exc))]
    except Exception as exc:  # a bag nothing can read must not stop the fleet: listed with its error
        return [dict(empty, bag=rel, status="ERROR", error=f"{type(exc).__name__}: {exc}")]
    faults = ",".join(f"{ch.rsplit('/', 1)[-1]}:{c['status']}" for ch, c in res["channels"].items()
                      if c.get("status") not in ("OK", None))
    base = dict(
        empty,
        bag=rel,
        train=custom.get(CustomKey.TRAIN, ""),
        car=res["identity"]["car_id"] or res.get("car") or "",
        vehicle_car=res.get("car") or "",
        time_s=(res["stream_start_ns"] or 0) * 1e-9,
        stream_start_ns=int(res["stream_start_ns"] or 0),
        stream_start_utc=res["stream_start_utc"] or "",
        operating_hours=_f(custom.get(CustomKey.OPERATING_HOURS)),
        speed_kmh=_f(res["speed_kmh_median"]),
        sensor_faults=faults,
        lost_messages=int((res.get("lost") or {}).get("messages") or 0),
        duration_s=_f(res.get("duration_s")),
    )
    rows = []
    for item, e in res["equipment"].items():
        amp = e.get("amplitude") or {}
        mount = e.get("mount") or {}
        truth = (res.get("truth") or {}).get(item) or {}
        rows.append(
            dict(
                base,
                item=item,
                frequency_hz=_f(e.get("frequency_hz")),
                sensor=e.get("sensor") or "",
                amplitude_equipment=_f(amp.get("equipment")),
                amplitude_floor=_f(amp.get("floor")),
                unbalance_gm=_f(e.get("unbalance_gm")),
                unbalance_std_gm=_f(e.get("unbalance_std_gm")),
                unbalance_bound_gm=_f(e.get("unbalance_bound_gm")),
                model_rel=_f((e.get("uncertainty") or {}).get("model_rel")),
                status=e.get("status") or "",
                confirmed=bool(e.get("confirmed", True)),
                first_warn_s=_f(e.get("first_warn_s")),
                first_error_s=_f(e.get("first_error_s")),
                mount_hz=_f(mount.get("frequency_hz")),
                mount_configured_hz=_f(mount.get("configured_hz")),
                mount_status=mount.get("status") or "",
                truth_gm=_f(truth.get("unbalance_gm")),
            )
        )
    return rows or [dict(base, status="OK", error="no monitored equipment in the bag")]


def same_value(a: Any, b: Any) -> bool:
    """Equal store cells; NaN (an estimate or mount frequency not available) equals NaN."""
    return bool(a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)))


def same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Two stores' rows (:func:`read_store`, sorted) hold the same values in every column."""
    return len(a) == len(b) and all(
        all(same_value(r[k], s[k]) for k, _ in SCHEMA) for r, s in zip(a, b, strict=True)
    )


def analyze_many(paths: list[str], root: str, config: str | None = None) -> list[dict[str, Any]]:
    """:func:`analyze_one` of several bags (one Dask task)."""
    return [row for p in paths for row in analyze_one(p, root, None, config)]


def _table(rows: list[dict[str, Any]]) -> Any:
    import pyarrow as pa

    fields = [pa.field(n, getattr(pa, "bool_" if k == "bool" else k)()) for n, k in SCHEMA]
    cols = {n: [r.get(n) for r in rows] for n, _ in SCHEMA}
    return pa.table(cols, schema=pa.schema(fields))


def stored_bags(store: str | Path) -> set[str]:
    """The bags a store already holds."""
    import pyarrow.parquet as pq

    parts = sorted(Path(store).glob("part-*.parquet"))
    done: set[str] = set()
    for p in parts:
        done.update(pq.read_table(p, columns=["bag"]).column("bag").to_pylist())
    return done


def read_store(store: str | Path) -> Any:
    """The whole store as one Arrow table (sorted by bag and item: independent of the order of work)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = sorted(Path(store).glob("part-*.parquet"))
    if not parts:
        return _table([])
    t = pa.concat_tables([pq.read_table(p) for p in parts])
    return t.sort_by([("bag", "ascending"), ("item", "ascending")])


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
    from dask.distributed import Client, LocalCluster, as_completed

    # a task per few bags (about 8 per worker): the scheduler's round trip per task is then negligible;
    # the workers' statistical profiler (a thread sampling every 10 ms) is off: it holds the GIL of a
    # Python-heavy task for nothing here
    settings = {"distributed.worker.profile.enabled": False}
    with dask.config.set(settings):
        cluster = None
        if scheduler == "local":
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
            )
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=30)
        try:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or workers)
            size = max(1, math.ceil(len(paths) / (8 * n_workers)))
            chunks = [paths[i : i + size] for i in range(0, len(paths), size)]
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
    import pyarrow.parquet as pq

    t0 = time.perf_counter()
    root = Path(archive).resolve()
    out = Path(store)
    out.mkdir(parents=True, exist_ok=True)
    bags = find_bags(root)
    done = stored_bags(out)
    todo = [str(b) for b in bags if str(b.relative_to(root)) not in done]
    say = progress or (lambda i, n, p: print(f"fleet analyze: {i}/{n} {p}", file=sys.stderr, flush=True))
    rows = _run(todo, str(root), scheduler, workers, say, config) if todo else []
    part = None
    if rows:
        rows.sort(key=lambda r: (r["bag"], r["item"]))
        part = str(out / f"part-{time.strftime('%Y%m%dT%H%M%S')}-{len(list(out.glob('part-*')))}.parquet")
        pq.write_table(_table(rows), part)
    errors = [{"bag": r["bag"], "error": r["error"]} for r in rows if r["status"] == "ERROR"]
    return FleetRun(len(bags), len(todo), len(rows), errors, part, time.perf_counter() - t0, scheduler)
