"""Bags as a ROS 2 IMU driver and ``ros2 bag record`` leave them, for validation on recordings we did not make.

A driver publishes ``sensor_msgs/Imu`` per sample with ``header.stamp`` from its own clock (jittered,
sometimes repeated, with dropouts); ``ros2 bag record`` stores every message with the time it arrived and
knows nothing of our ``accel/stream_info`` or ``custom_data``. :func:`write_driver_bag` writes exactly that
with rosbags' own rosbag2 writer (version 9, MCAP), so the offline analysis meets a bag it did not write.

The messages are made by :func:`carbody_monitor.wire.imu_cdr.encode_batch` (one message serialised by
rosbags, stamps and accelerations patched at their fixed offsets), so a million samples take seconds.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import StoragePlugin, Writer

from carbody_monitor.contract import FLOAT64, IMU, ODOMETRY, TWIST_STAMPED
from carbody_monitor.wire.imu_cdr import encode_batch
from carbody_monitor.wire.messages import float64_cdr
from carbody_monitor.wire.types import serialize, typestore

Array = NDArray[np.float64]
LATENCY_S = 0.001  #: the recorder receives a message this long after its stamp


def speed_cdr(t_s: float, v_mps: float, msgtype: str) -> bytes:
    """A speed message of ``msgtype``: Float64 (the value), TwistStamped or Odometry (v along x, stamped)."""
    t = typestore().types
    if msgtype == FLOAT64:
        return float64_cdr(v_mps)
    sec = int(t_s // 1)
    hdr = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t_s - sec) * 1e9)
                                                                          % 1_000_000_000), frame_id="base_link")
    v3 = t["geometry_msgs/msg/Vector3"]
    twist = t["geometry_msgs/msg/Twist"](linear=v3(x=v_mps, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=0.0))
    if msgtype == TWIST_STAMPED:
        return serialize(t[TWIST_STAMPED](header=hdr, twist=twist), TWIST_STAMPED)
    pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                       orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    msg = t[ODOMETRY](header=hdr, child_frame_id="base_link",
                      pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                      twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))
    return serialize(msg, ODOMETRY)


def write_driver_bag(
    path: str | Path,
    imu: Mapping[str, tuple[Array, Array]],
    speed: tuple[Array, Array] | None = None,
    speed_topic: str = "/odom_speed",
    speed_type: str = FLOAT64,
) -> Path:
    """A rosbag2 MCAP bag (rosbags v9 writer) of per-sample Imu topics and an optional speed topic.

    ``imu`` maps topic → (stamps s, accelerations (N, 3) m/s²); ``speed`` is (times s, m/s) written as
    ``speed_type`` (``std_msgs/Float64``, ``geometry_msgs/TwistStamped`` or ``nav_msgs/Odometry``, along x).
    """
    path = Path(path)
    ts = typestore()
    records: list[tuple[int, int, bytes]] = []  # (log time ns, connection index, data)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = []
        for k, (topic, (stamps, acc)) in enumerate(imu.items()):
            conns.append(w.add_connection(topic, IMU, typestore=ts))
            log = np.maximum.accumulate(stamps) + LATENCY_S
            records += zip(np.round(log * 1e9).astype(np.int64).tolist(), [k] * stamps.size,
                           encode_batch(stamps, acc), strict=True)
        if speed is not None:
            conns.append(w.add_connection(speed_topic, speed_type, typestore=ts))
            k = len(conns) - 1
            times, values = speed
            pairs = zip(times.tolist(), values.tolist(), strict=True)
            records += [(round(t * 1e9), k, speed_cdr(t, v, speed_type)) for t, v in pairs]
        records.sort(key=lambda r: r[0])
        for t_ns, k, data in records:
            w.write(conns[k], t_ns, data)
    return path
