"""Offline analysis of bags: the analysis core fed from a bag, no ROS running.

:func:`analyze_bag` is a pure function of its arguments (paths and parameter overrides in, a typed
:class:`~carbody_monitor.offline.results.BagAnalysis` out), so several bags can be mapped over worker
processes or a distributed engine. It builds its monitor with the same factory as ``analysis_node``
(:func:`carbody_monitor.analysis.factory.setup_monitor`) and feeds it the bag's messages with the stream's
own times, so it reaches the same peaks, states and estimates as ``analysis_node`` live or fed by
``player_node`` on the same data.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from carbody_monitor import contract
from carbody_monitor.analysis.factory import MonitorSetup, setup_monitor
from carbody_monitor.analysis.ingest import ImuBatcher
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.analysis.report import Report, peak_label
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import Bag, RawMessage, open_bag
from carbody_monitor.contract import BLOCK, DIAG, FLOAT64, IMU
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.offline.bag_stream import accel_topics, bag_identity, stream_description, topic_of
from carbody_monitor.offline.results import BagAnalysis, BagFailure, SpeedSummary, Trend, TruthRecord
from carbody_monitor.wire.diagnostics import StreamIdentity, StreamInfo, parse_truth
from carbody_monitor.wire.messages import decode_block, decode_diagnostics, decode_float64, decode_imu, decode_rotor


@dataclasses.dataclass
class _Prepared:
    bag: Bag
    topics: dict[str, str]  # channel -> topic
    info: dict[str, StreamInfo]
    params: AnalysisParams
    identity: StreamIdentity
    setup: MonitorSetup
    warnings: list[str]


def prepare(
    path: str, analysis_config: str | None, vehicle_config: str | None, overrides: dict[str, Any] | None
) -> _Prepared:
    """Open the bag and resolve what its analysis is made of (rate, format, channels, vehicle, monitor)."""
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
    params = load_analysis_params(analysis_config, overrides=ov)
    identity, declared = bag_identity(bag, stream_ident, warnings)
    ident = identity or StreamIdentity()
    setup = setup_monitor(params, declared, ident.vehicle_car or None, ident.monitored or None)
    return _Prepared(bag, topics, info, params, ident, setup, warnings)


class _Feed:
    """Feeds one bag's messages to a monitor and keeps the trends, the truth and the speed."""

    def __init__(self, prep: _Prepared, progress: bool) -> None:
        self.prep = prep
        self.monitor: Monitor = prep.setup.monitor()
        if prep.info:  # the stream's declared start: times count from it however late the recording began
            self.monitor.set_stream_start(min(si.start_time_ns for si in prep.info.values()) * 1e-9)
        bag = prep.bag
        self.by_topic = {t: c for c, t in prep.topics.items()}
        self.speed_topic = topic_of(bag, contract.SPEED_TOPIC, FLOAT64)
        self.truth_topic = topic_of(bag, contract.TRUTH_TOPIC, DIAG)
        self.rotor_topics = {t: i for t in bag.topics if (i := contract.item_of_rotor_topic(t))}
        self.trends = {name: Trend() for name in self.monitor.items}
        self.truth: list[TruthRecord] = []
        self.speeds = SpeedSummary()
        self.batcher = ImuBatcher()
        self.decode_errors: dict[str, int] = {}
        self.progress = progress
        self.n_msgs = 0
        self.n_total = sum(bag.topics[t].count for t in prep.topics.values())

    @property
    def wanted(self) -> list[str]:
        return [*self.prep.topics.values(), *(t for t in (self.speed_topic, self.truth_topic) if t), *self.rotor_topics]

    def report(self, now: float, final: bool = False) -> Report:
        """The monitor's report at ``now``; each new analysed epoch adds a point to the trends."""
        r = self.monitor.update(now, final)
        last = next(iter(self.trends.values())).t[-1:] if self.trends else []
        if r.data_time_s > 0 and last != [r.data_time_s]:
            for name, it in r.items.items():
                self.trends[name].add(r.data_time_s, it)
        return r

    def feed(self, m: RawMessage, now: float) -> None:
        """One message (a message that does not decode is counted per topic, never fatal)."""
        try:
            self._feed(m, now)
        except Exception:
            self.decode_errors[m.topic] = self.decode_errors.get(m.topic, 0) + 1

    def _feed(self, m: RawMessage, now: float) -> None:
        mon = self.monitor
        if m.topic in self.by_topic:
            ch = self.by_topic[m.topic]
            self.n_msgs += 1
            if m.msgtype == BLOCK:
                x, declared = decode_block(m.data)
                seq = m.sequence or None
                si = self.prep.info.get(ch)
                t_first = si.block_start_s(seq) if si is not None and seq is not None else None
                mon.feed_block(ch, x, now, seq=seq, declared_size=declared, t_first=t_first)
            elif (batch := self.batcher.add(ch, *decode_imu(m.data))) is not None:
                mon.feed_imu(ch, *batch, now)
            if self.progress and self.n_msgs % 20000 == 0:
                print(f"{self.prep.bag.path}: {100 * self.n_msgs / max(self.n_total, 1):.0f} %", file=sys.stderr)
        elif m.topic == self.speed_topic:
            v = decode_float64(m.data)
            mon.set_speed(v, now)
            self.speeds.add(v, now)
        elif m.topic in self.rotor_topics:
            t_ref, f_ref, _ = decode_rotor(m.data)
            mon.set_rotor_hz(self.rotor_topics[m.topic], f_ref, t_ref)
        elif m.topic == self.truth_topic:
            self.truth.append((now, parse_truth(decode_diagnostics(m.data)[1])))

    def drain(self, now: float) -> None:
        for ch, stamps, zs in self.batcher.drain():
            self.monitor.feed_imu(ch, stamps, zs, now)


def analyze_bag(
    path: str,
    analysis_config: str | None = None,
    vehicle_config: str | None = None,
    overrides: dict[str, Any] | None = None,
    progress: bool = False,
) -> BagAnalysis:
    """Analyse one bag.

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
    identity), else the packaged configuration's. Every time in the result counts from the stream's first
    sample (``report.stream_start_s``).
    """
    prep = prepare(path, analysis_config, vehicle_config, overrides)
    feed = _Feed(prep, progress)
    t0: float | None = None
    next_report = 0.0
    now = 0.0
    for m in prep.bag.messages(feed.wanted):
        now = m.log_time_ns * 1e-9
        if t0 is None:
            t0, next_report = now, now + prep.params.report_period_s
        while now >= next_report:
            feed.report(next_report)
            next_report += prep.params.report_period_s
        feed.feed(m, now)
    feed.drain(now)
    if t0 is None:
        raise BagError(f"{path}: the accelerometer topics hold no message")
    rep = feed.report(now, final=True)
    return _result(prep, feed, rep, now - t0)


def _result(prep: _Prepared, feed: _Feed, rep: Report, duration_s: float) -> BagAnalysis:
    start = rep.stream_start_s if rep.stream_start_s is not None else 0.0
    warnings = prep.warnings + [w for w in prep.bag.warnings if w not in prep.warnings]  # losses met reading
    if feed.decode_errors:
        warnings.append(
            f"{sum(feed.decode_errors.values())} messages could not be decoded and were skipped: "
            + ", ".join(f"{t} {n}" for t, n in sorted(feed.decode_errors.items()))
        )
    speeds = feed.speeds
    speed = SpeedSummary(speeds.values_mps, None if speeds.first_s is None else speeds.first_s - start)
    losses = dataclasses.replace(prep.bag.loss_report(), undecodable=dict(feed.decode_errors))
    source = "stream_info" if prep.info else "custom_data" if prep.bag.sample_rate_hz() else "configuration"
    return BagAnalysis(
        bag=str(prep.bag.path),
        report=rep,
        topics=prep.topics,
        trends={n: t for n, t in feed.trends.items() if any(np.isfinite(t.amplitude))},
        truth=[(t - start, d) for t, d in feed.truth],
        identity=prep.identity,
        vehicle_source=prep.setup.vehicle_source,
        speed=speed,
        params=prep.params,
        sample_rate_source=source,
        duration_s=duration_s,
        warnings=warnings,
        losses=losses,
        baselines={n: by for n, by in feed.monitor.baselines().items() if by},
        custom_data={k: v for k, v in prep.bag.custom_data.items() if k != contract.CustomKey.VEHICLE_CONFIG},
    )


def analyze_safe(args: tuple[str, str | None, str | None, dict[str, Any] | None, bool]) -> BagAnalysis | BagFailure:
    """:func:`analyze_bag` for a worker process: a user error comes back as a :class:`BagFailure`."""
    try:
        return analyze_bag(*args)
    except CarbodyMonitorError as exc:
        return BagFailure(args[0], str(exc))


def write_figures(result: BagAnalysis, out: Path) -> list[Path]:
    """PSDs with labelled peaks and the 1× trends with alarm states of one analysed bag."""
    from carbody_monitor.plots.figures import psd_figure, trend_figure

    stem = Path(result.bag).name
    rep = result.report
    sel = rep.f_hz <= 200
    psd = {result.topics[c]: ch.psd[sel] for c, ch in rep.channels.items() if ch.psd is not None}
    peaks = {
        result.topics[c]: [(a.peak.frequency_hz, peak_label(a.source, a.harmonic)) for a in ch.peaks[:6]]
        for c, ch in rep.channels.items()
    }
    paths = [psd_figure(rep.f_hz[sel], psd, peaks, out / f"{stem}_psd.png", f"{stem}: PSD with identified peaks")]
    if result.trends:
        trends = {
            n: dataclasses.asdict(t) | {"error_level_gm": result.error_level_gm, "truth": result.truth_series(n)}
            for n, t in result.trends.items()
        }
        paths.append(trend_figure(trends, out / f"{stem}_trend.png", f"{stem}: 1x trend and alarm states"))
    return paths
