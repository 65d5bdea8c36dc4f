"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``, a YAML string).

Metadata version 9 (Jazzy) writes enum names (``keep_last``, ``reliable``, ``volatile``,
``automatic``); versions 4–8 wrote numbers. Both are read.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import yaml

from carbody_monitor import yaml_input
from carbody_monitor.errors import ConfigError

HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"}


@dataclasses.dataclass(frozen=True)
class Qos:
    """One offered QoS profile (durations in ns; 0 = infinite / default)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "automatic"
    liveliness_lease_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        def dur(ns: int) -> dict[str, int]:
            # 0 s 0 ns: the rmw default (what rosbag2 records for unset deadlines and leases)
            return {"sec": max(ns, 0) // 1_000_000_000, "nsec": max(ns, 0) % 1_000_000_000}

        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": dur(self.deadline_ns),
            "lifespan": dur(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": dur(self.liveliness_lease_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }


def dump_profiles(profiles: list[Qos]) -> str:
    """The ``offered_qos_profiles`` YAML string of metadata version 9."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_dict() for p in profiles], default_flow_style=False, sort_keys=False).strip()


def _enum(value: Any, table: dict[int, str], default: str) -> str:
    if isinstance(value, int):
        return table.get(value, default)
    return str(value) if value is not None else default


def _int(v: Any) -> int:
    try:
        return max(0, min(int(v or 0), 2**31 - 1))
    except (TypeError, ValueError, OverflowError):
        return 0


def _ns(d: Any) -> int:
    if not isinstance(d, dict):
        return 0
    sec, nsec = _int(d.get("sec", 0)), _int(d.get("nsec", 0))
    if sec >= 2147483647:
        return 0
    return sec * 1_000_000_000 + nsec


def parse_profiles(text: Any) -> list[Qos]:
    """Profiles from an ``offered_qos_profiles`` value (YAML string or list; numbers or names).

    A value that is not a list of profiles (a damaged channel record) gives no profiles: the QoS is what a
    player falls back on, never a reason not to read the messages. A string read before is not parsed again
    (every bag of a recorder repeats the same few).
    """
    if isinstance(text, str):
        return list(_profiles_of_text(text))
    return _profiles(text)


@functools.lru_cache(maxsize=256)
def _profiles_of_text(text: str) -> tuple[Qos, ...]:
    return tuple(_profiles(text))


def _profiles(text: Any) -> list[Qos]:
    try:
        data = yaml_input.parse(text, "offered_qos_profiles") if isinstance(text, str) else text
    except ConfigError:
        return []
    if not data:
        return []
    out = []
    for p in data if isinstance(data, list) else []:
        if not isinstance(p, dict):
            continue
        out.append(
            Qos(
                history=_enum(p.get("history"), HISTORY, "keep_last"),
                depth=_int(p.get("depth", 0)),
                reliability=_enum(p.get("reliability"), RELIABILITY, "reliable"),
                durability=_enum(p.get("durability"), DURABILITY, "volatile"),
                deadline_ns=_ns(p.get("deadline")),
                lifespan_ns=_ns(p.get("lifespan")),
                liveliness=_enum(p.get("liveliness"), LIVELINESS, "automatic"),
                liveliness_lease_ns=_ns(p.get("liveliness_lease_duration")),
                avoid_ros_namespace_conventions=bool(p.get("avoid_ros_namespace_conventions", False)),
            )
        )
    return out


# The publisher profiles of the wire contract, as a bag stores them (the nodes convert them to rclpy).
BLOCK_QOS = Qos(depth=1000)  #: accel/<channel>, block format: reliable (gaps are real losses), seconds deep
IMU_QOS = Qos(depth=5, reliability="best_effort")  #: accel/<channel>, imu: rclpy's sensor-data profile
SPEED_QOS = Qos(depth=10)  #: vehicle/speed
TRUTH_QOS = Qos(depth=10)  #: sim/truth
STREAM_INFO_QOS = Qos(depth=1, durability="transient_local")  #: accel/stream_info, latched for late joiners


def accel_qos(fmt: str) -> Qos:
    """The accelerometer publisher profile of a format (``block`` or ``imu``)."""
    return IMU_QOS if fmt == "imu" else BLOCK_QOS
