"""The fleet store: a Parquet dataset (a folder of ``part-*.parquet``, pyarrow), one row per bag and item.

Each ``fleet analyze`` run adds one part with the rows of the bags not yet in the store, so a second run
over the same archive does nothing new; bags are keyed by their path relative to the archive. The columns
that hold an item's state carry the names :class:`carbody_monitor.contract.ItemKey` gives them on
``/diagnostics`` and in ``analyze``'s JSON.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from carbody_monitor.contract import ItemKey
from carbody_monitor.errors import CarbodyMonitorError

#: the columns of the store, in order, with their Arrow types
SCHEMA: tuple[tuple[str, str], ...] = (
    ("bag", "string"),
    ("train", "string"),
    ("car", "string"),  # the car's identity (its fleet number or namespace)
    ("vehicle_car", "string"),  # the car of the vehicle configuration the bag was judged with
    ("item", "string"),
    ("time_s", "float64"),  # bag start, s since the epoch
    (ItemKey.STREAM_START_NS, "int64"),  # the stream's first sample (ns since the epoch): the bag's times count from it
    ("stream_start_utc", "string"),
    ("operating_hours", "float64"),
    ("speed_kmh", "float64"),  # median speed of the bag
    (ItemKey.FREQUENCY_HZ, "float64"),
    (ItemKey.SENSOR, "string"),  # the channel the estimate comes from
    ("amplitude_equipment", "float64"),  # 1x, m/s^2 0-pk
    ("amplitude_floor", "float64"),
    (ItemKey.UNBALANCE_GM, "float64"),
    (ItemKey.UNBALANCE_STD_GM, "float64"),
    (ItemKey.UNBALANCE_BOUND_GM, "float64"),  # not detectable: upper bound
    ("model_rel", "float64"),  # the estimate's relative model (tolerance) uncertainty
    (ItemKey.STATUS, "string"),
    (ItemKey.CONFIRMED, "bool"),  # the state held long enough to be confirmed (a short bag may not)
    (ItemKey.FIRST_WARN_S, "float64"),  # data time from the stream start of the first confirmed WARN or ERROR
    (ItemKey.FIRST_ERROR_S, "float64"),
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


def same_value(a: Any, b: Any) -> bool:
    """Equal store cells; NaN (an estimate or mount frequency not available) equals NaN."""
    return bool(a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)))


def same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Two stores' rows (:func:`read_store`, sorted) hold the same values in every column."""
    return len(a) == len(b) and all(
        all(same_value(r[k], s[k]) for k, _ in SCHEMA) for r, s in zip(a, b, strict=True)
    )


def arrow_type(kind: str) -> Any:
    """The Arrow type of a :data:`SCHEMA` kind."""
    import pyarrow as pa

    return getattr(pa, "bool_" if kind == "bool" else kind)()


def table(rows: list[dict[str, Any]]) -> Any:
    import pyarrow as pa

    fields = [pa.field(n, arrow_type(k)) for n, k in SCHEMA]
    cols = {n: [r.get(n) for r in rows] for n, _ in SCHEMA}
    return pa.table(cols, schema=pa.schema(fields))


class StoreError(CarbodyMonitorError):
    """A store part that is no Parquet file of the store's schema (one line naming it)."""


def parts_of(store: str | Path) -> list[Path]:
    """The store's parts, each checked to be a Parquet file with the store's columns.

    Raises
    ------
    StoreError
        Naming the first part that is empty, truncated, not Parquet or of another schema.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = sorted(Path(store).glob("part-*.parquet"))
    want = {name: arrow_type(kind) for name, kind in SCHEMA}
    for p in parts:
        try:
            schema = pq.read_schema(p)
        except (OSError, pa.ArrowException) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise StoreError(f"{p}: not a readable Parquet part ({why}); move it out of the store") from None
        have = {f.name: f.type for f in schema}
        missing = [n for n in want if n not in have]
        wrong = [f"{n} is {have[n]}, not {t}" for n, t in want.items() if n in have and have[n] != t]
        if missing or wrong:
            problems = ([f"missing columns {', '.join(missing[:5])}"] if missing else []) + wrong[:3]
            raise StoreError(f"{p}: not a part of a fleet store ({'; '.join(problems)})")
    return parts


def stored_bags(store: str | Path) -> set[str]:
    """The bags a store already holds."""
    import pyarrow.parquet as pq

    parts = parts_of(store)
    done: set[str] = set()
    for p in parts:
        done.update(pq.read_table(p, columns=["bag"]).column("bag").to_pylist())
    return done


def read_store(store: str | Path) -> Any:
    """The whole store as one Arrow table (sorted by bag and item: independent of the order of work)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = parts_of(store)
    if not parts:
        return table([])
    t = pa.concat_tables([pq.read_table(p) for p in parts])
    return t.sort_by([("bag", "ascending"), ("item", "ascending")])


def write_part(store: str | Path, rows: list[dict[str, Any]]) -> str:
    """Add ``rows`` (sorted by bag and item) as one new part of the store; returns its path."""
    import time

    import pyarrow.parquet as pq

    out = Path(store)
    rows = sorted(rows, key=lambda r: (r["bag"], r["item"]))
    part = str(out / f"part-{time.strftime('%Y%m%dT%H%M%S')}-{len(list(out.glob('part-*')))}.parquet")
    pq.write_table(table(rows), part)
    return part
