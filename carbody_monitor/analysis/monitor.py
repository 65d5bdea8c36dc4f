"""The condition monitor: channels in, a :class:`~carbody_monitor.analysis.report.Report` out.

:class:`Monitor` is what the analysis node, the offline ``analyze`` and the benchmarks run. It is
assembled from four parts, each in its own module:

- ingest and health (:mod:`~carbody_monitor.analysis.ingest`): blocks or stamped IMU samples per
  channel, checked, into streaming Welch PSDs snapshotted at fixed segment counts;
- spectra and lines (:mod:`~carbody_monitor.analysis.lines`): peaks, attribution, comfort values;
- detectors (:mod:`~carbody_monitor.analysis.detectors`): per item, each rule one class;
- the report (:mod:`~carbody_monitor.analysis.report`).

Time is the caller's (message or simulation time, seconds), never the wall clock.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.catalogue import Catalogue
from carbody_monitor.analysis.comfort import iso10816_zone
from carbody_monitor.analysis.detectors import ItemJudge, Observation
from carbody_monitor.analysis.ingest import ChannelInput
from carbody_monitor.analysis.lines import LineAnalysis, Spectrum, item_sensors, one_x
from carbody_monitor.analysis.params import LIVE, AnalysisParams
from carbody_monitor.analysis.report import ChannelReport, ItemReport, Report, peak_label
from carbody_monitor.analysis.spectrum import WelchParams
from carbody_monitor.analysis.trend import Baseline
from carbody_monitor.analysis.unbalance import UnbalanceEstimate, UnbalanceEstimator
from carbody_monitor.contract import FLOOR, ITEM_SENSORS, OK, STALE, WARN, kmh
from carbody_monitor.model.parameters import VehicleConfig

Array = NDArray[np.float64]


@dataclasses.dataclass
class _Item:
    name: str
    f_nominal: float
    judge: ItemJudge
    amplitude: dict[str, float] = dataclasses.field(default_factory=dict)
    frequency_hz: float = math.nan
    estimate: UnbalanceEstimate | None = None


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
    """

    def __init__(
        self,
        params: AnalysisParams,
        vehicle: VehicleConfig,
        catalogue: Catalogue,
        baselines: dict[str, dict[str, Baseline]] | None = None,
    ) -> None:
        self.p = params
        self.vehicle = vehicle
        self.monitored = vehicle.monitored
        self.watched = catalogue.watch(vehicle)
        self.welch_params = WelchParams(
            params.sample_rate_hz, params.nperseg, params.noverlap, params.n_averages, params.window
        )
        self.f = self.welch_params.frequencies()  # the fixed PSD grid, Hz
        self.lines = LineAnalysis(self.f, params, self.watched, catalogue.order_tolerance_hz)
        self.estimator = UnbalanceEstimator(vehicle)
        self.inputs: dict[str, ChannelInput] = {}
        self.analysed: dict[str, _Analysed] = {}
        for c in params.channels:
            self._input(c)
        self.items = {
            w.name: _Item(w.name, w.f_nominal, ItemJudge(params, item_sensors(w.name, self.monitored, ITEM_SENSORS)))
            for w in self.watched
        }
        for name, by in (baselines or {}).items():
            if name in self.items:
                self.items[name].judge.growth.load_baselines(by)
        self.speed_mps: float | None = None
        self.speed_time: float | None = None
        self.t_data = 0.0

    def retune(self, params: AnalysisParams) -> None:
        """Apply new live settings (structural settings stay as they were)."""
        self.p = dataclasses.replace(self.p, **{k: getattr(params, k) for k in LIVE})
        self.lines.retune(self.p)
        for it in self.items.values():
            it.judge.retune(self.p)

    # ------------------------------------------------------------------ input
    def _input(self, name: str) -> ChannelInput:
        if name not in self.inputs:
            self.inputs[name] = ChannelInput(name, self.welch_params, self.p)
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

    def feed_imu(self, channel: str, stamps_s: Any, z: Any, now: float) -> None:
        """Stamped samples (s, m/s² including gravity) of ``channel``, received at ``now``."""
        self._input(channel).feed_imu(stamps_s, z, now)

    def set_speed(self, speed_mps: float, now: float) -> None:
        """Vehicle speed (m/s) received at ``now``; non-finite or negative values are ignored."""
        if math.isfinite(speed_mps) and speed_mps >= 0:
            self.speed_mps = float(speed_mps)
            self.speed_time = now

    # ------------------------------------------------------------------ analysis
    def _speed_kmh(self, now: float) -> tuple[str, float | None]:
        if self.speed_time is None or now - self.speed_time > self.p.speed_timeout_s:
            return STALE, None
        assert self.speed_mps is not None
        return OK, kmh(self.speed_mps)

    def update(self, now: float) -> Report:
        """Analyse what is new and report the state at ``now`` (s, caller's clock)."""
        speed_status, speed_kmh = self._speed_kmh(now)
        new_data = False
        for name, ch in self.inputs.items():
            snap = ch.take_pending()
            if snap is not None:
                psd, n_avg, t_end = snap
                self.analysed[name] = _Analysed(self.lines.analyse(psd, n_avg), psd, n_avg)
                self.t_data = max(self.t_data, t_end)
                new_data = True
        if new_data:
            self._update_items(speed_kmh)
        return self._report(now, speed_status)

    def _full(self, sensor: str) -> bool:
        a = self.analysed.get(sensor)
        return a is not None and a.spectrum is not None and a.segments >= self.p.n_averages

    def _update_items(self, speed_kmh: float | None) -> None:
        for it in self.items.values():
            sensors = item_sensors(it.name, self.monitored, self.inputs)
            est: UnbalanceEstimate | None = None
            for k, sensor in enumerate(sensors):
                spec = self.analysed[sensor].spectrum
                a = one_x(spec.peaks, it.name) if spec is not None else None
                if a is None or not self._full(sensor):
                    continue
                if not any(s in it.amplitude for s in sensors[:k]):
                    it.frequency_hz = a.peak.frequency_hz  # from the best sensor that sees it
                it.amplitude[sensor] = a.peak.amplitude
                if est is None and self.estimator.knows(it.name):
                    est = self.estimator.estimate(
                        it.name, sensor, a.peak.frequency_hz, a.peak.amplitude, a.peak.amplitude_rel_std
                    )
            it.estimate = est
            amps = {s: it.amplitude[s] for s in sensors if s in it.amplitude and self._full(s)}
            it.judge.update(Observation(self.t_data, sensors[0] if sensors else FLOOR, amps, speed_kmh, est))

    def _report(self, now: float, speed_status: str) -> Report:
        channels = {n: self._channel_report(n, ch, now) for n, ch in self.inputs.items()}
        items = {n: self._item_report(it, channels) for n, it in self.items.items()}
        return Report(now, channels, items, speed_status, self.speed_mps, self.f, self.p.sample_rate_hz)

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

    def _item_report(self, it: _Item, channels: dict[str, ChannelReport]) -> ItemReport:
        sensors = item_sensors(it.name, self.monitored, self.inputs)
        sensor = sensors[0] if sensors else FLOOR
        judge = it.judge
        status = judge.status
        if sensor not in channels or channels[sensor].status == STALE:
            status = STALE
        ratio = judge.growth.ratios()
        est = it.estimate
        if not it.amplitude:
            msg = f"{it.name}: no 1x peak near {it.f_nominal:.2f} Hz"
        else:
            a = it.amplitude.get(sensor, next(iter(it.amplitude.values())))
            r = ratio.get(sensor, math.nan)
            msg = f"{it.name} 1x {it.frequency_hz:.2f} Hz: {a:.3g} m/s2"
            if math.isfinite(r):
                msg += f" (x{r:.1f} baseline)"
            elif sensor in judge.growth.trends and judge.growth.learning(sensor):
                msg += " (learning baseline)"
            if est is not None:
                rel = ">" if est.unbalance_gm > self.p.limit_gm else "<="
                msg += f", est. {est.unbalance_gm:.1f} g*m {rel} {self.p.limit_gm:g} g*m"
        reasons = [v.reason for v in judge.verdicts.values() if v.reason]
        if status == WARN and reasons:
            msg += " - " + "; ".join(reasons)
        return ItemReport(
            it.name,
            status,
            msg,
            it.frequency_hz,
            sensor,
            dict(it.amplitude),
            ratio,
            est,
            judge.first_warn_s,
            judge.first_error_s,
            dict(judge.verdicts),
        )

    def baselines(self) -> dict[str, dict[str, Baseline]]:
        """Learned baselines (item → sensor), to save and load later."""
        return {n: it.judge.growth.baselines() for n, it in self.items.items()}
