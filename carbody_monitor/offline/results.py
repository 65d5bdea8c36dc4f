"""What an offline analysis of a bag gives, as typed objects: :class:`BagAnalysis` (or :class:`BagFailure`).

The CLI, the fleet and the calibration consume these; JSON is made only at the edge
(:meth:`BagAnalysis.to_json`, what ``analyze --json`` prints). Every time counts from the stream's first
sample (``report.stream_start_s``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from carbody_monitor import contract
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.report import ItemReport, Report
from carbody_monitor.analysis.trend import Baseline
from carbody_monitor.bag.losses import LossReport
from carbody_monitor.wire.diagnostics import StreamIdentity


@dataclasses.dataclass
class Trend:
    """Per item and analysed epoch: data time (s from the stream start), 1× amplitude on its sensor, state, estimate."""

    t: list[float] = dataclasses.field(default_factory=list)
    amplitude: list[float] = dataclasses.field(default_factory=list)
    status: list[str] = dataclasses.field(default_factory=list)
    estimate: list[float] = dataclasses.field(default_factory=list)
    std: list[float] = dataclasses.field(default_factory=list)
    evidence: list[str] = dataclasses.field(default_factory=list)  # the state the latest evidence supports

    def add(self, t: float, it: ItemReport) -> None:
        self.t.append(t)
        self.amplitude.append(it.amplitude.get(it.sensor, math.nan))
        self.status.append(it.status)
        self.estimate.append(it.estimate.unbalance_gm if it.estimate else math.nan)
        self.std.append(it.estimate.std_gm if it.estimate else math.nan)
        self.evidence.append(it.evidence_status or it.status)


@dataclasses.dataclass
class SpeedSummary:
    """The vehicle speed a bag recorded: its samples (m/s) and the data time of the first (s)."""

    values_mps: list[float] = dataclasses.field(default_factory=list)
    first_s: float | None = None

    def add(self, v: float, t: float) -> None:
        self.values_mps.append(v)
        self.first_s = t if self.first_s is None else self.first_s

    def extend(self, v: list[float], t_first: float) -> None:
        """:meth:`add` of each value, the first at ``t_first``."""
        if v:
            self.values_mps.extend(v)
            self.first_s = t_first if self.first_s is None else self.first_s

    def median_kmh(self) -> float:
        return float(np.median(self.values_mps)) * 3.6 if self.values_mps else math.nan


#: (data time s from the stream start, item -> truth key -> value) of a simulated bag's ``sim/truth``
TruthRecord = tuple[float, dict[str, dict[str, str]]]


@dataclasses.dataclass
class BagAnalysis:
    """The offline analysis of one bag."""

    bag: str
    report: Report  # the state at the end of the bag (channels, items, PSDs)
    topics: dict[str, str]  # channel -> topic
    trends: dict[str, Trend]
    truth: list[TruthRecord]
    identity: StreamIdentity  # whose data (car id, train, vehicle car, monitored, digest)
    vehicle_source: str  # where the vehicle configuration came from
    speed: SpeedSummary
    params: AnalysisParams
    sample_rate_source: str  # stream_info, stamps, custom_data or configuration
    duration_s: float  # of the bag's messages (log time)
    warnings: list[str]
    losses: LossReport
    baselines: dict[str, dict[str, Baseline]]  # learned 1x baselines, item -> sensor
    custom_data: dict[str, str] = dataclasses.field(default_factory=dict)  # the bag's (vehicle YAML aside)
    record_wk_rms: dict[str, float] = dataclasses.field(default_factory=dict)  # channel -> ISO 2631 Wk RMS of
    # the whole record (energy mean of its analysed windows), m/s²
    velocity_first_mm_s: dict[str, float] = dataclasses.field(default_factory=dict)  # channel -> velocity RMS of
    # its first full window (the reference of ISO 20816-1's change criterion), mm/s

    @property
    def car(self) -> str:
        """The car of the vehicle configuration the bag was judged with."""
        return self.report.vehicle_car

    @property
    def monitored(self) -> str:
        return self.report.monitored

    @property
    def error_level_gm(self) -> float:
        return self.params.limit_gm * (1 + self.params.error_margin)

    def truth_gm(self, item: str) -> float | None:
        """The simulator's last true unbalance of ``item`` (g·m), None when the bag holds no truth of it."""
        for _, rec in reversed(self.truth):
            u = truth_value(rec, item)
            if u is not None:
                return u
        return None

    def truth_series(self, item: str) -> list[tuple[float, float]]:
        return [(t, u) for t, rec in self.truth if (u := truth_value(rec, item)) is not None]

    def to_json(self, psd: bool = False, trends: bool = False) -> dict[str, Any]:
        """The JSON of ``analyze --json`` (``psd``/``trends`` add the spectra and the 1× trends)."""
        doc = self.report.to_json(psd=psd)
        out: dict[str, Any] = {
            "bag": self.bag,
            "duration_s": self.duration_s,
            "stream_start_ns": doc["stream_start_ns"],
            "stream_start_utc": doc["stream_start_utc"],
            "data_time_s": doc["data_time_s"],
            "sample_rate_hz": self.params.sample_rate_hz,
            "sample_rate_source": self.sample_rate_source,
            "analysis_rate_hz": doc["analysis_rate_hz"],
            "f_max_hz": doc["f_max_hz"],
            "subject": doc["subject"],
            "format": self.params.format,
            "monitored": self.monitored,
            "car": self.car,
            "identity": {
                "car_id": self.identity.car_id,
                "train_id": self.identity.train_id,
                "vehicle_car": self.car,
                "monitored": self.monitored,
                "vehicle_digest": self.identity.vehicle_digest,
                "vehicle_source": self.vehicle_source,
            },
            "speed_kmh_median": self.speed.median_kmh(),
            "speed_first_s": self.speed.first_s,
            "warnings": list(self.warnings),
            "lost": self.losses.to_json(),
            "channels": {
                self.topics[c]: {**r, "weighted_rms_record_ms2": self.record_wk_rms.get(c, math.nan)}
                for c, r in doc["channels"].items() if c in self.topics
            },
            "equipment": doc["equipment"],
            "truth": {k: {kk: _number(vv) for kk, vv in v.items()} for k, v in self.truth[-1][1].items()}
            if self.truth else None,
            "tracks": doc.get("tracks", {}),
        }
        if psd:
            out["frequency_hz"] = doc["frequency_hz"]
            out["psd"] = {self.topics[c]: p for c, p in doc["psd"].items() if c in self.topics}
        if trends:
            out["trends"] = {n: dataclasses.asdict(t) for n, t in self.trends.items()}
        return out


@dataclasses.dataclass(frozen=True)
class BagFailure:
    """A bag that could not be analysed, and why (one line)."""

    bag: str
    error: str

    def to_json(self) -> dict[str, Any]:
        return {"bag": self.bag, "error": self.error}


def _number(text: str) -> Any:
    """A ``sim/truth`` value as the number or boolean it is (diagnostics carry text), else the text."""
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def truth_value(record: dict[str, dict[str, str]], item: str) -> float | None:
    """The true unbalance of ``item`` in a ``sim/truth`` record (g·m), None when absent."""
    try:
        return float(record[item][contract.TruthKey.UNBALANCE_GM])
    except (KeyError, ValueError):
        return None
