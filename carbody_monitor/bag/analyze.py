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

from carbody_monitor import contract
from carbody_monitor.analysis.calibration import load as load_calibration
from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.ingest import ImuBatcher
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.analysis.report import Report, peak_label
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.messages import (
    decode_block,
    decode_diagnostics,
    decode_float64,
    decode_imu,
    decode_rotor,
    decode_stream_info,
)
from carbody_monitor.bag.reader import Bag, open_bag
from carbody_monitor.contract import BLOCK, DIAG, FLOAT64, IMU, CustomKey
from carbody_monitor.diagnostics import StreamInfo, StreamInfoError, parse_truth
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.model.config import load_vehicle_config, vehicle_config_from_yaml
from carbody_monitor.model.parameters import VehicleConfig


@dataclasses.dataclass
class Trend:
    """Per item: data time (s from bag start), 1× amplitude on its sensor, state, estimate."""

    t: list[float] = dataclasses.field(default_factory=list)
    amplitude: list[float] = dataclasses.field(default_factory=list)
    status: list[str] = dataclasses.field(default_factory=list)
    estimate: list[float] = dataclasses.field(default_factory=list)
    std: list[float] = dataclasses.field(default_factory=list)


def accel_topics(bag: Bag) -> dict[str, str]:
    """channel name → topic for every ``.../accel/<channel>`` topic of a known accelerometer type."""
    out = {}
    for name, t in bag.topics.items():
        ch = contract.channel_of(name)
        if ch is not None and t.msgtype in (BLOCK, IMU):
            out[ch] = name
    return out


def _topic(bag: Bag, suffix: str, msgtype: str) -> str | None:
    return next((n for n, t in bag.topics.items() if n.endswith(suffix) and t.msgtype == msgtype), None)


def stream_info(bag: Bag, warnings: list[str]) -> dict[str, StreamInfo]:
    """The bag's ``accel/stream_info`` (its first message), {} when it has none or it is unreadable."""
    topic = _topic(bag, contract.STREAM_INFO_TOPIC, DIAG)
    if topic is None:
        return {}
    for m in bag.messages([topic]):
        try:
            return decode_stream_info(m.data)
        except StreamInfoError as exc:
            warnings.append(f"{topic}: unreadable stream description ({exc}); using custom_data")
        break
    return {}


def _vehicle(bag: Bag, config: str | None) -> VehicleConfig:
    if config:
        return load_vehicle_config(config)
    text = bag.custom_data.get(CustomKey.VEHICLE_CONFIG)
    if text:
        return vehicle_config_from_yaml(text, source=f"{bag.path} custom_data {CustomKey.VEHICLE_CONFIG}")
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

    The sample rate is the one the stream described (``accel/stream_info`` in the bag), else the
    bag's ``custom_data`` label, else the analysis configuration's.
    """
    bag = open_bag(path)
    bag.scan()
    topics = accel_topics(bag)
    if not topics:
        raise BagError(f"{path}: no accelerometer topics (.../accel/<channel> of {BLOCK} or {IMU})")
    warnings = list(bag.warnings)
    info = stream_info(bag, warnings)
    ov = dict(overrides or {})
    fs = next(iter(info.values())).sample_rate_hz if info else bag.sample_rate_hz()
    if fs and "sample_rate_hz" not in ov:
        ov["sample_rate_hz"] = fs
    fmt = {bag.topics[t].msgtype for t in topics.values()}
    ov.setdefault("format", "imu" if fmt == {IMU} else "block")
    ov.setdefault("channels", tuple(topics))
    params: AnalysisParams = load_analysis_params(analysis_config, overrides=ov)
    vehicle = _vehicle(bag, vehicle_config)
    calibration = load_calibration(params.calibration_file, vehicle.car) if params.calibration_file else None
    monitor = Monitor(params, vehicle, load_catalogue(params.catalogue or None), calibration=calibration)
    by_topic = {t: c for c, t in topics.items()}
    speed_topic = _topic(bag, contract.SPEED_TOPIC, FLOAT64)
    truth_topic = _topic(bag, contract.TRUTH_TOPIC, DIAG)
    trends = {name: Trend() for name in monitor.items}
    truth_series: list[tuple[float, dict[str, dict[str, str]]]] = []
    batcher = ImuBatcher()
    t0: float | None = None
    next_report = None
    n_msgs = 0
    n_total = sum(bag.topics[t].count for t in topics.values())
    decode_errors = 0
    decode_errors_by_topic: dict[str, int] = {}
    rotor_topics = {t: contract.item_of_rotor_topic(t) for t in bag.topics if contract.item_of_rotor_topic(t)}
    wanted = [*topics.values(), *(t for t in (speed_topic, truth_topic) if t), *rotor_topics]

    def report(now: float) -> Report:
        r = monitor.update(now)
        for name, it in r.items.items():
            tr = trends[name]
            tr.t.append(now - (t0 or 0.0))
            tr.amplitude.append(it.amplitude.get(it.sensor, math.nan))
            tr.status.append(it.status)
            tr.estimate.append(it.estimate.unbalance_gm if it.estimate else math.nan)
            tr.std.append(it.estimate.std_gm if it.estimate else math.nan)
        return r

    now = 0.0
    for m in bag.messages(wanted):
        now = m.log_time_ns * 1e-9
        if t0 is None:
            t0 = now
            next_report = now + params.report_period_s
        while next_report is not None and now >= next_report:
            report(next_report)
            next_report += params.report_period_s
        try:
            if m.topic in by_topic:
                ch = by_topic[m.topic]
                n_msgs += 1
                if m.msgtype == BLOCK:
                    x, declared = decode_block(m.data)
                    seq = m.sequence or None
                    si = info.get(ch)
                    t_first = si.block_start_s(seq) if si is not None and seq is not None else None
                    monitor.feed_block(ch, x, now, seq=seq, declared_size=declared, t_first=t_first)
                else:
                    batch = batcher.add(ch, *decode_imu(m.data))
                    if batch is not None:
                        monitor.feed_imu(ch, *batch, now)
                if progress and n_msgs % 20000 == 0:
                    print(f"{path}: {100 * n_msgs / max(n_total, 1):.0f} %", file=sys.stderr, flush=True)
            elif m.topic == speed_topic:
                monitor.set_speed(decode_float64(m.data), now)
            elif m.topic in rotor_topics:
                monitor.set_rotor_hz(str(rotor_topics[m.topic]), decode_rotor(m.data)[1], now)
            elif m.topic == truth_topic:
                truth_series.append((now - (t0 or now), parse_truth(decode_diagnostics(m.data)[1])))
        except Exception:  # a message that does not decode is counted, not fatal
            decode_errors += 1
            decode_errors_by_topic[m.topic] = decode_errors_by_topic.get(m.topic, 0) + 1
    for ch, stamps, zs in batcher.drain():
        monitor.feed_imu(ch, stamps, zs, now)
    if t0 is None:
        raise BagError(f"{path}: the accelerometer topics hold no message")
    rep = report(now)
    warnings += [w for w in bag.warnings if w not in warnings]  # losses met while reading
    if decode_errors:
        warnings.append(
            f"{decode_errors} messages could not be decoded and were skipped: "
            + ", ".join(f"{t} {n}" for t, n in sorted(decode_errors_by_topic.items()))
        )
    lost = bag.loss_report()
    lost["undecodable"] = dict(decode_errors_by_topic)
    doc = rep.to_json(psd=True, t0=t0)
    return {
        "bag": str(path),
        "duration_s": now - t0,
        "sample_rate_hz": params.sample_rate_hz,
        "sample_rate_source": "stream_info" if info else "custom_data" if bag.sample_rate_hz() else "configuration",
        "format": params.format,
        "monitored": vehicle.monitored,
        "car": vehicle.car,
        "warnings": warnings,
        "lost": lost,
        "channels": {topics[c]: r for c, r in doc["channels"].items() if c in topics},
        "equipment": doc["equipment"],
        # learned 1x baselines, item -> sensor -> Baseline (saved with trend.save_baselines)
        "baselines": {n: by for n, by in monitor.baselines().items() if by},
        "truth": truth_series[-1][1] if truth_series else None,
        "truth_series": [(t, {k: v.get("unbalance_gm") for k, v in d.items()}) for t, d in truth_series],
        "trends": {
            n: dataclasses.asdict(t)
            | {
                "error_level_gm": params.limit_gm * (1 + params.error_margin),
                "truth": [(ts, u) for ts, tv in truth_series if (u := _truth_gm(tv, n)) is not None],
            }
            for n, t in trends.items()
            if any(np.isfinite(t.amplitude))
        },
        "psd": {topics[c]: p for c, p in doc.get("psd", {}).items() if c in topics},
        "frequency_hz": doc["frequency_hz"],
    }


def _truth_gm(truth: dict[str, dict[str, str]], item: str) -> float | None:
    """The simulator's true unbalance of ``item`` in a ``sim/truth`` record, None when absent."""
    try:
        return float(truth[item][contract.TruthKey.UNBALANCE_GM])
    except (KeyError, ValueError):
        return None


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
