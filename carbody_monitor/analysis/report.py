"""What the monitor reports: one :class:`Report` per update, consumed by the node, ``analyze`` and the demo.

The report is plain data with its own JSON (:meth:`Report.to_json`) and its own diagnostics
encoding (:mod:`carbody_monitor.wire.report_status`); nothing else serialises it.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.catalogue import UNKNOWN, Attributed
from carbody_monitor.analysis.line_test import LineTest
from carbody_monitor.analysis.unbalance import UnbalanceEstimate
from carbody_monitor.contract import ERROR, SEVERITY, WARN, ChannelKey, ItemKey, worst

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Verdict:
    """What one detector says of one item: a level, a message fragment and its key–values.

    ``level`` is the confirmed state (a condition held for ``min_duration_s`` of data); ``evidence`` the
    level the latest evidence supports, and ``pending`` what is still needed to confirm it when the two
    differ (e.g. ``unbalance 10.0 ± 0.5 g*m above 4.8 g*m over 0 s of data, 5 s needed to confirm ERROR``).
    """

    level: str  # OK, WARN or ERROR
    reason: str = ""  # e.g. "growth detected"; "" when there is nothing to say
    values: dict[str, Any] = dataclasses.field(default_factory=dict)
    evidence: str = ""  # "" = the same as level
    pending: str = ""

    @property
    def supported(self) -> str:
        """The level the evidence supports."""
        return self.evidence or self.level

    @property
    def confirmed(self) -> bool:
        return self.supported == self.level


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
    psd: Array | None = None  # latest averaged PSD, (m/s²)²/Hz, on Report.f_hz
    clock: dict[str, Any] = dataclasses.field(default_factory=dict)  # rate, stamps' fit, jitter, dropouts


@dataclasses.dataclass
class ItemReport:
    """State of one monitored item."""

    name: str
    status: str
    message: str
    frequency_hz: float
    sensor: str  # the sensor its state is judged on
    amplitude: dict[str, float]  # sensor → 1× amplitude, m/s² 0-pk
    ratio: dict[str, float]  # sensor → amplitude / baseline
    estimate: UnbalanceEstimate | None
    first_warn_s: float | None
    first_error_s: float | None
    verdicts: dict[str, Verdict]  # detector name → its verdict
    evidence: str = "nominal"  # where the rotor frequency came from: equipment, rotor_speed, nominal
    bound_gm: float | None = None  # the unbalance's upper bound when no sensor detects the line
    why: str = ""  # which sensor the estimate or bound comes from, and why
    detection: dict[str, LineTest] = dataclasses.field(default_factory=dict)  # sensor -> line test
    mount: dict[str, Any] = dataclasses.field(default_factory=dict)  # the mount's identified state
    confirmed: bool = True  # the state is what the evidence supports (held long enough)
    pending: str = ""  # what is still needed to confirm the evidence ("" when confirmed)
    evidence_status: str = ""  # the state the latest evidence supports
    normalised: dict[str, float] = dataclasses.field(default_factory=dict)  # machines: A·(f_ref/f)², m/s²

    @property
    def supported_status(self) -> str:
        """The state a record that ends now supports: the confirmed one, at least WARN when evidence of a
        higher state was not yet confirmed (never a silent OK)."""
        ev = self.evidence_status or self.status
        if self.confirmed or SEVERITY.get(ev, 0) <= SEVERITY.get(self.status, 0) or ev not in (WARN, ERROR):
            return self.status
        return worst(self.status, WARN)

    def value(self, key: str, default: Any = None) -> Any:
        """A key–value of any detector's verdict (e.g. ``cusum``)."""
        for v in self.verdicts.values():
            if key in v.values:
                return v.values[key]
        return default


@dataclasses.dataclass
class Report:
    """The monitor's state at one time.

    Every time in it counts from ``stream_start_s``, the data time of the stream's first sample (its absolute
    value, in the stream's clock, is ``stream_start_s`` itself): ``data_time_s`` is how much data was analysed,
    the items' first WARN and ERROR are data times from the start.
    """

    time_s: float  # the caller's clock when the report was made
    channels: dict[str, ChannelReport]
    items: dict[str, ItemReport]
    speed_status: str
    speed_mps: float | None
    f_hz: Array
    sample_rate_hz: float
    stream_start_s: float | None = None  # data time of the stream's first sample (s, the stream's clock)
    data_time_s: float = 0.0  # data analysed, s from the stream start
    vehicle_car: str = ""  # the car of the vehicle configuration the data are judged with (or the machine)
    monitored: str = ""
    analysis_rate_hz: float = math.nan  # after decimation (= sample_rate_hz when none)
    f_max_hz: float = math.nan  # upper edge of the analysed band
    subject: str = "car"  # "car" or "machine"
    tracks: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)  # item -> order track

    @property
    def stream_start_ns(self) -> int | None:
        return None if self.stream_start_s is None else round(self.stream_start_s * 1e9)

    def to_json(self, psd: bool = False) -> dict[str, Any]:
        """JSON-ready dict; ``psd`` adds the PSDs and their frequencies. Times count from the stream start."""
        doc: dict[str, Any] = {
            "stream_start_ns": self.stream_start_ns,
            "stream_start_utc": utc(self.stream_start_ns),
            "data_time_s": self.data_time_s,
            "sample_rate_hz": self.sample_rate_hz,
            "analysis_rate_hz": self.analysis_rate_hz,
            "f_max_hz": self.f_max_hz,
            "subject": self.subject,
            "speed": {"status": self.speed_status, "speed_mps": self.speed_mps},
            "channels": {n: channel_json(c) for n, c in self.channels.items()},
            "equipment": {n: item_json(i) for n, i in self.items.items()},
        }
        if self.tracks:
            doc["tracks"] = self.tracks
        if psd:
            doc["frequency_hz"] = self.f_hz.tolist()
            doc["psd"] = {n: c.psd.tolist() for n, c in self.channels.items() if c.psd is not None}
        return doc


def utc(t_ns: int | None) -> str | None:
    """ISO 8601 UTC of a time in ns since the epoch (``2023-11-14T22:13:20.000000Z``), None for None."""
    if t_ns is None:
        return None
    d = datetime.datetime.fromtimestamp(t_ns // 1_000_000_000, tz=datetime.UTC)
    return d.strftime("%Y-%m-%dT%H:%M:%S") + f".{(t_ns % 1_000_000_000) // 1000:06d}Z"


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


def channel_json(c: ChannelReport) -> dict[str, Any]:
    return {
        ChannelKey.STATUS: c.status,
        "message": c.message,
        "peaks": [peak_json(a) for a in c.peaks],
        ChannelKey.WEIGHTED_RMS: c.weighted_rms,
        ChannelKey.VELOCITY_RMS: c.velocity_rms_mm_s,
        ChannelKey.ZONE: c.zone,
        "counts": c.counts,
        ChannelKey.SEGMENTS: c.segments,
        "clock": c.clock,
    }


def _uncertainty_json(e: UnbalanceEstimate | None) -> dict[str, Any] | None:
    if e is None:
        return None
    return {"psd_rel": e.rel_std_psd, "model_rel": e.rel_std_model, "calibrated": e.calibrated}


def line_test_json(t: LineTest) -> dict[str, Any]:
    return {
        "detected": t.detected,
        "frequency_hz": t.frequency_hz,
        "margin_db": t.margin_db,
        "amplitude": t.amplitude,
        "amplitude_rel_std": t.amplitude_rel_std,
        "upper_bound": t.upper_bound,
    }


def item_json(i: ItemReport) -> dict[str, Any]:
    return {
        ItemKey.STATUS: i.supported_status,
        ItemKey.CONFIRMED: i.confirmed,
        "confirmed_status": i.status,
        ItemKey.EVIDENCE: i.evidence_status or i.status,
        ItemKey.PENDING: i.pending,
        "message": i.message,
        ItemKey.FREQUENCY_HZ: i.frequency_hz,
        ItemKey.SENSOR: i.sensor,
        "amplitude": i.amplitude,
        "ratio": i.ratio,
        ItemKey.UNBALANCE_GM: i.estimate.unbalance_gm if i.estimate else None,
        ItemKey.UNBALANCE_STD_GM: i.estimate.std_gm if i.estimate else None,
        "unbalance_interval_gm": list(i.estimate.interval()) if i.estimate else None,
        "uncertainty": _uncertainty_json(i.estimate),
        ItemKey.UNBALANCE_BOUND_GM: i.bound_gm,
        "frequency_evidence": i.evidence,
        "why": i.why,
        "detection": {s: line_test_json(t) for s, t in i.detection.items()},
        "mount": i.mount,
        "normalised_amplitude": i.normalised,
        ItemKey.FIRST_WARN_S: i.first_warn_s,
        ItemKey.FIRST_ERROR_S: i.first_error_s,
        "detectors": {
            n: {"level": v.level, "reason": v.reason, "confirmed": v.confirmed, "evidence": v.supported,
                "pending": v.pending, **v.values}
            for n, v in i.verdicts.items()
        },
    }
