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
import math
import sys
from typing import Any

import numpy as np

from carbody_monitor import contract
from carbody_monitor.analysis.factory import MonitorSetup, setup_monitor
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params, with_overrides
from carbody_monitor.analysis.report import Report
from carbody_monitor.analysis.timebase import RateFit
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import Bag, RawMessage, open_bag
from carbody_monitor.contract import BLOCK, DIAG, FLOAT64, IMU, TopicRole
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.offline.bag_stream import bag_identity, stream_description, topic_of
from carbody_monitor.offline.chunk_feed import ChunkError, feed_chunks, reports_due
from carbody_monitor.offline.results import BagAnalysis, BagFailure, SpeedSummary, Trend, TruthRecord
from carbody_monitor.offline.topics import channel_topics, rotor_topics, speed_topic, stamped_rate
from carbody_monitor.wire.diagnostics import StreamIdentity, StreamInfo, parse_truth
from carbody_monitor.wire.imu_cdr import decode_batch
from carbody_monitor.wire.messages import decode_block, decode_diagnostics, decode_float64, decode_rotor, decode_speed

IMU_BATCH = 512  #: per-sample Imu messages decoded together (numpy at fixed offsets)
MAX_CATCHUP = 100  #: reports made at most between two messages (data between them cannot change more often)


@dataclasses.dataclass
class _Prepared:
    bag: Bag
    roles: dict[str, TopicRole]  # channel -> topic and axis
    info: dict[str, StreamInfo]
    params: AnalysisParams
    identity: StreamIdentity
    setup: MonitorSetup
    warnings: list[str]
    rate_source: str  # stream_info, stamps, custom_data or configuration
    rate_fit: RateFit | None = None

    @property
    def topics(self) -> dict[str, str]:
        return {c: r.topic for c, r in self.roles.items()}


def _rate(bag: Bag, roles: dict[str, TopicRole], info: dict[str, StreamInfo], p: AnalysisParams,
          imu: bool) -> tuple[float | None, str, RateFit | None]:
    """The channels' one sample rate and where it comes from; channels at different rates are a BagError."""
    if info:
        rates = {c: si.sample_rate_hz for c, si in info.items() if c in roles}
        source = "stream_info"
        fit = None
    elif imu:
        fits = {c: stamped_rate(bag, r.topic) for c, r in roles.items()}
        rates = {c: f.rate_hz for c, f in fits.items()}
        source, fit = "stamps", next(iter(fits.values()))
    else:
        fs = bag.sample_rate_hz()
        return fs, ("custom_data" if fs else "configuration"), None
    if not rates:
        return None, "configuration", None
    ref = next(iter(rates.values()))
    if any(abs(r / ref - 1) > p.rate_tolerance for r in rates.values()):
        listed = ", ".join(f"{c} {r:.5g} Hz" for c, r in rates.items())
        raise BagError(f"{bag.path}: the channels run at different rates ({listed}); "
                       "analyse them separately (--topic ROLE=TOPIC)")
    return ref, source, fit


def prepare(
    path: str, analysis_config: str | None, vehicle_config: str | None, overrides: dict[str, Any] | None
) -> _Prepared:
    """Open the bag and resolve what its analysis is made of (topics, rate, format, channels, monitor)."""
    bag = open_bag(path)
    bag.scan()
    ov = dict(overrides or {})
    if vehicle_config:
        ov["vehicle_config"] = vehicle_config
    base = load_analysis_params(analysis_config, overrides=ov)
    roles = channel_topics(bag, base)
    warnings = list(bag.warnings)
    info, stream_ident = stream_description(bag, warnings)
    imu = {bag.topics[r.topic].msgtype for r in roles.values()} == {IMU}
    fs, source, fit = _rate(bag, roles, info, base, imu)
    said = {"format": "imu" if imu else "block", "channels": tuple(roles)} | ({"sample_rate_hz": fs} if fs else {})
    if source == "configuration":
        warnings.append(f"the bag does not say its rate: {base.sample_rate_hz:g} Hz of the configuration used")
    params = with_overrides(base, {k: v for k, v in said.items() if k not in ov}, analysis_config)  # the bag's
    identity, declared = bag_identity(bag, stream_ident, warnings)
    ident = identity or StreamIdentity()
    setup = setup_monitor(params, declared, ident.vehicle_car or None, ident.monitored or None)
    if setup.machine is not None:
        missing = [s for s in setup.machine.sensors if s not in roles]
        if missing:
            raise BagError(f"{path}: the machine file reads {', '.join(missing)}, which no topic gives "
                           f"(topics: {', '.join(f'{c}={t}' for c, t in roles.items())}; map one with --topic)")
    return _Prepared(bag, roles, info, params, ident, setup, warnings, source, fit)


class _Feed:
    """Feeds one bag's messages to a monitor and keeps the trends, the truth and the speed."""

    def __init__(self, prep: _Prepared, progress: bool) -> None:
        self.prep = prep
        self.monitor: Monitor = prep.setup.monitor()
        if prep.info:  # the stream's declared start: times count from it however late the recording began
            self.monitor.set_stream_start(min(si.start_time_ns for si in prep.info.values()) * 1e-9)
        bag = prep.bag
        self.by_topic = {r.topic: c for c, r in prep.roles.items()}
        self.speed_topic = speed_topic(bag, prep.params)
        self.speed_type = bag.topics[self.speed_topic].msgtype if self.speed_topic else ""
        self.truth_topic = topic_of(bag, contract.TRUTH_TOPIC, DIAG)
        self.rotor_topics = rotor_topics(bag, self.monitor.items, prep.setup.machine)
        self.trends = {name: Trend() for name in self.monitor.items}
        self.wk2: dict[str, list[float]] = {c: [] for c in prep.roles}  # Wk RMS² of each full analysed window
        self.v_first: dict[str, float] = {}  # velocity RMS (mm/s) of each channel's first full window
        self.truth: list[TruthRecord] = []
        self.speeds = SpeedSummary()
        self.raw: dict[str, list[bytes]] = {c: [] for c in prep.roles}
        self.decode_errors: dict[str, int] = {}
        self.progress = progress
        self.n_msgs = 0
        self.n_total = sum(bag.topics[r.topic].count for r in prep.roles.values())

    @property
    def wanted(self) -> list[str]:
        return [*self.by_topic, *(t for t in (self.speed_topic, self.truth_topic) if t), *self.rotor_topics]

    def report(self, now: float, final: bool = False) -> Report | None:
        """The monitor's report at ``now``, every sample read before it fed first (so the chunk reader and the
        message reader report on the same data), made when ``final`` or after a new epoch, which adds a point to
        the trends (others would add nothing: None)."""
        self.drain(now)
        self.monitor.advance(now, final)
        t, last = self.monitor.data_seconds(), next(iter(self.trends.values())).t[-1:] if self.trends else []
        if not ((new := t > 0 and last != [t]) or final):
            return None
        r = self.monitor.report(now)  # its data_time_s is t
        if new:
            for name, it in r.items.items():
                self.trends[name].add(r.data_time_s, it)
            for c, ch in r.channels.items():
                if c in self.wk2 and ch.segments >= self.prep.params.n_averages and np.isfinite(ch.weighted_rms):
                    self.wk2[c].append(ch.weighted_rms**2)
                    self.v_first.setdefault(c, ch.velocity_rms_mm_s)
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
            else:
                self.raw[ch].append(m.data)
                if len(self.raw[ch]) >= IMU_BATCH:
                    self._imu(ch, now)
            if self.progress and self.n_msgs % 20000 == 0:
                print(f"{self.prep.bag.path}: {100 * self.n_msgs / max(self.n_total, 1):.0f} %", file=sys.stderr)
        elif m.topic == self.speed_topic:
            v, stamp = decode_speed(m.data, self.speed_type)
            mon.set_speed(v, stamp if stamp is not None else now, now)
            self.speeds.add(v, stamp if stamp is not None else now)
        elif m.topic in self.rotor_topics:
            if m.msgtype == FLOAT64:
                t_ref, f_ref = now, decode_float64(m.data)
            else:
                t_ref, f_ref, _ = decode_rotor(m.data)
            mon.set_rotor_hz(self.rotor_topics[m.topic], f_ref, t_ref)
        elif m.topic == self.truth_topic:
            self.truth.append((now, parse_truth(decode_diagnostics(m.data)[1])))

    def _imu(self, ch: str, now: float) -> None:
        stamps, x, bad = decode_batch(self.raw[ch], self.prep.roles[ch].axis)
        self.raw[ch] = []
        if bad:
            topic = self.prep.roles[ch].topic
            self.decode_errors[topic] = self.decode_errors.get(topic, 0) + bad
        if stamps.size:
            self.monitor.feed_imu(ch, stamps, x, now)

    def drain(self, now: float) -> None:
        for ch in self.raw:
            if self.raw[ch]:
                self._imu(ch, now)


def analyze_bag(
    path: str,
    analysis_config: str | None = None,
    vehicle_config: str | None = None,
    overrides: dict[str, Any] | None = None,
    progress: bool = False,
    window: tuple[float, float] | None = None,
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
        Analysis parameters to override (e.g. ``car``, ``monitored``, ``topics``, ``speed_topic``,
        ``machine_config``).
    window : (float, float), optional
        Analyse only the messages from ``start`` to ``end`` seconds after the bag's first message read.

    The sample rate is the one the stream described (``accel/stream_info`` in the bag), else for stamped
    samples the rate fitted to their stamps, else the bag's ``custom_data`` label, else the analysis
    configuration's. The vehicle, car and monitored item are what ``vehicle_config``/``overrides`` set, else
    what the bag says (its ``custom_data``, its stream's identity), else the packaged configuration's. Every
    time in the result counts from the stream's first sample (``report.stream_start_s``; with a window and
    no stream description, the window's first sample).
    """
    prep = prepare(path, analysis_config, vehicle_config, overrides)
    feed = _Feed(prep, progress)
    fast = None
    if prep.bag.check_crcs:
        try:
            fast = feed_chunks(prep, feed, window, _reports_until)
        except ChunkError as exc:  # a damaged chunk: the general reader counts what is lost
            prep = prepare(path, analysis_config, vehicle_config, overrides)
            prep.bag.warnings.append(f"{exc}; read message by message")
            feed = _Feed(prep, progress)
            fast = None
    if fast is not None:
        t0, now, t_last = fast
    else:
        t0, now, t_last = _feed_messages(prep, feed, window)
    feed.drain(now)
    if t0 is None:
        raise BagError(f"{path}: the accelerometer topics hold no message")
    rep = feed.report(now, final=True)
    assert rep is not None  # a final report is always made
    _check_long_enough(prep, feed.monitor, rep, window)
    duration = min(t_last, t0 + window[1]) - t0 - window[0] if window else t_last - t0
    return _result(prep, feed, rep, max(duration, 0.0))


def _feed_messages(prep: _Prepared, feed: _Feed, window: tuple[float, float] | None) -> tuple[Any, float, float]:
    """The general path: every message in stored order (any layout, damaged files)."""
    t0: float | None = None
    next_report, now, t_last = 0.0, 0.0, -math.inf
    for m in prep.bag.messages(feed.wanted):
        now = m.log_time_ns * 1e-9
        t_last = max(t_last, now)
        if t0 is None:
            t0 = now
            next_report = now + (window[0] if window else 0.0) + prep.params.report_period_s
        if window is not None and not (t0 + window[0] <= now < t0 + window[1]):
            if now >= t0 + window[1]:
                break
            continue
        if now >= next_report:
            next_report = _reports_until(feed, next_report, now, prep.params.report_period_s)
        feed.feed(m, now)
    return t0, now, t_last


def _reports_until(feed: _Feed, next_report: float, now: float, period: float) -> float:
    """The reports due before ``now`` (one per ``period``), at most ``MAX_CATCHUP`` of them: a jump of the log
    time (a message stamped 2^64 - 1 ns) is one report, not billions. Returns the next report's time."""
    due = reports_due(next_report, now, period)
    for k in range(min(due, MAX_CATCHUP)):
        feed.report(next_report + k * period)
    return next_report + due * period


def _check_long_enough(prep: _Prepared, mon: Monitor, rep: Report, window: tuple[float, float] | None) -> None:
    """A bag too short for one averaged spectrum: a one-line BagError saying how much data it needs."""
    if any(c.segments for c in rep.channels.values()):
        return
    wp = mon.welch_params
    have = max((c.data_time_s for c in rep.channels.values() if np.isfinite(c.data_time_s)), default=np.nan)
    have -= rep.stream_start_s or 0.0
    where = f" in --window {window[0]:g}:{window[1]:g}" if window else ""
    raise BagError(
        f"{prep.bag.path}: too short: {max(have, 0.0):.1f} s of data{where}, at least {wp.nperseg / wp.fs:.1f} s "
        f"needed at {wp.resolution_hz:.3g} Hz resolution ({wp.span_samples / wp.fs:.1f} s for a full average; "
        "a coarser resolution_hz needs less)"
    )


def _result(prep: _Prepared, feed: _Feed, rep: Report, duration_s: float) -> BagAnalysis:
    start = rep.stream_start_s if rep.stream_start_s is not None else 0.0
    warnings = prep.warnings + [w for w in prep.bag.warnings if w not in prep.warnings]  # losses met reading
    if feed.decode_errors:
        warnings.append(
            f"{sum(feed.decode_errors.values())} messages could not be decoded and were skipped: "
            + ", ".join(f"{t} {n}" for t, n in sorted(feed.decode_errors.items()))
        )
    first = feed.speeds.first_s
    speed = SpeedSummary(feed.speeds.values_mps, None if first is None else first - start)
    losses = dataclasses.replace(prep.bag.loss_report(), undecodable=dict(feed.decode_errors))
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
        sample_rate_source=prep.rate_source,
        duration_s=duration_s,
        warnings=warnings,
        losses=losses,
        baselines={n: by for n, by in feed.monitor.baselines().items() if by},
        record_wk_rms={c: float(np.sqrt(np.mean(v))) if v else float("nan") for c, v in feed.wk2.items()},
        velocity_first_mm_s=dict(feed.v_first),
        custom_data={k: v for k, v in prep.bag.custom_data.items() if k != contract.CustomKey.VEHICLE_CONFIG},
    )


def analyze_safe(args: tuple[Any, ...]) -> BagAnalysis | BagFailure:
    """:func:`analyze_bag` for a worker process: a user error comes back as a :class:`BagFailure`."""
    try:
        return analyze_bag(*args)
    except CarbodyMonitorError as exc:
        return BagFailure(args[0], str(exc))
