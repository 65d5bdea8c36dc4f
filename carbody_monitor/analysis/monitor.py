"""The condition monitor: channels in, peaks, attribution, trends, estimates and states out.

:class:`Monitor` is what both the analysis node and the offline ``analyze`` run. It is fed
accelerometer data per channel (blocks with sequence numbers, or stamped IMU samples) and the
vehicle speed, and :meth:`Monitor.update` returns a :class:`Report`. Time is the caller's
(message or simulation time, seconds), never the wall clock.

Channel roles: ``equipment`` is the accelerometer on the monitored item, ``floor`` the car-body
floor above it, any other channel (``center``) is analysed for peaks and comfort only.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.catalogue import UNKNOWN, Attributed, Catalogue, attribute
from carbody_monitor.analysis.comfort import band_weights, iso10816_zone, velocity_gain2, wk_weighting
from carbody_monitor.analysis.health import ChannelHealth, is_clipped, is_flat
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.peaks import PeakParams, ToneFinder
from carbody_monitor.analysis.spectrum import StreamingWelch, WelchParams
from carbody_monitor.analysis.trend import OK, STALE, WARN, Baseline, ItemState, ItemTrend, TrendParams
from carbody_monitor.analysis.unbalance import UnbalanceEstimate, UnbalanceEstimator
from carbody_monitor.model.parameters import VehicleConfig

Array = NDArray[np.float64]
SENSORS = ("equipment", "floor")


@dataclasses.dataclass
class ChannelReport:
    """State of one accelerometer channel."""

    name: str
    status: str
    message: str
    peaks: list[Attributed]
    weighted_rms: float  # ISO 2631-1 Wk, m/s²
    velocity_rms_mm_s: float  # 10–1000 Hz
    zone: str  # ISO 10816-1
    counts: dict[str, int]
    segments: int
    data_time_s: float


@dataclasses.dataclass
class ItemReport:
    """State of one catalogue item."""

    name: str
    status: str
    message: str
    frequency_hz: float
    amplitude: dict[str, float]  # sensor → 1× amplitude, m/s² 0-pk
    ratio: dict[str, float]  # sensor → amplitude / baseline
    estimate: UnbalanceEstimate | None
    state: ItemState


@dataclasses.dataclass
class Report:
    time_s: float
    channels: dict[str, ChannelReport]
    items: dict[str, ItemReport]
    speed_status: str
    speed_mps: float | None
    f_hz: Array

    def to_json(self) -> dict[str, Any]:
        return {
            "time_s": self.time_s,
            "speed": {"status": self.speed_status, "speed_mps": self.speed_mps},
            "channels": {
                n: {
                    "status": c.status,
                    "message": c.message,
                    "peaks": [peak_json(a) for a in c.peaks],
                    "weighted_rms": c.weighted_rms,
                    "velocity_rms_mm_s": c.velocity_rms_mm_s,
                    "zone": c.zone,
                    "counts": c.counts,
                }
                for n, c in self.channels.items()
            },
            "equipment": {n: item_json(i) for n, i in self.items.items()},
        }


def peak_label(source: str, harmonic: int) -> str:
    """``fan 2x`` for an attributed peak, ``unknown`` otherwise."""
    return source if source == UNKNOWN or not harmonic else f"{source} {harmonic}x"


def peak_json(a: Attributed) -> dict[str, Any]:
    return {
        "frequency_hz": round(a.peak.frequency_hz, 4),
        "amplitude": a.peak.amplitude,
        "source": a.source,
        "harmonic": a.harmonic,
        "snr_db": round(a.peak.snr_db, 2),
    }


def item_json(i: ItemReport) -> dict[str, Any]:
    return {
        "status": i.status,
        "message": i.message,
        "frequency_hz": i.frequency_hz,
        "amplitude": i.amplitude,
        "ratio": i.ratio,
        "unbalance_gm": i.estimate.unbalance_gm if i.estimate else None,
        "unbalance_std_gm": i.estimate.std_gm if i.estimate else None,
        "first_warn_s": i.state.first_warn_s,
        "first_error_s": i.state.first_error_s,
    }


class _Channel:
    def __init__(self, name: str, welch: WelchParams, p: AnalysisParams) -> None:
        self.name = name
        self.welch = StreamingWelch(welch)
        self.health = ChannelHealth(hold_s=p.problem_hold_s, stale_timeout_s=p.stale_timeout_s)
        self.last_seq: int | None = None
        self.last_stamp: float | None = None
        self.t0: float | None = None  # data time of this channel's first sample, s
        self.samples = 0  # samples accepted (data clock)
        self.segments_seen = 0
        self.peaks: list[Attributed] = []
        self.psd = np.zeros_like(self.welch.f)
        self.rate_ref: tuple[float, int] | None = None  # (arrival time, samples) at the start of the rate window
        self.pending: tuple[Array, int, float] | None = None  # (PSD, segments, data time) to analyse
        self.analysed_segments = 0
        self.wrms = math.nan  # ISO 2631-1 weighted RMS of the latest PSD, m/s²
        self.vrms = math.nan  # RMS velocity 10–1000 Hz of the latest PSD, mm/s

    @property
    def data_time(self) -> float:
        return (self.t0 or 0.0) + self.samples / self.welch.p.fs


class Monitor:
    """Streaming condition monitor of one car.

    Parameters
    ----------
    params : AnalysisParams
    vehicle : VehicleConfig
        The car as fitted (for the unbalance estimate); ``monitored`` carries the equipment sensor.
    catalogue : Catalogue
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
        fitted = {e.name for e in vehicle.equipment}
        if fitted & {i.name for i in catalogue.items}:
            # attribute only to what is fitted to this car; the rest of the catalogue would
            # claim unrelated peaks (track, car-body modes) near its nominal frequencies
            catalogue = dataclasses.replace(catalogue, items=tuple(i for i in catalogue.items if i.name in fitted))
        self.catalogue = catalogue
        self.welch_params = WelchParams(
            params.sample_rate_hz, params.nperseg, params.noverlap, params.n_averages, params.window
        )
        self.peak_params = PeakParams(
            params.f_min_hz, params.f_max_hz, params.prominence_db, params.wlen_hz, 2, params.max_peaks
        )
        self.trend_params = TrendParams(
            params.baseline_s,
            params.growth_ratio,
            params.sigma_floor,
            params.cusum_h,
            params.min_duration_s,
            params.limit_gm,
            params.error_margin,
            params.speed_bin_kmh,
        )
        self.channels = {c: _Channel(c, self.welch_params, params) for c in params.channels}
        self.f = f = self.welch_params.frequencies()  # the fixed PSD grid, Hz
        self._tones = ToneFinder(f, self.peak_params)
        # ISO 2631-1 Wk over 0.4–100 Hz and velocity over 10–1000 Hz, as dot-product weights
        self._w_comfort = band_weights(f, wk_weighting(f) ** 2, (0.4, 100.0))
        self._w_velocity = band_weights(f, velocity_gain2(f), (10.0, 1000.0))
        self.estimator = UnbalanceEstimator(vehicle)
        self.monitored = vehicle.monitored
        self.trends: dict[str, dict[str, ItemTrend]] = {}
        self.estimates: dict[str, UnbalanceEstimate | None] = {}
        self.last_amp: dict[str, dict[str, float]] = {}
        self.last_ratio: dict[str, dict[str, float]] = {}
        self.last_freq: dict[str, float] = {}
        for item in catalogue.items:
            self.trends[item.name] = {s: ItemTrend(self.trend_params, binned=(s == "floor")) for s in SENSORS}
            self.estimates[item.name] = None
            self.last_amp[item.name] = {}
            self.last_ratio[item.name] = {}
            self.last_freq[item.name] = math.nan
        for item_name, by in (baselines or {}).items():
            for sensor, b in by.items():
                if item_name in self.trends and sensor in self.trends[item_name]:
                    self.trends[item_name][sensor].load_baseline(b)
        self.speed_mps: float | None = None
        self.speed_time: float | None = None
        self.t_data = 0.0

    def retune(self, params: AnalysisParams) -> None:
        """Apply new detection thresholds live (structural settings stay as they were)."""
        self.p = params
        self.peak_params = dataclasses.replace(self.peak_params, prominence_db=params.prominence_db)
        self._tones = ToneFinder(self.f, self.peak_params)
        self.trend_params = dataclasses.replace(
            self.trend_params,
            growth_ratio=params.growth_ratio,
            cusum_h=params.cusum_h,
            min_duration_s=params.min_duration_s,
            limit_gm=params.limit_gm,
            error_margin=params.error_margin,
        )
        for by in self.trends.values():
            for tr in by.values():
                tr.p = self.trend_params
                tr.cusum.h = params.cusum_h

    # ------------------------------------------------------------------ input
    def _channel(self, name: str) -> _Channel:
        if name not in self.channels:
            self.channels[name] = _Channel(name, self.welch_params, self.p)
        return self.channels[name]

    def _restart(self, ch: _Channel) -> None:
        ch.welch.reset()
        ch.segments_seen = 0

    def _accept(self, ch: _Channel, x: Array, now: float) -> None:
        h = ch.health
        if not np.all(np.isfinite(x)):
            h.report("nonfinite", now, int(np.count_nonzero(~np.isfinite(x))))
            self._restart(ch)
            ch.samples += x.size  # the data clock keeps running across the dropped block
            return
        h.flat = is_flat(x, self.p.flat_threshold)
        if is_clipped(x):
            h.report("clipped", now)
        ch.samples += x.size
        if ch.welch.feed(x) and self._due(ch):
            # snapshot the averaged PSD at this segment count: what is analysed then depends on
            # the data only, not on when update() is called (node timer or offline loop)
            ch.segments_seen = ch.welch.segments_total
            t_end = ch.data_time - ch.welch.pending_samples / ch.welch.p.fs
            ch.pending = (ch.welch.psd(), ch.welch.n_segments, t_end)

    def feed_block(
        self, channel: str, samples: Any, now: float, seq: int | None = None, declared_size: int | None = None
    ) -> None:
        """A block of samples (m/s²) of ``channel`` received at ``now`` (s).

        ``seq`` is the publication sequence number (gaps and reordering are detected from it);
        ``declared_size`` the size its layout declares (a mismatch with the data is malformed).
        """
        ch = self._channel(channel)
        x = np.asarray(samples, dtype=float).ravel()
        h = ch.health
        h.received(now, x.size)
        if x.size == 0 or (declared_size is not None and declared_size != x.size):
            h.report("malformed", now)
            return
        if self.p.expected_block_size and x.size != self.p.expected_block_size:
            h.report("size_mismatch", now)
        if seq is not None and ch.last_seq is not None:
            if seq <= ch.last_seq:
                h.report("out_of_order", now)
                return
            if seq != ch.last_seq + 1:
                h.report("gap", now, seq - ch.last_seq - 1)
                self._restart(ch)
                ch.samples += (seq - ch.last_seq - 1) * x.size
        if seq is not None:
            ch.last_seq = seq
        if ch.t0 is None:
            ch.t0 = now - x.size / self.p.sample_rate_hz
        self._check_rate(ch, now)
        self._accept(ch, x, now)

    def feed_imu(self, channel: str, stamps_s: Any, z: Any, now: float) -> None:
        """Stamped samples (s, m/s² including gravity) of ``channel``, received at ``now``."""
        ch = self._channel(channel)
        t = np.asarray(stamps_s, dtype=float).ravel()
        x = np.asarray(z, dtype=float).ravel()
        h = ch.health
        h.received(now, x.size)
        if t.size != x.size or x.size == 0:
            h.report("malformed", now)
            return
        dt = 1.0 / self.p.sample_rate_hz
        prev = ch.last_stamp
        newest = np.maximum.accumulate(np.concatenate([[prev if prev is not None else -math.inf], t]))[:-1]
        keep = t > newest  # a sample must advance past every stamp accepted before it
        if not np.all(keep):
            h.report("out_of_order", now, int(np.count_nonzero(~keep)))
            t, x = t[keep], x[keep]
            if t.size == 0:
                return
        steps = np.diff(np.concatenate([[prev], t])) if prev is not None else np.diff(t)
        if steps.size:
            if np.any(steps > 1.5 * dt):
                h.report("gap", now, int(np.sum(np.round(steps[steps > 1.5 * dt] / dt) - 1)))
                self._restart(ch)
            regular = steps[steps <= 1.5 * dt]
            if regular.size >= 4 and abs(float(np.median(regular)) / dt - 1) > 0.01:
                h.report("rate_mismatch", now)
        if ch.t0 is None:
            ch.t0 = float(t[0])
        ch.last_stamp = float(t[-1])
        ch.samples = round((t[-1] - ch.t0) / dt) + 1 - x.size
        self._accept(ch, x, now)

    def _check_rate(self, ch: _Channel, now: float) -> None:
        """Blocks: compare the samples received with the elapsed time over >= 30 s windows."""
        if ch.rate_ref is None:
            ch.rate_ref = (now, ch.health.received_samples)
            return
        t_ref, n_ref = ch.rate_ref
        if now - t_ref >= 30.0:
            rate = (ch.health.received_samples - n_ref) / (now - t_ref)
            if abs(rate / self.p.sample_rate_hz - 1) > 0.05:
                ch.health.report("rate_mismatch", now)
            ch.rate_ref = (now, ch.health.received_samples)

    def set_speed(self, speed_mps: float, now: float) -> None:
        """Vehicle speed (m/s) received at ``now``; non-finite or negative values are ignored."""
        if math.isfinite(speed_mps) and speed_mps >= 0:
            self.speed_mps = float(speed_mps)
            self.speed_time = now

    # ------------------------------------------------------------------ analysis
    def _speed_kmh(self, now: float) -> tuple[str, float | None]:
        if self.speed_time is None:
            return STALE, None
        if now - self.speed_time > self.p.speed_timeout_s:
            return STALE, None
        assert self.speed_mps is not None
        return OK, self.speed_mps * 3.6

    def _one_x(self, channel: str, item: str) -> Attributed | None:
        ch = self.channels.get(channel)
        if ch is None:
            return None
        return next((a for a in ch.peaks if a.source == item and a.harmonic == 1), None)

    def update(self, now: float) -> Report:
        """Analyse what is new and report the state at ``now`` (s, caller's clock)."""
        speed_status, speed_kmh = self._speed_kmh(now)
        new_data = False
        for ch in self.channels.values():
            if ch.pending is not None:
                ch.psd, n_avg, t_end = ch.pending
                ch.pending = None
                ch.analysed_segments = n_avg
                tones = self._tones.find(ch.psd, n_avg)
                ch.peaks = attribute(tones, self.catalogue)
                ch.wrms = math.sqrt(max(float(self._w_comfort @ ch.psd), 0.0))
                ch.vrms = math.sqrt(max(float(self._w_velocity @ ch.psd), 0.0)) * 1e3
                self.t_data = max(self.t_data, t_end)
                new_data = True
        if new_data:
            self._update_items(speed_kmh)
        return self._report(now, speed_status, speed_kmh)

    def _due(self, ch: _Channel) -> bool:
        """Analyse a channel's averaged PSD every ``analysis_interval_s`` of data.

        The averaged window (``n_averages`` segments) is longer than the interval, so every
        sample takes part in an analysis; while the window fills, every segment is analysed.
        """
        if ch.welch.n_segments < self.p.n_averages:
            return True
        every = max(1, round(self.p.analysis_interval_s * self.p.sample_rate_hz / self.welch_params.hop))
        first_full = ch.segments_seen < self.p.n_averages
        return first_full or ch.welch.segments_total - ch.segments_seen >= every

    def _update_items(self, speed_kmh: float | None) -> None:
        full = {n: ch.analysed_segments >= self.p.n_averages for n, ch in self.channels.items()}
        for item in self.catalogue.items:
            name = item.name
            sensors = [s for s in SENSORS if s in self.channels and (s == "floor" or name == self.monitored)]
            est: UnbalanceEstimate | None = None
            for sensor in sensors:
                a = self._one_x(sensor, name)
                if a is None or not full[sensor]:
                    continue
                if not any(s in self.last_amp[name] for s in sensors[: sensors.index(sensor)]):
                    self.last_freq[name] = a.peak.frequency_hz  # from the best sensor that sees it
                self.last_amp[name][sensor] = a.peak.amplitude
                if est is None and self.estimator.knows(name):
                    est = self.estimator.estimate(
                        name, sensor, a.peak.frequency_hz, a.peak.amplitude, a.peak.amplitude_rel_std
                    )
            self.estimates[name] = est
            for sensor in sensors:
                amp = self.last_amp[name].get(sensor)
                if amp is None or not full[sensor]:
                    continue
                tr = self.trends[name][sensor]
                st = tr.update(self.t_data, amp, speed_kmh, est.unbalance_gm if est else None)
                self.last_ratio[name][sensor] = st.ratio

    def _primary(self, name: str) -> ItemTrend:
        return self.trends[name]["equipment" if name == self.monitored and "equipment" in self.channels else "floor"]

    def _report(self, now: float, speed_status: str, speed_kmh: float | None) -> Report:
        channels = {}
        for n, ch in self.channels.items():
            level, msg = ch.health.status(now)
            if ch.analysed_segments and level == OK:
                msg = "ok, peaks: " + ", ".join(
                    f"{a.peak.frequency_hz:.2f} Hz {peak_label(a.source, a.harmonic)}" for a in ch.peaks[:4]
                )
            wrms, vrms = ch.wrms, ch.vrms
            zone = iso10816_zone(vrms, self.p.machine_class) if math.isfinite(vrms) else ""
            channels[n] = ChannelReport(
                n,
                level,
                msg,
                list(ch.peaks),
                wrms,
                vrms,
                zone,
                dict(ch.health.counts),
                ch.analysed_segments,
                ch.data_time,
            )
        items = {}
        for item in self.catalogue.items:
            name = item.name
            tr = self._primary(name)
            st = copy.copy(tr.state)
            est = self.estimates[name]
            amp = dict(self.last_amp[name])
            ratio = dict(self.last_ratio[name])
            status = st.status
            sensor = "equipment" if name == self.monitored and "equipment" in self.channels else "floor"
            ch_status = channels[sensor].status if sensor in channels else STALE
            if ch_status == STALE:
                status = STALE
            if not amp:
                msg = f"{name}: no 1x peak near {item.f_nominal:.2f} Hz"
            else:
                a = amp.get(sensor, next(iter(amp.values())))
                r = ratio.get(sensor, math.nan)
                msg = f"{name} 1x {self.last_freq[name]:.2f} Hz: {a:.3g} m/s2"
                msg += f" (x{r:.1f} baseline)" if math.isfinite(r) else " (learning baseline)" if st.learning else ""
                if est is not None:
                    rel = ">" if est.unbalance_gm > self.p.limit_gm else "<="
                    msg += f", est. {est.unbalance_gm:.1f} g*m {rel} {self.p.limit_gm:g} g*m"
            if status == WARN:
                msg += " - growth detected"
            items[name] = ItemReport(name, status, msg, self.last_freq[name], amp, ratio, est, st)
        return Report(now, channels, items, speed_status, self.speed_mps, self.f)

    def baselines(self) -> dict[str, dict[str, Baseline]]:
        """Learned baselines (item → sensor), to save and load later."""
        return {n: {s: t.baseline for s, t in by.items() if t.baseline.frozen} for n, by in self.trends.items()}
