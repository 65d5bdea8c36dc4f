"""sensor_msgs/Imu from raw CDR in batches: numpy at the stream's fixed offsets, instead of one deserialisation each.

A driver publishing per-sample ``sensor_msgs/Imu`` at 1–5 kHz sends messages that differ only in their
values: the layout is fixed by the length of ``header.frame_id``. In XCDR1 little-endian (what every
ROS 2 RMW sends; the 4-byte encapsulation header ``00 01 00 00``), with offsets from the start of
the message::

    4   int32   header.stamp.sec
    8   uint32  header.stamp.nanosec
    12  uint32  frame_id length L (with its NUL), then L bytes
    a = 4 + align8(8 + 4 + L)   orientation (4 × float64), then its covariance (9 × float64),
                                angular_velocity (3), its covariance (9), linear_acceleration (3)
    a + 200 float64 linear_acceleration.x (a + 208 y, a + 216 z)

(primitives aligned to their size relative to the end of the encapsulation header). A batch of
messages of one length is joined and viewed as a 2-D byte array: the stamps and z are two strided
columns (any axis of linear_acceleration: ``AXIS_OFFSET``). A message whose length, encapsulation or
frame_id length differs from the batch's is decoded on its own by rosbags (the slow, general path) —
nothing is dropped or misread. Why our own code: rosbags' and rclpy's deserialisers build a Python object
per message, which at 6,000 messages a second costs most of a core (``bench/bench_imu.py``); this reads two
numbers per message.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.contract import IMU
from carbody_monitor.wire.cdr_read import CDR_LE
from carbody_monitor.wire.messages import decode_imu
from carbody_monitor.wire.types import serialize, typestore

Array = NDArray[np.float64]

CDR_LE_U4 = int.from_bytes(CDR_LE, "little")  #: the encapsulation header read as one little-endian uint32
AXIS_OFFSET = {"x": -16, "y": -8, "z": 0}  #: bytes from linear_acceleration.z


def layout(frame_id_len: int) -> int:
    """Offset of ``linear_acceleration.z`` for a ``frame_id`` of ``frame_id_len`` bytes with its NUL."""
    body = 8 + 4 + frame_id_len  # stamp, length, chars (relative to the body)
    return 4 + ((body + 7) // 8) * 8 + 216


def decode_batch(
    messages: list[bytes], axis: str = "z"
) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """(stamps s, linear_acceleration.<axis>, number unreadable) of raw Imu messages, in their order.

    An unreadable message (truncated, not an Imu) is left out of both arrays and counted.
    """
    n = len(messages)
    stamps = np.empty(n)
    z = np.empty(n)
    if n == 0:
        return stamps, z, 0
    first = messages[0]
    size = len(first)
    fl = int.from_bytes(first[12:16], "little") if size >= 16 else -1
    off = layout(fl) + AXIS_OFFSET[axis] if fl >= 0 else -1
    fast = [
        i for i, m in enumerate(messages)
        if len(m) == size and m[:4] == CDR_LE and m[12:16] == first[12:16]
    ] if size >= off - AXIS_OFFSET[axis] + 8 + 72 and first[:4] == CDR_LE else []
    if fast:
        idx = np.asarray(fast)
        arr = np.frombuffer(b"".join(messages[i] for i in fast), dtype=np.uint8).reshape(len(fast), size)
        sec = arr[:, 4:8].copy().view("<i4")[:, 0].astype(np.float64)
        nsec = arr[:, 8:12].copy().view("<u4")[:, 0].astype(np.float64)
        stamps[idx] = sec + nsec * 1e-9
        z[idx] = arr[:, off : off + 8].copy().view("<f8")[:, 0]
    good = np.ones(n, dtype=bool)
    if len(fast) < n:
        for i in sorted(set(range(n)) - set(fast)):
            try:
                stamps[i], z[i] = decode_imu(messages[i], axis)
            except Exception:  # rosbags raises several types for garbage: counted by the caller
                good[i] = False
    bad = int(n - np.count_nonzero(good))
    return (stamps[good], z[good], bad) if bad else (stamps, z, 0)


def decode_fixed(fixed: Any, axis: str = "z") -> tuple[NDArray[np.float64], NDArray[np.float64], int] | None:
    """(stamps s, linear_acceleration.<axis>, 0) of a chunk's Imu messages of one length
    (:class:`carbody_monitor.bag.chunks.Fixed`), reading only the bytes of the stamp and the axis; None when
    they do not share one layout (another encapsulation or frame_id length: decode them with
    :func:`decode_batch`)."""
    n = fixed.starts.size
    if n == 0 or fixed.size < 16:
        return None
    enc, fls = fixed.scalar(0, "<u4"), fixed.scalar(12, "<u4")
    if not (np.all(enc == CDR_LE_U4) and np.all(fls == fls[0])):
        return None
    off = layout(int(fls[0])) + AXIS_OFFSET[axis]
    if off + 8 > fixed.size:
        return None
    sec = fixed.scalar(4, "<i4").astype(np.float64)
    nsec = fixed.scalar(8, "<u4").astype(np.float64)
    z = fixed.scalar(off, "<f8").astype(np.float64)
    return sec + nsec * 1e-9, z, 0


def encode_batch(stamps_s: Array, acc: Array, frame_id: str = "imu_link") -> list[bytes]:
    """Per-sample Imu CDR: ``stamps_s`` (N,) and ``acc`` (N, 3) m/s² in x, y, z; orientation unknown.

    One message is serialised by rosbags (the Jazzy type store) and copied, its stamp and acceleration
    written at the offsets of :func:`layout` — the inverse of :func:`decode_batch`.
    """
    ts = typestore()
    t = ts.types
    hdr = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=frame_id)
    v3 = t["geometry_msgs/msg/Vector3"]
    cov = np.zeros(9)
    cov[0] = -1.0  # orientation unknown (REP 145)
    msg = t[IMU](
        header=hdr, orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=cov, angular_velocity=v3(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=cov,
        linear_acceleration=v3(x=0.0, y=0.0, z=0.0), linear_acceleration_covariance=np.zeros(9),
    )
    template = np.frombuffer(serialize(msg, IMU), dtype=np.uint8)
    n = stamps_s.size
    arr = np.tile(template, (n, 1))
    sec = np.floor(stamps_s).astype(np.int64)
    nsec = np.round((stamps_s - sec) * 1e9).astype(np.int64)
    over = nsec >= 1_000_000_000
    sec[over] += 1
    nsec[over] -= 1_000_000_000
    arr[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
    arr[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    z = layout(len(frame_id) + 1)
    arr[:, z - 16 : z + 8] = np.ascontiguousarray(acc, dtype="<f8").view(np.uint8).reshape(n, 24)
    return [r.tobytes() for r in arr]
