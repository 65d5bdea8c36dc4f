"""The condition monitor: channels in, a :class:`~carbody_monitor.analysis.report.Report` out.

:class:`Monitor` is what the analysis node, the offline ``analyze``, the fleet and the benchmarks run (all of them
build it with :mod:`carbody_monitor.analysis.factory`). It is assembled from parts, each in its own module:

- ingest and health (:mod:`~carbody_monitor.analysis.ingest`): blocks or stamped IMU samples per
  channel, checked, into streaming Welch PSDs snapshotted at fixed points of the data clock;
- spectra and lines (:mod:`~carbody_monitor.analysis.lines`): peaks, attribution, comfort values;
- the items (:mod:`~carbody_monitor.analysis.items`), their detectors (:mod:`~carbody_monitor.analysis.detectors`),
  the report (:mod:`~carbody_monitor.analysis.report`);
- what it watches (:mod:`~carbody_monitor.analysis.subjects`): a car of the vehicle model, or machines of a
  machine file, whose items are followed by order tracks (:mod:`~carbody_monitor.analysis.orders`).

**Any rate.** The grid (:func:`~carbody_monitor.analysis.epochs.analysis_grid`) is set in Hz resolution and
fractions, not samples; a stream above ``max_analysis_rate_hz`` is decimated through an anti-alias filter.

**One answer whatever the path.** The snapshots of all channels at one point of the data clock (an
*epoch*) are analysed together, in data-time order, once every channel delivered it (or moved past it);
the speed and the tachometer references are read at the epoch's time. So the live node (whatever the
load and the order its callbacks run in), a replay and the offline analysis of the same data reach the
same states at the same data times. Time is the data's (seconds of the stream's clock), never the wall
clock; every time a report gives counts from the stream's first sample.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.bearing_watch import BearingWatch
from carbody_monitor.analysis.catalogue import Catalogue
from carbody_monitor.analysis.epochs import DataClock, Snapshot, analysis_grid
from carbody_monitor.analysis.ingest import ChannelInput
from carbody_monitor.analysis.items import ItemWatch, LineTester
from carbody_monitor.analysis.lines import LineAnalysis, Spectrum
from carbody_monitor.analysis.machine_items import MachineItemWatch, order_trackers
from carbody_monitor.analysis.orders import OrderTracker
from carbody_monitor.analysis.params import LIVE, AnalysisParams
from carbody_monitor.analysis.references import SpeedInput, TimedValues
from carbody_monitor.analysis.report import ChannelReport, ItemReport, Report
from carbody_monitor.analysis.reporting import channel_report, short_of
from carbody_monitor.analysis.subjects import CarSubject, Subject
from carbody_monitor.analysis.trend import Baseline
from carbody_monitor.analysis.unbalance import Influence
from carbody_monitor.contract import EQUIPMENT, FLOOR, OK, STALE, kmh
from carbody_monitor.model.vehicle import VehicleConfig

MOVING_KMH = 5.0  #: above this speed the track excites the car's modes
MAX_LAG_S = 30.0  #: an epoch waits at most this much newer data for a channel that stopped delivering


@dataclasses.dataclass
class _Analysed:
    spectrum: Spectrum | None = None
    psd: NDArray[np.float64] | None = None
    segments: int = 0


class Monitor:
    """Streaming condition monitor of one car or machine set.

    Parameters
    ----------
    params : AnalysisParams
    subject : Subject or VehicleConfig
        What is watched (:mod:`~carbody_monitor.analysis.subjects`); a vehicle configuration is its car
        (with ``catalogue`` and ``calibration``).
    catalogue : Catalogue, optional
        With a vehicle configuration: which fitted items to watch.
    baselines : dict, optional
        item → sensor → :class:`Baseline` to use instead of learning.
    calibration : dict, optional
        With a vehicle configuration: (item, sensor) → measured :class:`Influence` instead of the model's FRF.
    input_rate_hz : float, optional
        The channels' sample rate (Hz) when it is not the parameters' ``sample_rate_hz`` (e.g. from the stamps).
    """

    def __init__(
        self,
        params: AnalysisParams,
        subject: Subject | VehicleConfig,
        catalogue: Catalogue | None = None,
        baselines: dict[str, dict[str, Baseline]] | None = None,
        calibration: dict[tuple[str, str], Influence] | None = None,
        input_rate_hz: float | None = None,
    ) -> None:
        if isinstance(subject, VehicleConfig):
            if catalogue is None:
                raise TypeError("a Monitor of a vehicle configuration needs its catalogue")
            subject = CarSubject(subject, catalogue, calibration)
        self.subject: Subject = subject
        self.grid = analysis_grid(params, input_rate_hz or params.sample_rate_hz)
        f_max = self.grid.f_max_hz
        self.p = params if params.f_max_hz <= f_max else dataclasses.replace(params, f_max_hz=f_max)
        self.monitored = subject.monitored
        self.watched = subject.watched
        self.welch_params = wp = self.grid.welch
        self.f = wp.frequencies()  # the fixed PSD grid, Hz
        self.modes = subject.modes(wp.resolution_hz, self.p.f_max_hz)
        self.lines = LineAnalysis(self.f, self.p, self.watched, subject.order_tolerance_hz, self.modes)
        self.test = LineTester(wp, self.p)
        self.estimator = subject.estimator
        self.mount = subject.mount(self.p, self.f, wp)
        self.clock = DataClock()
        self.inputs: dict[str, ChannelInput] = {}
        self.analysed: dict[str, _Analysed] = {}
        self.items: dict[str, ItemWatch] = {w.name: subject.item_watch(w, self.p) for w in self.watched}
        self.rotor_refs: dict[str, TimedValues] = {n: TimedValues() for n in self.items}
        self.trackers: dict[str, OrderTracker] = order_trackers(self.items, wp, self.p, self.rotor_refs)
        for c in subject.channels(self.p):
            self._input(c)
        self.bearings = {  # an envelope watch per item with a bearing geometry, on its sensor's full rate
            n: BearingWatch(n, s, spec, self.p, self.items[n].f_nominal).attach(self._input(s), self.clock)
            for n, (s, spec) in subject.bearings().items()
        }
        for name, by in (baselines or {}).items():
            if name in self.items:
                self.items[name].judge.growth.load_baselines(by)
        self.queue: dict[int, dict[str, Snapshot]] = {}  # epoch -> channel -> snapshot, not yet analysed
        self.speed = SpeedInput()
        self.t_data: float | None = None  # data time of the last epoch analysed (s, the stream's clock)
        self.version = 0  # counts the changes of what the items' reports show, but their channels' staleness
        self._item_reports: dict[str, tuple[tuple[Any, ...], ItemReport]] = {}  # item -> (what it shows, it)

    @property
    def vehicle(self) -> VehicleConfig | None:
        """The car's vehicle configuration (None for machines)."""
        return self.subject.vehicle if isinstance(self.subject, CarSubject) else None

    @property
    def input_rate_hz(self) -> float:
        return self.grid.input_rate_hz

    def retune(self, params: AnalysisParams) -> None:
        """Apply new live settings (structural settings stay as they were)."""
        self.p = dataclasses.replace(self.p, **{k: getattr(params, k) for k in LIVE})
        self.version += 1
        self.lines.retune(self.p)
        self.test.retune(self.p)
        for it in self.items.values():
            it.judge.retune(self.p)
        if self.mount is not None:
            self.mount.retune(self.p.mount_change, self.p.mount_broken)

    @property
    def stream_start_s(self) -> float | None:
        """Data time of the stream's first sample (s), None before any data."""
        return self.clock.origin_s

    def set_stream_start(self, t_s: float) -> None:
        """The stream's declared start (``accel/stream_info``): the origin of every time, however late this
        monitor joined. Ignored once data arrived (the origin is then already that of the data)."""
        if not any(ch.started for ch in self.inputs.values()) and math.isfinite(t_s):
            self.clock.declare(t_s)

    # ------------------------------------------------------------------ input
    def _input(self, name: str) -> ChannelInput:
        if name not in self.inputs:
            self.inputs[name] = ChannelInput(name, self.welch_params, self.p, self._on_spectra, self.clock, self.grid.q)
            self.analysed[name] = _Analysed()
        return self.inputs[name]

    def feed_block(self, channel: str, samples: Any, now: float, seq: int | None = None,
                   declared_size: int | None = None, t_first: float | None = None) -> None:
        """A block of ``channel`` received at ``now`` (see :meth:`ChannelInput.feed_block`)."""
        self._input(channel).feed_block(samples, now, seq, declared_size, t_first)

    def feed_blocks(self, channel: str, run: Any, lo: int = 0, hi: int | None = None) -> int:  # see ChannelInput
        return self._input(channel).feed_blocks(run, lo, hi)

    def _on_spectra(self, channel: str, spectra: Any, first_start: int) -> None:
        """New Welch segments of a channel: the floor's and equipment's paired for the mount, held for order tracks."""
        if self.mount is not None and channel in (FLOOR, EQUIPMENT):
            self.mount.add("base" if channel == FLOOR else "item", spectra, first_start)
        for name, tr in self.trackers.items():
            it = self.items[name]
            if isinstance(it, MachineItemWatch) and it.item is not None and it.item.sensor == channel:
                tr.queue(spectra, first_start, self.clock.origin_s or 0.0)

    def feed_imu(self, channel: str, stamps_s: Any, z: Any, now: float) -> None:
        """Stamped samples (s, m/s² including gravity) of ``channel``, received at ``now``."""
        self._input(channel).feed_imu(stamps_s, z, now)

    def report_malformed(self, channel: str, n: int, now: float) -> None:
        """``n`` messages of ``channel`` that could not be decoded (reported on its diagnostics)."""
        if n > 0:
            self._input(channel).health.report("malformed", now, n)

    def set_rotor_hz(self, item: str, f_hz: Any, t: Any) -> None:
        """Rotor frequency of ``item`` (Hz) from a tachometer, valid at data time ``t`` (s); arrays of them in order."""
        f, ts = np.atleast_1d(np.asarray(f_hz, np.float64)), np.atleast_1d(np.asarray(t, np.float64))
        if item in self.items and (ok := np.isfinite(f) & (f > 0) & np.isfinite(ts)).any():
            self.rotor_refs[item].extend(ts[ok].tolist(), f[ok].tolist())

    def set_speed(self, speed_mps: float, t: float, now: float | None = None) -> None:
        """Vehicle speed (m/s) valid at data time ``t``, received at ``now`` (the caller's clock, default
        ``t``: a stamped speed is in the data's clock, its freshness in the caller's); bad values are ignored."""
        self.speed.add(speed_mps, t, now)

    def set_speeds(self, speeds_mps: Any, t: Any) -> None:
        """:meth:`set_speed` of each speed (m/s) at its data time ``t`` (s, in time order, each received then)."""
        self.speed.extend(speeds_mps, t)

    # ------------------------------------------------------------------ analysis
    def update(self, now: float, final: bool = False) -> Report:
        """:meth:`advance` to ``now`` and report the state then (the caller's clock)."""
        self.advance(now, final)
        return self.report(now)

    def advance(self, now: float, final: bool = False) -> None:
        """Analyse the epochs every channel has delivered by ``now``; ``final`` (the end of a record): place the
        samples held for the stamps' look-ahead and analyse every epoch received, complete or not."""
        if final:
            for ch in self.inputs.values():
                ch.flush(now)
        for name, ch in self.inputs.items():
            for snap in ch.take_pending():
                self.queue.setdefault(snap.epoch, {})[name] = snap
        while self.queue:
            epoch = min(self.queue)
            if not final and not self._ready(epoch):
                break
            self._analyse_epoch(self.queue.pop(epoch))
        if final:
            for tr in self.trackers.values():
                tr.advance(math.inf)

    def _ready(self, epoch: int) -> bool:
        """Every channel that delivers data either has this epoch or is past it (a gap: it never will)."""
        snaps = self.queue[epoch]
        lag = round(MAX_LAG_S * self.welch_params.fs)
        for name, ch in self.inputs.items():
            if name in snaps or not ch.started or ch.analysis_next >= epoch:
                continue
            if max(self.queue) - epoch < lag:
                return False
        return True

    def _analyse_epoch(self, snaps: dict[str, Snapshot]) -> None:
        t_end = next(iter(snaps.values())).t_end
        timeout = self.p.speed_timeout_s
        self.version += 1
        v = self.speed.values.at(t_end, timeout, lead_s=0.5)
        speed_kmh = kmh(v) if v is not None else None
        for tr in self.trackers.values():
            tr.advance(t_end)
        for it in self.items.values():  # a tachometer reference is the best evidence of a rotor's frequency
            it.use_reference(self.rotor_refs[it.name].at(t_end, timeout))
        res = self.welch_params.resolution_hz
        own = {n: self.subject.own_sensor(n) for n in self.items}
        # the items' own sensors first: the rotor frequencies they measure place the 1x of the other channels
        names = sorted(snaps, key=lambda c: c not in own.values())
        tones = self.lines.tones([snaps[c].psd for c in names], [snaps[c].segments for c in names])
        for name, found in zip(names, tones, strict=True):
            snap = snaps[name]
            for it in self.items.values():
                if own[it.name] == name:
                    it.locate(snap.psd, snap.segments, self.test, res, t_end)
                elif own[it.name] is None and it.evidence != "rotor_speed":
                    it.evidence = "nominal"
            refs = {n: it.frequency_hz for n, it in self.items.items() if it.evidence != "nominal"}
            moving = speed_kmh is not None and speed_kmh > MOVING_KMH
            spectrum = self.lines.analyse(snap.psd, found, refs, moving)
            self.analysed[name] = _Analysed(spectrum, snap.psd, snap.segments)
        self.t_data = t_end
        self._update_mount(next(iter(snaps.values())).epoch)
        full = {n: (a.psd, a.segments) for n, a in self.analysed.items() if a.psd is not None and self._full(n)}
        for it in self.items.values():
            sensors = self.sensors_of(it.name)
            it.measure(full, sensors, self.test, res, self.estimator, it.name == self.monitored)
            if it.name in self.bearings:
                it.bearing = self.bearings[it.name].at(t_end, it.frequency_hz)
            it.observe(t_end, speed_kmh, self._learn_from())

    def _update_mount(self, epoch: int) -> None:
        """Identify the monitored item's mount (:meth:`CarSubject.update_mount`)."""
        if self.mount is not None and self.t_data is not None and isinstance(self.subject, CarSubject):
            it = self.items.get(self.monitored)
            self.subject.update_mount(self.mount, epoch, self.t_data, it.frequency_hz if it else math.nan)

    def _learn_from(self) -> float | None:
        """Data time baselines are learned from: the first full averaged window after the stream's start."""
        if self.clock.origin_s is None:
            return None
        return self.clock.origin_s + self.welch_params.span_samples / self.welch_params.fs

    def _full(self, sensor: str) -> bool:
        a = self.analysed.get(sensor)
        return a is not None and a.spectrum is not None and a.segments >= self.p.n_averages

    # ------------------------------------------------------------------ report
    def data_seconds(self) -> float:
        """Data analysed so far, s from the stream start."""
        if self.t_data is None or self.clock.origin_s is None:
            return 0.0
        return self.t_data - self.clock.origin_s

    def _speed_status(self, now: float) -> str:
        return STALE if self.speed.stale(now, self.p.speed_timeout_s) else OK

    def report(self, now: float) -> Report:
        """The state at ``now`` (the caller's clock) of what has been analysed (see :meth:`advance`)."""
        channels = {n: self._channel_report(n, ch, now) for n, ch in self.inputs.items()}
        items = {n: self._item_report(it, channels) for n, it in self.items.items()}
        origin = self.clock.origin_s or 0.0
        return Report(
            now, channels, items, self._speed_status(now), self.speed.latest_mps, self.f,
            self.grid.input_rate_hz, self.clock.origin_s, self.data_seconds(), self.subject.name, self.monitored,
            analysis_rate_hz=self.grid.rate_hz, f_max_hz=self.p.f_max_hz, subject=self.subject.kind,
            tracks={n: tr.to_json(origin) for n, tr in self.trackers.items()},
        )

    def _channel_report(self, name: str, ch: ChannelInput, now: float) -> ChannelReport:
        an = self.analysed[name]
        return channel_report(name, ch, an.spectrum, an.psd, an.segments, self.p.machine_class, now)

    def _short_of(self, it: ItemWatch, sensors: tuple[str, ...]) -> str:
        """Why no line test could be made (see :func:`~carbody_monitor.analysis.reporting.short_of`)."""
        if it.tests:
            return ""
        have = max((ch.data_time - (self.clock.origin_s or 0.0) for ch in self.inputs.values() if ch.started),
                   default=0.0)
        return short_of(it.f_nominal, any(self._full(s) for s in sensors), float(self.f[-1]), have, self.welch_params)

    def sensors_of(self, item: str, channels: Any = None) -> tuple[str, ...]:
        """The sensors that see ``item`` among ``channels`` (default: the monitor's), best evidence first."""
        return self.subject.sensors_of(item, self.inputs if channels is None else channels)

    def _item_report(self, it: ItemWatch, channels: dict[str, ChannelReport]) -> ItemReport:
        sensors = self.sensors_of(it.name)
        sensor = it.sensor_used or (sensors[0] if sensors else FLOOR)
        status = it.judge.status
        if sensor not in channels or channels[sensor].status == STALE:
            status = STALE
        key = (self.version, sensors, status, short := self._short_of(it, sensors), self.clock.origin_s)
        if (kept := self._item_reports.get(it.name)) is not None and kept[0] == key:
            return kept[1]
        mount = self.mount.to_json() if self.mount is not None and it.name == self.monitored else {}
        error_level = self.p.limit_gm * (1 + self.p.error_margin)
        rep = it.report(sensors, status, error_level, self.clock.origin_s or 0.0, mount, short)
        self._item_reports[it.name] = (key, rep)
        return rep

    def baselines(self) -> dict[str, dict[str, Baseline]]:
        """Learned baselines (item → sensor), to save and load later."""
        return {n: it.judge.growth.baselines() for n, it in self.items.items()}
