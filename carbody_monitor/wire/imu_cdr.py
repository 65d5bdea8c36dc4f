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
    a + 216 float64 linear_acceleration.z

(primitives aligned to their size relative to the end of the encapsulation header). A batch of
messages of one length is joined and viewed as a 2-D byte array: the stamps and z are two strided
columns. A message whose length, encapsulation or frame_id length differs from the batch's is
decoded on its own by rosbags (the slow, general path) — nothing is dropped or misread. Why our own
code: rosbags' and rclpy's deserialisers build a Python object per message, which at 6,000 messages
a second costs most of a core (``bench/bench_imu.py``); this reads two numbers per message.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.wire.messages import decode_imu

CDR_LE = b"\x00\x01\x00\x00"


def layout(frame_id_len: int) -> int:
    """Offset of ``linear_acceleration.z`` for a ``frame_id`` of ``frame_id_len`` bytes with its NUL."""
    body = 8 + 4 + frame_id_len  # stamp, length, chars (relative to the body)
    return 4 + ((body + 7) // 8) * 8 + 216


def decode_batch(messages: list[bytes]) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """(stamps s, linear_acceleration.z, number unreadable) of raw Imu messages, in their order.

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
    off = layout(fl) if fl >= 0 else -1
    fast = [
        i for i, m in enumerate(messages)
        if len(m) == size and m[:4] == CDR_LE and m[12:16] == first[12:16]
    ] if size >= off + 8 + 72 and first[:4] == CDR_LE else []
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
                stamps[i], z[i] = decode_imu(messages[i])
            except Exception:  # rosbags raises several types for garbage: counted by the caller
                good[i] = False
    bad = int(n - np.count_nonzero(good))
    return (stamps[good], z[good], bad) if bad else (stamps, z, 0)
