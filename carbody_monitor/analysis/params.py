"""Analysis parameters, read from ``config/analysis.yaml`` (section ``/**/analysis_node: ros__parameters``).

The same file configures the analysis node and the offline ``carbody-monitor analyze``. Fields
declared ``live`` can be changed on a running node; the others are read-only.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from carbody_monitor import contract
from carbody_monitor.paths import config_path
from carbody_monitor.schema import live_fields, load_node_params, param, with_values
from carbody_monitor.settings import ManagedParams, StreamFallback, VehicleSelection


@dataclasses.dataclass(frozen=True)
class AnalysisParams(ManagedParams, StreamFallback, VehicleSelection):
    """Every analysis setting, with unit and range (the shared ones declared in :mod:`carbody_monitor.settings`)."""

    format: str = param("block", choices=contract.FORMATS, doc="accelerometer message format")
    imu_decode: str = param(
        "raw", choices=("raw", "typed"),
        doc="imu format: raw CDR decoded in numpy batches (raw), or one rclpy message each (typed, the old path)",
    )
    executor: str = param(
        "batched", choices=("batched", "events", "single"),
        doc="node: rclpy's SingleThreadedExecutor with the accel topics' queues taken every 0.2 s (batched: no "
            "callback per message), one callback per message (single), or, imu format, rclpy's EventsExecutor",
    )
    channels: tuple[str, ...] = param(
        default_factory=lambda: contract.CHANNELS, choices=contract.CHANNELS, min_items=1, doc="accel/<channel>"
    )
    topics: tuple[str, ...] = param(
        default_factory=tuple,
        doc="ROLE=TOPIC[:AXIS] per channel, e.g. floor=/imu_floor/data:z (empty: the .../accel/<channel> topics)",
    )
    speed_topic: str = param(
        "", doc="speed topic: std_msgs/Float64, geometry_msgs/TwistStamped or nav_msgs/Odometry ('' = vehicle/speed)"
    )
    machine_config: str = param(
        "", doc="machine YAML: items monitored without a car model, instead of the vehicle ('' = the car)"
    )
    stream_info_timeout_s: float = param(
        2.0, unit="s", ge=0, le=60, doc="hold data this long for accel/stream_info before using sample_rate_hz"
    )
    expected_block_size: int = param(0, ge=0, le=1 << 20, doc="samples per block message (0: any)")
    resolution_hz: float = param(
        0.25, unit="Hz", gt=0, le=100,
        doc="Welch frequency resolution: segments of rate/resolution samples (4 s at 0.25 Hz), at any rate",
    )
    overlap: float = param(0.5, unit="-", ge=0, lt=1, doc="Welch segment overlap (fraction of a segment)")
    n_averages: int = param(8, ge=1, le=1000, doc="segments averaged")
    window: str = param("hann", choices=("hann", "hamming", "blackman", "flattop", "boxcar"), doc="Welch window")
    f_min_hz: float = param(5.0, unit="Hz", ge=0, doc="lower edge of the peak search")
    f_max_hz: float = param(
        200.0, unit="Hz", gt=0, doc="upper edge of the peak search (at most 0.45 x the analysis rate is used)"
    )
    max_analysis_rate_hz: float = param(
        4096.0, unit="Hz", ge=100, le=100000,
        doc="a channel sampled faster is decimated (anti-alias FIR) to at most this rate for the PSD",
    )
    rate_fit_s: float = param(
        10.0, unit="s", gt=0, le=3600,
        doc="stamped samples: the rate is fitted to stamp vs count over windows this long",
    )
    rate_tolerance: float = param(
        0.005, unit="-", gt=0, le=0.5, doc="stamps' rate off the stream's rate by more than this: rate_mismatch"
    )
    topic_rate_tolerance: float = param(
        0.1, unit="-", gt=0, le=1,
        doc="accel/<channel> frequency status: messages per second off the expected by more than this (WARN; "
            "diagnostic_updater's FrequencyStatus default: arrivals jitter with the transport)",
    )
    max_fill_s: float = param(
        0.05, unit="s", ge=0, le=10, doc="stamped samples: a dropout up to this long is filled by interpolation"
    )
    prominence_db: float = param(10.0, unit="dB", gt=0, le=100, doc="peak prominence over the local floor", live=True)
    wlen_hz: float = param(8.0, unit="Hz", gt=0, le=100, doc="neighbourhood for prominence and floor")
    max_peaks: int = param(12, ge=1, le=100, doc="peaks reported per channel")
    analysis_interval_s: float = param(
        8.0, unit="s", ge=0, le=3600, doc="data time between analyses of the averaged PSD (0 = every segment)"
    )
    baseline_s: float = param(120.0, unit="s", ge=0, le=1e6, doc="data seconds to learn the baseline")
    growth_ratio: float = param(1.15, unit="-", gt=1, le=10, doc="amplitude growth the detector is tuned to", live=True)
    sigma_floor: float = param(0.03, unit="-", gt=0, le=1, doc="floor of the baseline scatter of ln(A)")
    cusum_h: float = param(5.0, unit="-", gt=0, le=1000, doc="CUSUM alarm threshold", live=True)
    min_duration_s: float = param(
        5.0, unit="s", ge=0, le=3600, doc="time a condition must hold to change state", live=True
    )
    limit_gm: float = param(4.0, unit="g*m", gt=0, le=1000, doc="unbalance limit (new equipment: 4 g*m)", live=True)
    error_margin: float = param(0.2, unit="-", ge=0, le=10, doc="ERROR above limit*(1+margin)", live=True)
    error_confidence: float = param(
        0.95, unit="-", ge=0.5, lt=1, doc="ERROR only when the lower bound at this confidence is above", live=True
    )
    warn_confidence: float = param(
        0.84, unit="-", ge=0.5, lt=1, doc="WARN when the lower bound at this confidence is above", live=True
    )
    false_detection: float = param(
        1e-4, unit="-", gt=0, le=0.1, doc="probability of calling noise a rotor line (per search window)", live=True
    )
    drift_fraction: float = param(
        0.03, unit="-", ge=0, le=0.2, doc="rotor frequency drift searched around the nominal (fraction)"
    )
    calibration_file: str = param("", doc="influence coefficients from `carbody-monitor calibrate` ('' = model)")
    mount_averages: int = param(
        64, ge=4, le=10000, doc="floor/equipment Welch segment pairs averaged for the mount transmissibility"
    )
    mount_baseline_s: float = param(300.0, unit="s", ge=0, le=1e6, doc="data seconds to learn the mount frequency")
    mount_change: float = param(
        0.05, unit="-", gt=0, le=1, doc="mount frequency change from its baseline that is a WARN (fraction)", live=True
    )
    mount_broken: float = param(
        0.30, unit="-", gt=0, le=1, doc="mount frequency change from its baseline that is an ERROR", live=True
    )
    bearing_window_s: float = param(
        5.0, unit="s", gt=0.5, le=120, doc="bearing envelope analysis: window length (full-rate samples)"
    )
    bearing_averages: int = param(8, ge=1, le=1000, doc="bearing envelope spectra averaged (windows)")
    bearing_slip: float = param(
        0.015, unit="-", gt=0, le=0.1, doc="bearing defect frequency searched within this fraction (slip)"
    )
    bearing_error_ratio: float = param(
        4.0, unit="-", gt=1, le=1000, doc="defect line grown this much over its level when first named: ERROR",
        live=True,
    )
    speed_bin_kmh: float = param(25.0, unit="km/h", gt=0, le=500, doc="speed bin of the floor baseline")
    flat_threshold: float = param(
        1e-6, unit="m/s^2", ge=0, doc="peak-to-peak range below which a block is flat (dead sensor)"
    )
    stale_timeout_s: float = param(3.0, unit="s", gt=0, le=3600, doc="no data for this long: STALE")
    speed_timeout_s: float = param(5.0, unit="s", gt=0, le=3600, doc="no speed for this long: STALE")
    problem_hold_s: float = param(10.0, unit="s", gt=0, le=3600, doc="a problem keeps WARN this long")
    machine_class: str = param("I", choices=("I", "II", "III", "IV"), doc="ISO 10816-1 class of the equipment")
    catalogue: str = param("", doc="catalogue YAML ('' = packaged config/catalogue.yaml)")
    baseline_file: str = param("", doc="JSON baseline to load instead of learning ('' = learn)")
    report_period_s: float = param(1.0, unit="s", gt=0, le=3600, doc="diagnostics period")
    publish_psd: bool = param(True, doc="publish psd/<channel>", live=True)
    foxglove_port: int = param(0, unit="-", ge=0, le=65535,
                               doc="Foxglove live view: WebSocket port on 127.0.0.1 (0 = off; foxglove extra)")

    def __post_init__(self) -> None:
        contract.parse_topic_map(self.topics)  # raises ValueError naming the entry and what is allowed
        if self.f_min_hz >= self.f_max_hz:
            raise ValueError(f"f_min_hz = {self.f_min_hz:g} must be < f_max_hz = {self.f_max_hz:g}")


NODE = "analysis_node"
LIVE = live_fields(AnalysisParams)


def _file(path: str | Path | None) -> str | Path:
    """The parameter file as given (named so in messages), default the packaged ``config/analysis.yaml``."""
    return path or config_path("analysis.yaml")


def load_analysis_params(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> AnalysisParams:
    """Load the analysis parameters from a ROS 2 parameter file (default ``config/analysis.yaml``)."""
    return load_node_params(AnalysisParams, _file(path), NODE, overrides)


def with_overrides(p: AnalysisParams, values: dict[str, Any], path: str | Path | None = None) -> AnalysisParams:
    """``p`` (loaded from the file ``path``) with ``values`` too: :func:`load_analysis_params` with them added to
    its overrides, checked the same way and naming the same file, from one conversion of those values alone."""
    return with_values(p, values, str(_file(path)), f"/**/{NODE}.ros__parameters")
