"""Offline analysis of bags: the analysis core fed from a bag, no ROS running.

:func:`analyze_bag` is a pure function of its arguments (paths and parameter overrides in,
a JSON-ready dict out), so several bags can be mapped over worker processes — or, later, over a
distributed engine. It feeds the same :class:`~carbody_monitor.analysis.monitor.Monitor` the
analysis node runs, with the messages' receive times as the clock, so it reaches the same
peaks, states and estimates as ``analysis_node`` fed by ``player_node`` on the same bag.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor, Report, item_json, peak_json, peak_label
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.messages import (
    BLOCK,
    DIAG,
    FLOAT64,
    IMU,
    decode_block,
    decode_float64,
    decode_imu,
    decode_truth,
)
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.model.parameters import VehicleConfig, load_vehicle_config, vehicle_config_from_yaml


@dataclasses.dataclass
class Trend:
    """Per item: data time (s from bag start), 1× amplitude on the primary sensor, state, estimate."""

    t: list[float] = dataclasses.field(default_factory=list)
    amplitude: list[float] = dataclasses.field(default_factory=list)
    status: list[str] = dataclasses.field(default_factory=list)
    estimate: list[float] = dataclasses.field(default_factory=list)


def accel_topics(bag: Any) -> dict[str, str]:
    """channel name → topic for every ``.../accel/<channel>`` topic of a known accelerometer type."""
    out = {}
    for name, t in bag.topics.items():
        parts = name.strip("/").split("/")
        if len(parts) >= 2 and parts[-2] == "accel" and t.msgtype in (BLOCK, IMU):
            out[parts[-1]] = name
    return out


def _vehicle(bag: Any, config: str | None) -> VehicleConfig:
    if config:
        return load_vehicle_config(config)
    text = bag.custom_data.get("carbody_monitor.vehicle_config")
    if text:
        return vehicle_config_from_yaml(text, source=f"{bag.path} custom_data carbody_monitor.vehicle_config")
    return load_vehicle_config()


def analyze_bag(
    path: str,
    analysis_config: str | None = None,
    vehicle_config: str | None = None,
    overrides: dict[str, Any] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Analyse one bag; returns channels (peaks), equipment (states, estimates), trends, warnings.

    Parameters
    ----------
    path : str
        Bag folder or .mcap file.
    analysis_config, vehicle_config : str, optional
        YAML files; by default the packaged analysis config and the vehicle config stored in
        the bag's ``custom_data`` (else the packaged one).
    overrides : dict, optional
        Analysis parameters to override (e.g. ``sample_rate_hz``).
    """
    bag = open_bag(path)
    bag.scan()
    topics = accel_topics(bag)
    if not topics:
        raise BagError(f"{path}: no accelerometer topics (.../accel/<channel> of {BLOCK} or {IMU})")
    ov = dict(overrides or {})
    fs = bag.sample_rate_hz()
    if fs and "sample_rate_hz" not in ov:
        ov["sample_rate_hz"] = fs
    fmt = {bag.topics[t].msgtype for t in topics.values()}
    ov.setdefault("format", "imu" if fmt == {IMU} else "block")
    ov.setdefault("channels", tuple(topics))
    params: AnalysisParams = load_analysis_params(analysis_config, overrides=ov)
    vehicle = _vehicle(bag, vehicle_config)
    monitor = Monitor(params, vehicle, load_catalogue(params.catalogue or None))
    by_topic = {t: c for c, t in topics.items()}
    speed_topic = next((n for n, t in bag.topics.items() if n.endswith("vehicle/speed") and t.msgtype == FLOAT64), None)
    truth_topic = next((n for n, t in bag.topics.items() if n.endswith("sim/truth") and t.msgtype == DIAG), None)
    trends = {i.name: Trend() for i in monitor.catalogue.items}
    truth_series: list[tuple[float, dict[str, dict[str, str]]]] = []
    imu_buf: dict[str, tuple[list[float], list[float]]] = {c: ([], []) for c in topics}
    t0: float | None = None
    next_report = None
    rep: Report | None = None
    n_msgs = 0
    n_total = sum(bag.topics[t].count for t in topics.values())
    decode_errors = 0
    wanted = [*topics.values(), *(t for t in (speed_topic, truth_topic) if t)]

    def report(now: float) -> Report:
        r = monitor.update(now)
        for name, it in r.items.items():
            tr = trends[name]
            sensor = "equipment" if name == monitor.monitored and "equipment" in topics else "floor"
            a = it.amplitude.get(sensor, math.nan)
            tr.t.append(now - (t0 or 0.0))
            tr.amplitude.append(a)
            tr.status.append(it.status)
            tr.estimate.append(it.estimate.unbalance_gm if it.estimate else math.nan)
        return r

    for m in bag.messages(wanted):
        now = m.log_time_ns * 1e-9
        if t0 is None:
            t0 = now
            next_report = now + params.report_period_s
        while next_report is not None and now >= next_report:
            rep = report(next_report)
            next_report += params.report_period_s
        try:
            if m.topic in by_topic:
                ch = by_topic[m.topic]
                n_msgs += 1
                if m.msgtype == BLOCK:
                    x, declared = decode_block(m.data)
                    monitor.feed_block(ch, x, now, seq=m.sequence or None, declared_size=declared)
                else:
                    stamp, z = decode_imu(m.data)
                    buf = imu_buf[ch]
                    buf[0].append(stamp)
                    buf[1].append(z)
                    if len(buf[1]) >= 64:
                        monitor.feed_imu(ch, buf[0], buf[1], now)
                        imu_buf[ch] = ([], [])
                if progress and n_msgs % 20000 == 0:
                    print(f"{path}: {100 * n_msgs / max(n_total, 1):.0f} %", file=sys.stderr, flush=True)
            elif m.topic == speed_topic:
                monitor.set_speed(decode_float64(m.data), now)
            elif m.topic == truth_topic:
                truth_series.append((now - (t0 or now), decode_truth(m.data)))
        except Exception:  # a message that does not decode is counted, not fatal
            decode_errors += 1
    for ch, (stamps, zs) in imu_buf.items():
        if zs:
            monitor.feed_imu(ch, stamps, zs, now)
    if t0 is None:
        raise BagError(f"{path}: the accelerometer topics hold no message")
    rep = report(now)
    warnings = list(bag.warnings)
    if decode_errors:
        warnings.append(f"{decode_errors} messages could not be decoded and were skipped")
    equipment = {}
    for name, it in rep.items.items():
        doc = item_json(it)
        doc["first_warn_s"] = None if it.state.first_warn_s is None else it.state.first_warn_s - t0
        doc["first_error_s"] = None if it.state.first_error_s is None else it.state.first_error_s - t0
        equipment[name] = doc
    return {
        "bag": str(path),
        "duration_s": now - t0,
        "sample_rate_hz": params.sample_rate_hz,
        "format": params.format,
        "monitored": vehicle.monitored,
        "warnings": warnings,
        "channels": {
            topics[c]: {
                "status": r.status,
                "message": r.message,
                "peaks": [peak_json(a) for a in r.peaks],
                "weighted_rms": r.weighted_rms,
                "velocity_rms_mm_s": r.velocity_rms_mm_s,
                "counts": r.counts,
            }
            for c, r in rep.channels.items()
            if c in topics
        },
        "equipment": equipment,
        # learned 1x baselines, item -> sensor -> Baseline (saved with trend.save_baselines)
        "baselines": {n: by for n, by in monitor.baselines().items() if by},
        "truth": truth_series[-1][1] if truth_series else None,
        "truth_series": [(t, {k: v.get("unbalance_gm") for k, v in d.items()}) for t, d in truth_series],
        "trends": {n: dataclasses.asdict(t) for n, t in trends.items() if any(np.isfinite(t.amplitude))},
        "psd": {topics[c]: monitor.channels[c].psd.tolist() for c in topics if c in monitor.channels},
        "frequency_hz": monitor.f.tolist(),
    }


def analyze_safe(args: tuple[str, str | None, str | None, dict[str, Any] | None, bool]) -> dict[str, Any]:
    """:func:`analyze_bag` for a worker process: user errors come back as ``{"error": ...}``."""
    try:
        return analyze_bag(*args)
    except CarbodyMonitorError as exc:
        return {"bag": args[0], "error": str(exc)}


def write_figures(result: dict[str, Any], out: Path) -> list[Path]:
    """PSDs with labelled peaks and the 1× trends with alarm states of one analysed bag."""
    from carbody_monitor.figures import psd_figure, trend_figure

    stem = Path(result["bag"]).name
    f = np.asarray(result["frequency_hz"])
    sel = f <= 200
    psd = {t: np.asarray(p)[sel] for t, p in result["psd"].items()}
    peaks = {
        t: [(p["frequency_hz"], peak_label(p["source"], p["harmonic"])) for p in c["peaks"][:6]]
        for t, c in result["channels"].items()
    }
    paths = [psd_figure(f[sel], psd, peaks, out / f"{stem}_psd.png", f"{stem}: PSD with identified peaks")]
    if result["trends"]:
        paths.append(trend_figure(result["trends"], out / f"{stem}_trend.png", f"{stem}: 1x trend and alarm states"))
    return paths
