"""The condition monitor: channels in, a :class:`~carbody_monitor.analysis.report.Report` out.

:class:`Monitor` is what the analysis node, the offline ``analyze``, the fleet and the benchmarks run (all
of them build it with :mod:`carbody_monitor.analysis.factory`). It is assembled from parts, each in its
own module:

- ingest and health (:mod:`~carbody_monitor.analysis.ingest`): blocks or stamped IMU samples per
  channel, checked, into streaming Welch PSDs snapshotted at fixed points of the data clock;
- spectra and lines (:mod:`~carbody_monitor.analysis.lines`): peaks, attribution, comfort values;
- the items (:mod:`~carbody_monitor.analysis.items`) and their detectors
  (:mod:`~carbody_monitor.analysis.detectors`);
- the report (:mod:`~carbody_monitor.analysis.report`).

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

from carbody_monitor.analysis.catalogue import Catalogue
from carbody_monitor.analysis.comfort import iso10816_zone
from carbody_monitor.analysis.detectors import ItemJudge
from carbody_monitor.analysis.ingest import ChannelInput, DataClock, Snapshot
from carbody_monitor.analysis.items import ItemWatch, LineTester
from carbody_monitor.analysis.lines import LineAnalysis, Spectrum, item_sensors
from carbody_monitor.analysis.modes import car_modes
from carbody_monitor.analysis.mount import MountTracker
from carbody_monitor.analysis.params import LIVE, AnalysisParams
from carbody_monitor.analysis.references import TimedValues
from carbody_monitor.analysis.report import ChannelReport, ItemReport, Report, peak_label
from carbody_monitor.analysis.spectrum import WelchParams
from carbody_monitor.analysis.trend import Baseline
from carbody_monitor.analysis.unbalance import Influence, UnbalanceEstimator
from carbody_monitor.contract import EQUIPMENT, FLOOR, ITEM_SENSORS, OK, STALE, kmh
from carbody_monitor.model.vehicle import VehicleConfig

Array = NDArray[np.float64]
MOVING_KMH = 5.0  #: above this speed the track excites the car's modes
MOUNT_REFIT_SEGMENTS = 16  #: new segment pairs between two fits of the mount (about 32 s at 8192/4096, 2048 Hz)
MAX_LAG_S = 30.0  #: an epoch waits at most this much newer data for a channel that stopped delivering


@dataclasses.dataclass
class _Analysed:
    spectrum: Spectrum | None = None
    psd: Array | None = None
    segments: int = 0


class Monitor:
    """Streaming condition monitor of one car.

    Parameters
    ----------
    params : AnalysisParams
    vehicle : VehicleConfig
        The car as fitted (for the rotor frequencies and the unbalance estimate); ``monitored``
        carries the equipment sensor.
    catalogue : Catalogue
        Which fitted items to watch.
    baselines : dict, optional
        item → sensor → :class:`Baseline` to use instead of learning.
    calibration : dict, optional
        (item, sensor) → measured :class:`Influence` used instead of the model's FRF.
    """

    def __init__(
        self,
        params: AnalysisParams,
        vehicle: VehicleConfig,
        catalogue: Catalogue,
        baselines: dict[str, dict[str, Baseline]] | None = None,
        calibration: dict[tuple[str, str], Influence] | None = None,
    ) -> None:
        self.p = params
        self.vehicle = vehicle
        self.monitored = vehicle.monitored
        self.watched = catalogue.watch(vehicle)
        self.welch_params = WelchParams(
            params.sample_rate_hz, params.nperseg, params.noverlap, params.n_averages, params.window
        )
        self.f = self.welch_params.frequencies()  # the fixed PSD grid, Hz
        self.modes = car_modes(vehicle, self.welch_params.resolution_hz, params.f_max_hz)
        self.lines = LineAnalysis(self.f, params, self.watched, catalogue.order_tolerance_hz, self.modes)
        self.test = LineTester(self.f, params)
        self.estimator = UnbalanceEstimator(vehicle, calibration)
        self.mount: MountTracker | None = None
        mon = vehicle.monitored_item
        if not mon.rigid and FLOOR in params.channels and EQUIPMENT in params.channels:
            tol = vehicle.tolerances
            wp = self.welch_params
            self.mount = MountTracker(
                self.f, params.mount_averages, wp.hop, wp.span_samples, mon.mount_frequency, mon.xi_mount,
                0.5 * math.hypot(tol.mount_stiffness_rel, tol.equipment_mass_rel), params.mount_baseline_s,
                params.mount_change, params.mount_broken, MOUNT_REFIT_SEGMENTS,
            )
        self.clock = DataClock()
        self.inputs: dict[str, ChannelInput] = {}
        self.analysed: dict[str, _Analysed] = {}
        for c in params.channels:
            self._input(c)
        self.items = {
            w.name: ItemWatch(w.name, w.f_nominal, ItemJudge(params, self.sensors_of(w.name, ITEM_SENSORS)))
            for w in self.watched
        }
        for name, by in (baselines or {}).items():
            if name in self.items:
                self.items[name].judge.growth.load_baselines(by)
        self.queue: dict[int, dict[str, Snapshot]] = {}  # epoch -> channel -> snapshot, not yet analysed
        self.speeds = TimedValues()
        self.rotor_refs: dict[str, TimedValues] = {}
        self.speed_mps: float | None = None
        self.speed_time: float | None = None
        self.t_data: float | None = None  # data time of the last epoch analysed (s, the stream's clock)

    def retune(self, params: AnalysisParams) -> None:
        """Apply new live settings (structural settings stay as they were)."""
        self.p = dataclasses.replace(self.p, **{k: getattr(params, k) for k in LIVE})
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
            hook = self._on_spectra if name in (FLOOR, EQUIPMENT) else None
            self.inputs[name] = ChannelInput(name, self.welch_params, self.p, hook, self.clock)
            self.analysed[name] = _Analysed()
        return self.inputs[name]

    def feed_block(
        self,
        channel: str,
        samples: Any,
        now: float,
        seq: int | None = None,
        declared_size: int | None = None,
        t_first: float | None = None,
    ) -> None:
        """A block of ``channel`` received at ``now`` (see :meth:`ChannelInput.feed_block`)."""
        self._input(channel).feed_block(samples, now, seq, declared_size, t_first)

    def _on_spectra(self, channel: str, spectra: Any, first_start: int) -> None:
        """The floor's and the equipment's Welch segments, paired for the mount transmissibility."""
        if self.mount is not None:
            self.mount.add("base" if channel == FLOOR else "item", spectra, first_start)

    def feed_imu(self, channel: str, stamps_s: Any, z: Any, now: float) -> None:
        """Stamped samples (s, m/s² including gravity) of ``channel``, received at ``now``."""
        self._input(channel).feed_imu(stamps_s, z, now)

    def report_malformed(self, channel: str, n: int, now: float) -> None:
        """``n`` messages of ``channel`` that could not be decoded (reported on its diagnostics)."""
        if n > 0:
            self._input(channel).health.report("malformed", now, n)

    def set_rotor_hz(self, item: str, f_hz: float, t: float) -> None:
        """Rotor frequency of ``item`` (Hz) from a tachometer reference valid at data time ``t`` (s)."""
        if item in self.items and math.isfinite(f_hz) and f_hz > 0 and math.isfinite(t):
            self.rotor_refs.setdefault(item, TimedValues()).add(t, float(f_hz))

    def set_speed(self, speed_mps: float, now: float) -> None:
        """Vehicle speed (m/s) at ``now``; non-finite or negative values are ignored."""
        if math.isfinite(speed_mps) and speed_mps >= 0 and math.isfinite(now):
            self.speed_mps = float(speed_mps)
            self.speed_time = now
            self.speeds.add(now, float(speed_mps))

    # ------------------------------------------------------------------ analysis
    def update(self, now: float, final: bool = False) -> Report:
        """Analyse the epochs every channel has delivered and report the state at ``now`` (the caller's clock).

        ``final`` (the end of a record): analyse every epoch received, complete or not.
        """
        for name, ch in self.inputs.items():
            for snap in ch.take_pending():
                self.queue.setdefault(snap.epoch, {})[name] = snap
        while self.queue:
            epoch = min(self.queue)
            if not final and not self._ready(epoch):
                break
            self._analyse_epoch(self.queue.pop(epoch))
        return self._report(now)

    def _ready(self, epoch: int) -> bool:
        """Every channel that delivers data either has this epoch or is past it (a gap: it never will)."""
        snaps = self.queue[epoch]
        lag = round(MAX_LAG_S * self.welch_params.fs)
        for name, ch in self.inputs.items():
            if name in snaps or ch.index is None or ch.index >= epoch:
                continue
            if max(self.queue) - epoch < lag:
                return False
        return True

    def _analyse_epoch(self, snaps: dict[str, Snapshot]) -> None:
        t_end = next(iter(snaps.values())).t_end
        timeout = self.p.speed_timeout_s
        v = self.speeds.at(t_end, timeout, lead_s=0.5)
        speed_kmh = kmh(v) if v is not None else None
        for it in self.items.values():  # a tachometer reference is the best evidence of a rotor's frequency
            tacho = self.rotor_refs.get(it.name)
            it.use_reference(tacho.at(t_end, timeout) if tacho is not None else None)
        res = self.welch_params.resolution_hz
        # the item's own sensor first: the rotor frequencies it measures place the 1x of the other channels
        for name in sorted(snaps, key=lambda c: c != EQUIPMENT):
            snap = snaps[name]
            if name == EQUIPMENT:
                for it in self.items.values():
                    if it.name == self.monitored:
                        it.locate(snap.psd, snap.segments, self.test, res)
                    elif it.evidence != "rotor_speed":
                        it.evidence = "nominal"
            refs = {n: it.frequency_hz for n, it in self.items.items() if it.evidence != "nominal"}
            moving = speed_kmh is not None and speed_kmh > MOVING_KMH
            spectrum = self.lines.analyse(snap.psd, snap.segments, refs, moving)
            self.analysed[name] = _Analysed(spectrum, snap.psd, snap.segments)
        self.t_data = t_end
        self._update_mount(next(iter(snaps.values())).epoch)
        full = {n: (a.psd, a.segments) for n, a in self.analysed.items() if a.psd is not None and self._full(n)}
        for it in self.items.values():
            sensors = self.sensors_of(it.name)
            it.measure(full, sensors, self.test, res, self.estimator, it.name == self.monitored)
            it.observe(t_end, speed_kmh, self._learn_from())

    def _update_mount(self, epoch: int) -> None:
        """Identify the monitored item's mount; a confident identification replaces the configured mount."""
        if self.mount is None or self.t_data is None:
            return
        mon = self.vehicle.monitored_item
        lines = [h * w.f_nominal for w in self.watched for h in (1, 2, 3)]
        it = self.items.get(mon.name)
        if it is not None and math.isfinite(it.frequency_hz):
            lines += [h * it.frequency_hz for h in (1, 2, 3)]
        fit = self.mount.update(epoch, self.t_data, lines)
        if fit is not None and fit.frequency_rel_std < 0.05:
            k = mon.mass_kg * (2 * math.pi * fit.frequency_hz) ** 2
            self.estimator.use_mount(mon.name, k, 2 * fit.frequency_rel_std)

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
        if self.speed_time is None or now - self.speed_time > self.p.speed_timeout_s:
            return STALE
        return OK

    def _report(self, now: float) -> Report:
        channels = {n: self._channel_report(n, ch, now) for n, ch in self.inputs.items()}
        items = {n: self._item_report(it, channels) for n, it in self.items.items()}
        speed = self._speed_status(now)
        return Report(
            now, channels, items, speed, self.speed_mps, self.f,
            self.p.sample_rate_hz, self.clock.origin_s, self.data_seconds(), self.vehicle.car, self.monitored,
        )

    def _channel_report(self, name: str, ch: ChannelInput, now: float) -> ChannelReport:
        level, msg = ch.health.status(now)
        an = self.analysed[name]
        spec = an.spectrum
        if spec is not None and an.segments and level == OK:
            msg = "ok, peaks: " + ", ".join(
                f"{a.peak.frequency_hz:.2f} Hz {peak_label(a.source, a.harmonic)}" for a in spec.peaks[:4]
            )
        wrms = spec.weighted_rms if spec else math.nan
        vrms = spec.velocity_rms_mm_s if spec else math.nan
        zone = iso10816_zone(vrms, self.p.machine_class) if math.isfinite(vrms) else ""
        peaks = list(spec.peaks) if spec else []
        return ChannelReport(
            name, level, msg, peaks, wrms, vrms, zone, dict(ch.health.counts), an.segments, ch.data_time, an.psd
        )

    def _short_of(self, it: ItemWatch, sensors: tuple[str, ...]) -> str:
        """Why no line test could be made: the data a full averaged spectrum needs, or a line off the grid."""
        if it.tests:
            return ""
        if any(self._full(s) for s in sensors):
            return f"1x near {it.f_nominal:.2f} Hz lies outside the analysed spectrum (0 to {self.f[-1]:g} Hz)"
        span = self.welch_params.span_samples / self.welch_params.fs
        have = max((ch.data_time - (self.clock.origin_s or 0.0) for ch in self.inputs.values() if ch.started),
                   default=0.0)
        return f"no full spectrum yet: {have:.1f} s of data, {span:.1f} s needed"

    def sensors_of(self, item: str, channels: Any = None) -> tuple[str, ...]:
        """The sensors that see ``item`` among ``channels`` (default: the monitor's), best evidence first."""
        return item_sensors(item, self.monitored, self.inputs if channels is None else channels)

    def _item_report(self, it: ItemWatch, channels: dict[str, ChannelReport]) -> ItemReport:
        sensors = self.sensors_of(it.name)
        sensor = it.sensor_used or (sensors[0] if sensors else FLOOR)
        status = it.judge.status
        if sensor not in channels or channels[sensor].status == STALE:
            status = STALE
        mount = self.mount.to_json() if self.mount is not None and it.name == self.monitored else {}
        error_level = self.p.limit_gm * (1 + self.p.error_margin)
        short = self._short_of(it, sensors)
        return it.report(sensors, status, error_level, self.clock.origin_s or 0.0, mount, short)

    def baselines(self) -> dict[str, dict[str, Baseline]]:
        """Learned baselines (item → sensor), to save and load later."""
        return {n: it.judge.growth.baselines() for n, it in self.items.items()}
