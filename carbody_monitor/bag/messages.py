"""The wire contract's messages as CDR bytes, and back (rosbags, Jazzy type store; no rclpy)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.bag.types import deserialize, serialize, typestore

BLOCK = "std_msgs/msg/Float32MultiArray"
IMU = "sensor_msgs/msg/Imu"
FLOAT64 = "std_msgs/msg/Float64"
DIAG = "diagnostic_msgs/msg/DiagnosticArray"


def _t(name: str) -> Any:
    return typestore().types[name]


def _time(t_s: float) -> Any:
    sec = math.floor(t_s)
    return _t("builtin_interfaces/msg/Time")(sec=int(sec), nanosec=round((t_s - sec) * 1e9) % 1_000_000_000)


def block_cdr(samples: NDArray[Any]) -> bytes:
    """Float32MultiArray: one dimension ``samples`` (size = stride = N) of float32."""
    x = np.asarray(samples, dtype=np.float32)
    dim = _t("std_msgs/msg/MultiArrayDimension")(label="samples", size=x.size, stride=x.size)
    layout = _t("std_msgs/msg/MultiArrayLayout")(dim=[dim], data_offset=0)
    return serialize(_t(BLOCK)(layout=layout, data=x), BLOCK)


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


def truth_cdr(t_s: float, truth: dict[str, dict[str, float]], speed_kmh: float, monitored: str) -> bytes:
    """sim/truth: one DiagnosticStatus per item with its true unbalance, rotor frequency and the speed."""
    kv = _t("diagnostic_msgs/msg/KeyValue")
    st = _t("diagnostic_msgs/msg/DiagnosticStatus")
    status = [
        st(
            level=0,
            name=f"sim/truth/{name}",
            message="ground truth of the simulator",
            hardware_id=name,
            values=[
                kv(key="unbalance_gm", value=f"{tr['unbalance_gm']:.6g}"),
                kv(key="rotor_hz", value=f"{tr['rotor_hz']:.6g}"),
                kv(key="speed_kmh", value=f"{speed_kmh:.6g}"),
                kv(key="sim_time_s", value=f"{t_s:.6f}"),
                kv(key="monitored", value=str(name == monitored).lower()),
            ],
        )
        for name, tr in truth.items()
    ]
    hdr = _t("std_msgs/msg/Header")(stamp=_time(t_s), frame_id="")
    return serialize(_t(DIAG)(header=hdr, status=status), DIAG)


def decode_block(data: bytes) -> tuple[NDArray[np.float64], int | None]:
    """Samples of a block message and the size its layout declares."""
    msg = deserialize(data, BLOCK)
    declared = int(msg.layout.dim[0].size) if msg.layout.dim else None
    return np.asarray(msg.data, dtype=np.float64), declared


def decode_imu(data: bytes) -> tuple[float, float]:
    """(stamp s, linear_acceleration.z) of an Imu message."""
    msg = deserialize(data, IMU)
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, float(msg.linear_acceleration.z)


def decode_float64(data: bytes) -> float:
    return float(deserialize(data, FLOAT64).data)


def decode_truth(data: bytes) -> dict[str, dict[str, str]]:
    """item → key → value of a sim/truth (or any DiagnosticArray) message."""
    msg = deserialize(data, DIAG)
    return {s.hardware_id or s.name: {kv.key: kv.value for kv in s.values} for s in msg.status}
