"""The unit of the fleet's work: one bag analysed offline, as the store's rows (one per monitored item).

:func:`analyze_one` never raises for a bad bag: a bag that cannot be read is one row naming its error, so the
fleet goes on. The rows come from the typed :class:`~carbody_monitor.offline.results.BagAnalysis`, the same
analysis ``carbody-monitor analyze`` prints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from carbody_monitor.contract import OK, CustomKey
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.fleet.store import empty_row
from carbody_monitor.offline.results import BagAnalysis


def _f(x: Any) -> float:
    try:
        return float(x) if x is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


def rows_of(ba: BagAnalysis, rel: str) -> list[dict[str, Any]]:
    """The store rows of one analysed bag (``rel``: its path relative to the archive)."""
    rep = ba.report
    faults = ",".join(f"{ch}:{c.status}" for ch, c in rep.channels.items() if c.status != OK)
    start = rep.stream_start_ns
    base = empty_row(
        bag=rel,
        train=ba.identity.train_id or ba.custom_data.get(CustomKey.TRAIN, ""),
        car=ba.identity.car_id or ba.car,
        vehicle_car=ba.car,
        time_s=(start or 0) * 1e-9,
        stream_start_ns=int(start or 0),
        stream_start_utc=rep.to_json()["stream_start_utc"] or "",
        operating_hours=_f(ba.custom_data.get(CustomKey.OPERATING_HOURS)),
        speed_kmh=ba.speed.median_kmh(),
        sensor_faults=faults,
        lost_messages=ba.losses.messages,
        duration_s=ba.duration_s,
    )
    rows = []
    for item, it in rep.items.items():
        est = it.estimate
        mount = it.mount or {}
        truth = ba.truth_gm(item)
        rows.append(base | {
            "item": item,
            "frequency_hz": it.frequency_hz,
            "sensor": it.sensor,
            "amplitude_equipment": it.amplitude.get("equipment", math.nan),
            "amplitude_floor": it.amplitude.get("floor", math.nan),
            "unbalance_gm": est.unbalance_gm if est else math.nan,
            "unbalance_std_gm": est.std_gm if est else math.nan,
            "unbalance_bound_gm": _f(it.bound_gm),
            "model_rel": est.rel_std_model if est else math.nan,
            "status": it.supported_status,
            "confirmed": it.confirmed,
            "first_warn_s": _f(it.first_warn_s),
            "first_error_s": _f(it.first_error_s),
            "mount_hz": _f(mount.get("frequency_hz")),
            "mount_configured_hz": _f(mount.get("configured_hz")),
            "mount_status": str(mount.get("status") or ""),
            "truth_gm": _f(truth),
        })
    return rows or [base | {"status": OK, "error": "no monitored equipment in the bag"}]


def analyze_one(
    path: str, root: str, overrides: dict[str, Any] | None = None, config: str | None = None
) -> list[dict[str, Any]]:
    """The rows of one bag (never raises for a bad bag: one row with its ``error``)."""
    from carbody_monitor.offline.analyze import analyze_bag

    rel = str(Path(path).relative_to(root)) if Path(path).is_relative_to(root) else path
    try:
        return rows_of(analyze_bag(path, config, None, overrides), rel)
    except CarbodyMonitorError as exc:
        return [empty_row(bag=rel, status="ERROR", error=str(exc))]
    except Exception as exc:  # a bag nothing can read must not stop the fleet: listed with its error
        return [empty_row(bag=rel, status="ERROR", error=f"{type(exc).__name__}: {exc}")]


def analyze_many(paths: list[str], root: str, config: str | None = None) -> list[dict[str, Any]]:
    """:func:`analyze_one` of several bags (one Dask task)."""
    return [row for p in paths for row in analyze_one(p, root, None, config)]
