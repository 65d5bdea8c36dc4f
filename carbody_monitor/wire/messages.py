"""The wire contract's messages as CDR bytes, and back (rosbags, Jazzy type store; no rclpy).

The nodes publish the low-rate DiagnosticArray topics (``sim/truth``, ``accel/stream_info``,
``/diagnostics``) as these bytes too, so each message has one encoder.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.contract import (
    BLOCK,
    DIAG,
    FLOAT64,
    FLOAT64_ARRAY,
    IMU,
    LEVEL_BYTES,
    LEVEL_NAMES,
    SAMPLES_LABEL,
    TWIST_STAMPED,
    split_time,
)
from carbody_monitor.wire.cdr_read import read_block, read_diagnostics, read_float64_array
from carbody_monitor.wire.diagnostics import (
    Status,
    StreamIdentity,
    StreamInfo,
    StreamInfoError,
    parse_identity,
    parse_stream_info,
)
from carbody_monitor.wire.types import deserialize, serialize, typestore


def _t(name: str) -> Any:
    return typestore().types[name]


def _time(t_s: float) -> Any:
    sec, nanosec = split_time(t_s)
    return _t("builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec)


def block_cdr(samples: NDArray[Any]) -> bytes:
    """Float32MultiArray: one dimension ``samples`` (size = stride = N) of float32."""
    x = np.asarray(samples, dtype=np.float32)
    dim = _t("std_msgs/msg/MultiArrayDimension")(label=SAMPLES_LABEL, size=x.size, stride=x.size)
    layout = _t("std_msgs/msg/MultiArrayLayout")(dim=[dim], data_offset=0)
    return serialize(_t(BLOCK)(layout=layout, data=x), BLOCK)


def rotor_cdr(t_s: float, f_hz: float, angle_rad: float) -> bytes:
    """The tachometer reference ``[t_s, f_hz, angle_rad]`` as Float64MultiArray (see contract.rotor_topic)."""
    x = np.array([t_s, f_hz, angle_rad], dtype=np.float64)
    dim = _t("std_msgs/msg/MultiArrayDimension")(label="t_f_angle", size=3, stride=3)
    layout = _t("std_msgs/msg/MultiArrayLayout")(dim=[dim], data_offset=0)
    return serialize(_t(FLOAT64_ARRAY)(layout=layout, data=x), FLOAT64_ARRAY)


def decode_rotor(data: bytes) -> tuple[float, float, float]:
    """(t_s, f_hz, angle_rad) of a tachometer reference; ValueError when it is not one."""
    fast = read_float64_array(data)  # (rosbags builds its deserializer at the first message: 0.16 s)
    x = fast[0] if fast is not None else np.asarray(deserialize(data, FLOAT64_ARRAY).data, dtype=np.float64)
    if x.size != 3 or not np.all(np.isfinite(x)) or x[1] <= 0:
        raise ValueError(f"not a rotor reference [t_s, f_hz, angle_rad]: {x[:4]!r}")
    return float(x[0]), float(x[1]), float(x[2])


def imu_cdr(t_s: float, z: float, frame_id: str) -> bytes:
    """Imu with only ``linear_acceleration.z`` (gravity included), orientation unknown (cov[0] = -1)."""
    hdr = _t("std_msgs/msg/Header")(stamp=_time(t_s), frame_id=frame_id)
    vec = _t("geometry_msgs/msg/Vector3")
    cov0 = np.zeros(9)
    ocov = cov0.copy()
    ocov[0] = -1.0
    msg = _t(IMU)(
        header=hdr,
        orientation=_t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=ocov,
        angular_velocity=vec(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=cov0,
        linear_acceleration=vec(x=0.0, y=0.0, z=float(z)),
        linear_acceleration_covariance=cov0,
    )
    return serialize(msg, IMU)


def float64_cdr(v: float) -> bytes:
    return serialize(_t(FLOAT64)(data=float(v)), FLOAT64)


def diagnostics_cdr(t_s: float, statuses: list[Status], frame_id: str = "") -> bytes:
    """DiagnosticArray stamped ``t_s`` (s) holding ``statuses``."""
    kv = _t("diagnostic_msgs/msg/KeyValue")
    st = _t("diagnostic_msgs/msg/DiagnosticStatus")
    status = [
        st(
            level=LEVEL_BYTES[s.level],
            name=s.name,
            message=s.message,
            hardware_id=s.hardware_id,
            values=[kv(key=k, value=v) for k, v in s.values.items()],
        )
        for s in statuses
    ]
    hdr = _t("std_msgs/msg/Header")(stamp=_time(t_s), frame_id=frame_id)
    return serialize(_t(DIAG)(header=hdr, status=status), DIAG)


def decode_diagnostics(data: bytes | memoryview) -> tuple[float, list[Status]]:
    """(stamp s, statuses) of a DiagnosticArray (read from its bytes; rosbags for any other encoding)."""
    fast = read_diagnostics(data)
    if fast is not None:
        stamp_s, rows = fast
        return stamp_s, [Status(name, LEVEL_NAMES.get(level, "ERROR"), message, hw, values)
                         for level, name, message, hw, values in rows]
    msg = deserialize(data, DIAG)
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return stamp, [
        Status(
            s.name,
            LEVEL_NAMES.get(int(s.level), "ERROR"),
            s.message,
            s.hardware_id,
            {kv.key: kv.value for kv in s.values},
        )
        for s in msg.status
    ]


def decode_stream_info(data: bytes | memoryview) -> dict[str, StreamInfo]:
    """channel → :class:`StreamInfo` of an ``accel/stream_info`` message; any defect is a StreamInfoError."""
    return decode_stream(data)[0]


def decode_stream(data: bytes | memoryview) -> tuple[dict[str, StreamInfo], StreamIdentity | None]:
    """The channels an ``accel/stream_info`` message describes and its identity (None: it has none)."""
    try:
        statuses = decode_diagnostics(data)[1]
    except Exception as exc:  # rosbags raises several kinds for a CDR it cannot read
        raise StreamInfoError(f"stream_info: not a readable DiagnosticArray ({type(exc).__name__})") from None
    return parse_stream_info(statuses), parse_identity(statuses)


def decode_block(data: bytes) -> tuple[NDArray[np.float64], int | None]:
    """Samples of a block message and the size its layout declares (read from its bytes; rosbags for any other
    encoding)."""
    fast = read_block(data)
    if fast is not None:
        return fast
    msg = deserialize(data, BLOCK)
    declared = int(msg.layout.dim[0].size) if msg.layout.dim else None
    return np.asarray(msg.data, dtype=np.float64), declared


def decode_imu(data: bytes, axis: str = "z") -> tuple[float, float]:
    """(stamp s, linear_acceleration.<axis>) of an Imu message."""
    msg = deserialize(data, IMU)
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, float(getattr(msg.linear_acceleration, axis))


def decode_speed(data: bytes, msgtype: str) -> tuple[float, float | None]:
    """(speed m/s, header stamp s or None) of a speed message: ``std_msgs/Float64`` (the value),
    ``geometry_msgs/TwistStamped`` (|twist.linear|) or ``nav_msgs/Odometry`` (|twist.twist.linear|)."""
    if msgtype == FLOAT64:
        return float(deserialize(data, FLOAT64).data), None
    msg = deserialize(data, msgtype)
    lin = msg.twist.linear if msgtype == TWIST_STAMPED else msg.twist.twist.linear
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return float(np.sqrt(lin.x**2 + lin.y**2 + lin.z**2)), (stamp if stamp > 0 else None)


def decode_float64(data: bytes) -> float:
    return float(deserialize(data, FLOAT64).data)
