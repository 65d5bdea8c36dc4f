"""``diagnostic_msgs/DiagnosticArray`` and ``std_msgs/Float32MultiArray`` (and Float64MultiArray) read straight
from their CDR bytes.

Why our own reader: rosbags' generic deserializer builds a Python object per header, status and key–value
pair — 280 µs for one simulator truth message, a second of every recorded hour at 1 Hz — where walking the
bytes takes a tenth of that (a block: its layout, then its samples as one numpy view). Only little-endian
plain CDR (the encapsulation header ``00 01 00 00`` every ROS 2
middleware writes) is read here; anything else, or any inconsistency, returns None and the caller uses
rosbags, whose errors stay the ones a user sees. Layout (OMG CDR 1.0, alignment counted after the 4-byte
encapsulation header; ROS 2 ``string`` = uint32 length including the NUL, the bytes, the NUL)::

    Header   int32 sec, uint32 nanosec, string frame_id
    status   uint32 count, then per DiagnosticStatus: byte level, string name, string message,
             string hardware_id, uint32 count, then per KeyValue: string key, string value

    layout   uint32 count, then per MultiArrayDimension: string label, uint32 size, uint32 stride;
             uint32 data_offset
    data     uint32 count, then count float32 (float64: first padded to 8)
"""

from __future__ import annotations

import struct

import numpy as np
from numpy.typing import NDArray

CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _u32(buf: bytes, pos: int) -> tuple[int, int]:
    """The uint32 at ``pos`` aligned to 4 (after the 4-byte encapsulation header: the same as from the start),
    and the position after it."""
    pos += -pos & 3
    return int(_U32.unpack_from(buf, pos)[0]), pos + 4


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    """The string at ``pos`` (uint32 length including the NUL, the bytes, the NUL) and the position after it."""
    pos += -pos & 3  # (the uint32 read inline, not through _u32: a truth message holds ~14 strings)
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if n < 1 or end > len(buf) or buf[end - 1] != 0:
        raise ValueError("string")
    return buf[pos + 4 : end - 1].decode(), end


def read_diagnostics(data: bytes | memoryview) -> tuple[float, list[tuple[int, str, str, str, dict[str, str]]]] | None:
    """(stamp s, [(level byte, name, message, hardware_id, values)]) of a DiagnosticArray, None when it is not
    plain little-endian CDR or does not read cleanly to its end (the caller then uses the general decoder).

    Positions are passed along, not kept in a cursor object: a simulator truth message holds ~14 strings, and
    the cursor's method calls were half of its decoding (27 → 12 µs a message, measured on an hour's 3,600).
    """
    buf = bytes(data)
    size = len(buf)
    if buf[:4] != CDR_LE or size < 16:
        return None
    try:
        sec, nsec = _STAMP.unpack_from(buf, 4)
        _, pos = _string(buf, 12)  # frame_id
        n_status, pos = _u32(buf, pos)
        out = []
        for _ in range(n_status):
            if pos >= size:
                return None
            level = buf[pos]
            name, pos = _string(buf, pos + 1)
            message, pos = _string(buf, pos)
            hw, pos = _string(buf, pos)
            n_values, pos = _u32(buf, pos)
            values = {}
            for _ in range(n_values):
                key, pos = _string(buf, pos)
                values[key], pos = _string(buf, pos)
            out.append((level, name, message, hw, values))
    except (struct.error, ValueError, UnicodeDecodeError):
        return None
    if size - pos > 3:  # CDR pads to 4 at most: more left over is not this message
        return None
    return sec + nsec * 1e-9, out


def read_block(data: bytes | memoryview) -> tuple[NDArray[np.float64], int | None] | None:
    """(samples, the size the layout's first dimension declares or None) of a Float32MultiArray; None when it is
    not plain little-endian CDR or does not read cleanly to its end."""
    return _multi_array(data, "<f4")


def read_float64_array(data: bytes | memoryview) -> tuple[NDArray[np.float64], int | None] | None:
    """:func:`read_block` of a Float64MultiArray (a tachometer's ``[t, f, angle]``): its values are aligned to 8
    bytes, not 4."""
    return _multi_array(data, "<f8")


def _multi_array(data: bytes | memoryview, dtype: str) -> tuple[NDArray[np.float64], int | None] | None:
    buf = bytes(data)
    if buf[:4] != CDR_LE or len(buf) < 16:
        return None
    try:
        declared = None
        n_dims, pos = _u32(buf, 4)
        for k in range(n_dims):
            _, pos = _string(buf, pos)  # label
            size, pos = _u32(buf, pos)
            _, pos = _u32(buf, pos)  # stride
            declared = size if k == 0 else declared
        _, pos = _u32(buf, pos)  # data_offset
        n, pos = _u32(buf, pos)
    except (struct.error, ValueError, UnicodeDecodeError):
        return None
    item = np.dtype(dtype).itemsize
    if n:  # (an empty sequence is not padded)
        pos += (-(pos - 4)) % item
    if pos + item * n > len(buf) or len(buf) - (pos + item * n) > 3:
        return None
    return np.frombuffer(buf, dtype, n, pos).astype(np.float64), declared
