"""Status records of the contract's DiagnosticArray topics, encoded and decoded in one place (no rclpy).

Three topics carry ``diagnostic_msgs/DiagnosticArray``: ``sim/truth`` (the simulator's ground truth,
one status per item), ``accel/stream_info`` (what the accelerometer stream says of itself, one
status per channel) and ``/diagnostics`` (the monitor's report, see
:mod:`carbody_monitor.analysis.report`). A :class:`Status` is one ``DiagnosticStatus`` as plain
data; :mod:`carbody_monitor.wire.messages` turns a list of them into CDR bytes and back, which the
nodes publish as they are, so every encoder and decoder of these topics is here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from carbody_monitor import contract
from carbody_monitor.contract import IdentityKey, StreamKey, TruthKey
from carbody_monitor.model.config import vehicle_config_from_yaml, vehicle_config_to_yaml, vehicle_digest
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.wire.errors import DecodeError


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


class StreamInfoError(DecodeError):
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


# ---------------------------------------------------------------- accel/stream_info: whose stream
@dataclasses.dataclass(frozen=True)
class StreamIdentity:
    """Whose data a stream carries and the model it comes from (the ``identity`` status of stream_info).

    ``car_id``/``train_id`` name the car in the fleet; ``vehicle_car`` and ``monitored`` select the car and
    the instrumented item of the vehicle configuration ``vehicle_config`` (YAML, its digest beside it).
    """

    car_id: str = ""
    train_id: str = ""
    vehicle_car: str = ""
    monitored: str = ""
    items: tuple[str, ...] = ()
    vehicle_digest: str = ""
    vehicle_config: str = ""

    def status(self) -> Status:
        values = {
            IdentityKey.CAR_ID: self.car_id,
            IdentityKey.TRAIN_ID: self.train_id,
            IdentityKey.VEHICLE_CAR: self.vehicle_car,
            IdentityKey.MONITORED: self.monitored,
            IdentityKey.ITEMS: ",".join(self.items),
            IdentityKey.VEHICLE_DIGEST: self.vehicle_digest,
            IdentityKey.VEHICLE_CONFIG: self.vehicle_config,
        }
        return Status(contract.IDENTITY_STATUS, contract.OK, "whose stream this is", self.car_id, values)

    def vehicle(self, source: str = "accel/stream_info identity") -> VehicleConfig | None:
        """The vehicle configuration the stream declares (car and item selected), None when it declares none.

        Raises StreamInfoError when its text does not match its digest, ConfigError when it is no configuration.
        """
        if not self.vehicle_config:
            return None
        got = vehicle_digest(self.vehicle_config)
        if self.vehicle_digest and got != self.vehicle_digest:
            raise StreamInfoError(f"{source}: vehicle_config digest {got} is not the declared {self.vehicle_digest}")
        cfg = vehicle_config_from_yaml(self.vehicle_config, source=f"{source} vehicle_config")
        if self.vehicle_car and self.vehicle_car in cfg.cars:
            cfg = cfg.with_car(self.vehicle_car, self.monitored or None)
        return cfg

    def custom_data(self) -> dict[str, str]:
        """The bag ``custom_data`` entries that carry this identity (what a recorder writes of it)."""
        CK = contract.CustomKey
        return {
            CK.CAR: self.car_id,
            CK.TRAIN: self.train_id,
            CK.VEHICLE_CAR: self.vehicle_car,
            CK.MONITORED: self.monitored,
            CK.ITEMS: ",".join(self.items),
            CK.VEHICLE_DIGEST: self.vehicle_digest,
            CK.VEHICLE_CONFIG: self.vehicle_config,
        }


def identity_of(cfg: VehicleConfig, car_id: str = "", train_id: str = "") -> StreamIdentity:
    """The identity of a stream of the car ``cfg`` (its selected car and monitored item), named ``car_id``."""
    text = vehicle_config_to_yaml(cfg)
    items = tuple(e.name for e in cfg.equipment)
    return StreamIdentity(car_id, train_id, cfg.car, cfg.monitored, items, vehicle_digest(text), text)


def parse_identity(statuses: list[Status]) -> StreamIdentity | None:
    """The identity a stream_info message carries, None when it has none (streams of other publishers)."""
    for s in statuses:
        if s.name != contract.IDENTITY_STATUS:
            continue
        v = s.values
        items = tuple(i for i in v.get(IdentityKey.ITEMS, "").split(",") if i)
        return StreamIdentity(
            v.get(IdentityKey.CAR_ID, ""),
            v.get(IdentityKey.TRAIN_ID, ""),
            v.get(IdentityKey.VEHICLE_CAR, ""),
            v.get(IdentityKey.MONITORED, ""),
            items,
            v.get(IdentityKey.VEHICLE_DIGEST, ""),
            v.get(IdentityKey.VEHICLE_CONFIG, ""),
        )
    return None
