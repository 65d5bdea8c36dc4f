"""Message types: definitions for MCAP schemas and CDR (de)serialisation, Jazzy type store."""

from __future__ import annotations

import functools
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from carbody_monitor.wire.errors import UnknownTypeError


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    """The ROS 2 Jazzy type store of rosbags (Stores.LATEST is a newer distro)."""
    return get_typestore(Stores.ROS2_JAZZY)


def msgdef(msgtype: str) -> tuple[str, str]:
    """(ros2msg definition text with its dependencies, RIHS01 type hash) of a known type."""
    ts = typestore()
    if msgtype not in ts.fielddefs:
        raise UnknownTypeError(f"message type {msgtype} is not known (not in the ROS 2 Jazzy type store)")
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    try:
        digest = ts.hash_rihs01(msgtype)
    except Exception:  # pragma: no cover - hash support varies between rosbags versions
        digest = ""
    return text, digest


def register_schema(msgtype: str, encoding: str, data: bytes) -> bool:
    """Make a type embedded in a bag (ros2msg schema) known to the type store; False if impossible."""
    ts = typestore()
    if msgtype in ts.fielddefs:
        return True
    if encoding != "ros2msg" or not data:
        return False
    text = data.decode("utf-8", "replace")
    types: dict[str, Any] = {}
    try:
        parts = text.split("\n" + "=" * 80 + "\n")
        types.update(get_types_from_msg(parts[0], msgtype))
        for part in parts[1:]:
            head, _, body = part.partition("\n")
            if head.startswith("MSG: "):
                name = head[5:].strip()
                if "/msg/" not in name:
                    name = name.replace("/", "/msg/", 1)
                types.update(get_types_from_msg(body, name))
        ts.register(types)
    except Exception:
        return False
    return msgtype in ts.fielddefs


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    return typestore().deserialize_cdr(data, msgtype)


def serialize(msg: Any, msgtype: str) -> bytes:
    return bytes(typestore().serialize_cdr(msg, msgtype))
