"""Status records of the contract's DiagnosticArray topics, encoded and decoded in one place (no rclpy).

Three topics carry ``diagnostic_msgs/DiagnosticArray``: ``sim/truth`` (the simulator's ground truth,
one status per item), ``accel/stream_info`` (what the accelerometer stream says of itself, one
status per channel) and ``/diagnostics`` (the monitor's report, see
:mod:`carbody_monitor.analysis.report`). A :class:`Status` is one ``DiagnosticStatus`` as plain
data; :mod:`carbody_monitor.bag.messages` turns a list of them into CDR bytes and back, which the
nodes publish as they are, so every encoder and decoder of these topics is here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from carbody_monitor import contract
from carbody_monitor.contract import StreamKey, TruthKey
from carbody_monitor.errors import CarbodyMonitorError


@dataclasses.dataclass(frozen=True)
class Status:
    """One ``diagnostic_msgs/DiagnosticStatus``: level as a contract name (OK, WARN, ERROR, STALE)."""

    name: str
    level: str
    message: str
    hardware_id: str
    values: dict[str, str]

    def number(self, key: str) -> float:
        """A value as a float (nan when missing or not a number)."""
        try:
            return float(self.values.get(key, "nan"))
        except ValueError:
            return math.nan


def fmt(value: Any) -> str:
    """A key–value's text: floats with 6 significant digits, nan/None as ``nan``/``""``."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else "nan"
    return "" if value is None else str(value)


# ---------------------------------------------------------------- sim/truth
def truth_statuses(
    truth: dict[str, dict[str, float]], speed_kmh: float, t_s: float, monitored: str
) -> list[Status]:
    """``sim/truth``: one status per item with its true unbalance and rotor frequency, and the speed."""
    return [
        Status(
            name=f"{contract.TRUTH_STATUS}{name}",
            level=contract.OK,
            message="ground truth of the simulator",
            hardware_id=name,
            values={
                TruthKey.UNBALANCE_GM: fmt(tr[TruthKey.UNBALANCE_GM]),
                TruthKey.ROTOR_HZ: fmt(tr[TruthKey.ROTOR_HZ]),
                TruthKey.SPEED_KMH: fmt(speed_kmh),
                TruthKey.SIM_TIME_S: f"{t_s:.6f}",
                TruthKey.MONITORED: fmt(name == monitored),
            },
        )
        for name, tr in truth.items()
    ]


def parse_truth(statuses: list[Status]) -> dict[str, dict[str, str]]:
    """item → key → value of a ``sim/truth`` message."""
    return {s.hardware_id or s.name: dict(s.values) for s in statuses}


# ---------------------------------------------------------------- accel/stream_info
@dataclasses.dataclass(frozen=True)
class StreamInfo:
    """What an accelerometer stream says of itself (``accel/stream_info``)."""

    sample_rate_hz: float
    block_size: int
    format: str
    start_time_ns: int  # time of the first sample of the block with sequence first_sequence
    first_sequence: int
    frame_id: str = ""
    gravity_ms2: float = 0.0

    def block_start_s(self, sequence: int) -> float:
        """Time (s) of the first sample of the block with publication sequence ``sequence``."""
        return self.start_time_ns * 1e-9 + (sequence - self.first_sequence) * self.block_size / self.sample_rate_hz


class StreamInfoError(CarbodyMonitorError, ValueError):
    """A stream_info status that does not describe a usable stream."""


def stream_statuses(info: dict[str, dict[str, str]]) -> list[Status]:
    """``accel/stream_info``: one status per channel, named ``accel/<channel>``."""
    return [
        Status(
            name=contract.accel_topic(ch),
            level=contract.OK,
            message="accelerometer stream description",
            hardware_id=values.get(StreamKey.FRAME_ID, ch),
            values=dict(values),
        )
        for ch, values in info.items()
    ]


def parse_stream_info(statuses: list[Status]) -> dict[str, StreamInfo]:
    """channel → :class:`StreamInfo` of a stream_info message (raises StreamInfoError, one line)."""
    out = {}
    for s in statuses:
        ch = contract.channel_of(s.name)
        if ch is None:
            continue
        v = s.values
        try:
            info = StreamInfo(
                sample_rate_hz=float(v[StreamKey.SAMPLE_RATE_HZ]),
                block_size=int(v[StreamKey.BLOCK_SIZE]),
                format=v[StreamKey.FORMAT],
                start_time_ns=int(v.get(StreamKey.START_TIME_NS, "0")),
                first_sequence=int(v.get(StreamKey.FIRST_SEQUENCE, "1")),
                frame_id=v.get(StreamKey.FRAME_ID, ""),
                gravity_ms2=float(v.get(StreamKey.GRAVITY_MS2, "0")),
            )
        except (KeyError, ValueError) as exc:
            raise StreamInfoError(f"stream_info {s.name}: unreadable ({type(exc).__name__}: {exc})") from None
        if not (math.isfinite(info.sample_rate_hz) and 1.0 <= info.sample_rate_hz <= 1e6):
            raise StreamInfoError(
                f"stream_info {s.name}: sample_rate_hz = {info.sample_rate_hz:g} Hz (allowed: 1 to 1e6)"
            )
        if info.format not in contract.FORMATS or info.block_size < 1:
            raise StreamInfoError(
                f"stream_info {s.name}: format = {info.format!r}, block_size = {info.block_size} "
                f"(allowed: one of {', '.join(contract.FORMATS)}; >= 1)"
            )
        out[ch] = info
    return out
