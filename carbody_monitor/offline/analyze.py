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
from carbody_monitor.analysis.factory import setup_monitor
from carbody_monitor.analysis.ingest import ImuBatcher
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.analysis.report import Report, peak_label
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import Bag, open_bag
from carbody_monitor.contract import BLOCK, DIAG, FLOAT64, IMU, CustomKey
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.model.config import vehicle_config_from_yaml
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.wire.diagnostics import StreamIdentity, StreamInfo, StreamInfoError, parse_truth
from carbody_monitor.wire.messages import (
    decode_block,
    decode_diagnostics,
    decode_float64,
    decode_imu,
    decode_rotor,
    decode_stream,
)


@dataclasses.dataclass
class Trend:
    """Per item and analysed epoch: data time (s from the stream start), 1× amplitude on its sensor, state, estimate."""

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


def stream_description(bag: Bag, warnings: list[str]) -> tuple[dict[str, StreamInfo], StreamIdentity | None]:
    """The bag's ``accel/stream_info`` (its first message): the channels and the identity, empty when absent."""
    topic = _topic(bag, contract.STREAM_INFO_TOPIC, DIAG)
    if topic is None:
        return {}, None
    for m in bag.messages([topic]):
        try:
            return decode_stream(m.data)
        except StreamInfoError as exc:
            warnings.append(f"{topic}: unreadable stream description ({exc}); using custom_data")
        break
    return {}, None


def stream_info(bag: Bag, warnings: list[str]) -> dict[str, StreamInfo]:
    """The channels the bag's ``accel/stream_info`` describes, {} when it has none or it is unreadable."""
    return stream_description(bag, warnings)[0]


def bag_identity(
    bag: Bag, ident: StreamIdentity | None, warnings: list[str]
) -> tuple[StreamIdentity | None, VehicleConfig | None]:
    """What a bag says of whose data it holds: its identity and the vehicle configuration it carries.

    ``custom_data`` (what the recorder or the dataset writer stored) first, else the identity ``ident`` of the
    bag's ``accel/stream_info``; a configuration whose digest does not match is reported.
    """
    c = bag.custom_data
    text = c.get(CustomKey.VEHICLE_CONFIG) or (ident.vehicle_config if ident else "")
    items = tuple(i for i in c.get(CustomKey.ITEMS, "").split(",") if i)
    merged = StreamIdentity(
        c.get(CustomKey.CAR, "") or (ident.car_id if ident else ""),
        c.get(CustomKey.TRAIN, "") or (ident.train_id if ident else ""),
        c.get(CustomKey.VEHICLE_CAR, "") or (ident.vehicle_car if ident else ""),
        c.get(CustomKey.MONITORED, "") or (ident.monitored if ident else ""),
        items or (ident.items if ident else ()),
        c.get(CustomKey.VEHICLE_DIGEST, "") or (ident.vehicle_digest if ident else ""),
        text,
    )
    if merged == StreamIdentity():
        return None, None
    source = f"{bag.path} custom_data {CustomKey.VEHICLE_CONFIG}"
    try:
        vehicle = merged.vehicle(source) if text else None
    except StreamInfoError as exc:
        warnings.append(f"{exc}; using it anyway")
        vehicle = vehicle_config_from_yaml(text, source=source)
    if vehicle is not None and not merged.vehicle_car and merged.car_id in vehicle.cars:
        merged = dataclasses.replace(merged, vehicle_car=merged.car_id)  # bags of earlier versions: one key for both
    return merged, vehicle


@dataclasses.dataclass
class SpeedSummary:
    """The vehicle speed a bag recorded: median (km/h), the time of its first sample (s), samples."""

    values_mps: list[float] = dataclasses.field(default_factory=list)
    first_s: float | None = None

    def add(self, v: float, t: float) -> None:
        self.values_mps.append(v)
        self.first_s = t if self.first_s is None else self.first_s

    def median_kmh(self) -> float:
        return float(np.median(self.values_mps)) * 3.6 if self.values_mps else math.nan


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
        Analysis parameters to override (e.g. ``sample_rate_hz``, ``car``, ``monitored``).

    The sample rate is the one the stream described (``accel/stream_info`` in the bag), else the
    bag's ``custom_data`` label, else the analysis configuration's. The vehicle, car and monitored item
    are what ``vehicle_config``/``overrides`` set, else what the bag says (its ``custom_data``, its stream's
    identity), else the packaged configuration's (:func:`carbody_monitor.analysis.factory.setup_monitor`).
    Every time in the result counts from the stream's first sample (``stream_start_ns``).
    """
    bag = open_bag(path)
    bag.scan()
    topics = accel_topics(bag)
    if not topics:
        raise BagError(f"{path}: no accelerometer topics (.../accel/<channel> of {BLOCK} or {IMU})")
    warnings = list(bag.warnings)
    info, stream_ident = stream_description(bag, warnings)
    ov = dict(overrides or {})
    if vehicle_config:
        ov["vehicle_config"] = vehicle_config
    fs = next(iter(info.values())).sample_rate_hz if info else bag.sample_rate_hz()
    if fs and "sample_rate_hz" not in ov:
        ov["sample_rate_hz"] = fs
    fmt = {bag.topics[t].msgtype for t in topics.values()}
    ov.setdefault("format", "imu" if fmt == {IMU} else "block")
    ov.setdefault("channels", tuple(topics))
    params: AnalysisParams = load_analysis_params(analysis_config, overrides=ov)
    identity, declared = bag_identity(bag, stream_ident, warnings)
    setup = setup_monitor(
        params, declared, identity.vehicle_car if identity else None, identity.monitored if identity else None
    )
    monitor = setup.monitor()
    if info:  # the stream's declared start: times count from it however late the recording began
        monitor.set_stream_start(min(si.start_time_ns for si in info.values()) * 1e-9)
    vehicle = setup.vehicle
    by_topic = {t: c for c, t in topics.items()}
    speed_topic = _topic(bag, contract.SPEED_TOPIC, FLOAT64)
    truth_topic = _topic(bag, contract.TRUTH_TOPIC, DIAG)
    trends = {name: Trend() for name in monitor.items}
    truth_series: list[tuple[float, dict[str, dict[str, str]]]] = []
    speeds = SpeedSummary()
    batcher = ImuBatcher()
    t0: float | None = None
    next_report = None
    n_msgs = 0
    n_total = sum(bag.topics[t].count for t in topics.values())
    decode_errors = 0
    decode_errors_by_topic: dict[str, int] = {}
    rotor_topics = {t: contract.item_of_rotor_topic(t) for t in bag.topics if contract.item_of_rotor_topic(t)}
    wanted = [*topics.values(), *(t for t in (speed_topic, truth_topic) if t), *rotor_topics]

    def report(now: float, final: bool = False) -> Report:
        r = monitor.update(now, final)
        if not trends or (r.data_time_s <= 0 or (next(iter(trends.values())).t[-1:] == [r.data_time_s])):
            return r
        for name, it in r.items.items():
            tr = trends[name]
            tr.t.append(r.data_time_s)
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
                    x, declared_size = decode_block(m.data)
                    seq = m.sequence or None
                    si = info.get(ch)
                    t_first = si.block_start_s(seq) if si is not None and seq is not None else None
                    monitor.feed_block(ch, x, now, seq=seq, declared_size=declared_size, t_first=t_first)
                else:
                    batch = batcher.add(ch, *decode_imu(m.data))
                    if batch is not None:
                        monitor.feed_imu(ch, *batch, now)
                if progress and n_msgs % 20000 == 0:
                    print(f"{path}: {100 * n_msgs / max(n_total, 1):.0f} %", file=sys.stderr, flush=True)
            elif m.topic == speed_topic:
                v = decode_float64(m.data)
                monitor.set_speed(v, now)
                speeds.add(v, now)
            elif m.topic in rotor_topics:
                t_ref, f_ref, _ = decode_rotor(m.data)
                monitor.set_rotor_hz(str(rotor_topics[m.topic]), f_ref, t_ref)
            elif m.topic == truth_topic:
                truth_series.append((now, parse_truth(decode_diagnostics(m.data)[1])))
        except Exception:  # a message that does not decode is counted, not fatal
            decode_errors += 1
            decode_errors_by_topic[m.topic] = decode_errors_by_topic.get(m.topic, 0) + 1
    for ch, stamps, zs in batcher.drain():
        monitor.feed_imu(ch, stamps, zs, now)
    if t0 is None:
        raise BagError(f"{path}: the accelerometer topics hold no message")
    rep = report(now, final=True)
    start = monitor.stream_start_s if monitor.stream_start_s is not None else t0
    warnings += [w for w in bag.warnings if w not in warnings]  # losses met while reading
    if decode_errors:
        warnings.append(
            f"{decode_errors} messages could not be decoded and were skipped: "
            + ", ".join(f"{t} {n}" for t, n in sorted(decode_errors_by_topic.items()))
        )
    lost = bag.loss_report()
    lost["undecodable"] = dict(decode_errors_by_topic)
    doc = rep.to_json(psd=True)
    truth_rel = [(t - start, d) for t, d in truth_series]
    return {
        "bag": str(path),
        "duration_s": now - t0,
        "stream_start_ns": doc["stream_start_ns"],
        "stream_start_utc": doc["stream_start_utc"],
        "data_time_s": doc["data_time_s"],
        "sample_rate_hz": params.sample_rate_hz,
        "sample_rate_source": "stream_info" if info else "custom_data" if bag.sample_rate_hz() else "configuration",
        "format": params.format,
        "monitored": vehicle.monitored,
        "car": vehicle.car,
        "identity": {
            "car_id": identity.car_id if identity else "",
            "train_id": identity.train_id if identity else "",
            "vehicle_car": vehicle.car,
            "monitored": vehicle.monitored,
            "vehicle_digest": identity.vehicle_digest if identity else "",
            "vehicle_source": setup.vehicle_source,
        },
        "speed_kmh_median": speeds.median_kmh(),
        "speed_first_s": None if speeds.first_s is None else speeds.first_s - start,
        "warnings": warnings,
        "lost": lost,
        "channels": {topics[c]: r for c, r in doc["channels"].items() if c in topics},
        "equipment": doc["equipment"],
        # learned 1x baselines, item -> sensor -> Baseline (saved with trend.save_baselines)
        "baselines": {n: by for n, by in monitor.baselines().items() if by},
        "truth": truth_rel[-1][1] if truth_rel else None,
        "truth_series": [(t, {k: v.get("unbalance_gm") for k, v in d.items()}) for t, d in truth_rel],
        "trends": {
            n: dataclasses.asdict(t)
            | {
                "error_level_gm": params.limit_gm * (1 + params.error_margin),
                "truth": [(ts, u) for ts, tv in truth_rel if (u := _truth_gm(tv, n)) is not None],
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
    from carbody_monitor.plots.figures import psd_figure, trend_figure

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
