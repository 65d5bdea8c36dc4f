"""What the monitor reports: one :class:`Report` per update, consumed by the node, ``analyze`` and the demo.

The report is plain data with its own JSON (:meth:`Report.to_json`) and its own diagnostics
encoding (:mod:`carbody_monitor.analysis.report_status`); nothing else serialises it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.catalogue import UNKNOWN, Attributed
from carbody_monitor.analysis.unbalance import UnbalanceEstimate

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Verdict:
    """What one detector says of one item: a level, a message fragment and its key–values."""

    level: str  # OK, WARN or ERROR
    reason: str = ""  # e.g. "growth detected"; "" when there is nothing to say
    values: dict[str, Any] = dataclasses.field(default_factory=dict)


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
    detection: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)  # sensor -> line test
    mount: dict[str, Any] = dataclasses.field(default_factory=dict)  # the mount's identified state

    def value(self, key: str, default: Any = None) -> Any:
        """A key–value of any detector's verdict (e.g. ``cusum``)."""
        for v in self.verdicts.values():
            if key in v.values:
                return v.values[key]
        return default


@dataclasses.dataclass
class Report:
    time_s: float
    channels: dict[str, ChannelReport]
    items: dict[str, ItemReport]
    speed_status: str
    speed_mps: float | None
    f_hz: Array
    sample_rate_hz: float

    def to_json(self, psd: bool = False, t0: float = 0.0) -> dict[str, Any]:
        """JSON-ready dict; ``psd`` adds the PSDs and their frequencies, times are relative to ``t0``."""

        def rel(t: float | None) -> float | None:
            return None if t is None else t - t0

        doc: dict[str, Any] = {
            "time_s": self.time_s - t0,
            "sample_rate_hz": self.sample_rate_hz,
            "speed": {"status": self.speed_status, "speed_mps": self.speed_mps},
            "channels": {n: channel_json(c) for n, c in self.channels.items()},
            "equipment": {n: item_json(i, rel) for n, i in self.items.items()},
        }
        if psd:
            doc["frequency_hz"] = self.f_hz.tolist()
            doc["psd"] = {n: c.psd.tolist() for n, c in self.channels.items() if c.psd is not None}
        return doc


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
        "status": c.status,
        "message": c.message,
        "peaks": [peak_json(a) for a in c.peaks],
        "weighted_rms": c.weighted_rms,
        "velocity_rms_mm_s": c.velocity_rms_mm_s,
        "zone": c.zone,
        "counts": c.counts,
        "segments": c.segments,
    }


def _uncertainty_json(e: UnbalanceEstimate | None) -> dict[str, Any] | None:
    if e is None:
        return None
    return {"psd_rel": e.rel_std_psd, "model_rel": e.rel_std_model, "calibrated": e.calibrated}


def item_json(i: ItemReport, rel: Any = lambda t: t) -> dict[str, Any]:
    return {
        "status": i.status,
        "message": i.message,
        "frequency_hz": i.frequency_hz,
        "sensor": i.sensor,
        "amplitude": i.amplitude,
        "ratio": i.ratio,
        "unbalance_gm": i.estimate.unbalance_gm if i.estimate else None,
        "unbalance_std_gm": i.estimate.std_gm if i.estimate else None,
        "unbalance_interval_gm": list(i.estimate.interval()) if i.estimate else None,
        "uncertainty": _uncertainty_json(i.estimate),
        "unbalance_bound_gm": i.bound_gm,
        "frequency_evidence": i.evidence,
        "why": i.why,
        "detection": i.detection,
        "mount": i.mount,
        "first_warn_s": rel(i.first_warn_s),
        "first_error_s": rel(i.first_error_s),
        "detectors": {n: {"level": v.level, "reason": v.reason, **v.values} for n, v in i.verdicts.items()},
    }
