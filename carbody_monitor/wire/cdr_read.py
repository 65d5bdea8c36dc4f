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


class _Cursor:
    __slots__ = ("buf", "pos")

    def __init__(self, buf: bytes) -> None:
        self.buf, self.pos = buf, 4

    def u32(self) -> int:
        self.pos += (-(self.pos - 4)) % 4
        (v,) = _U32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return int(v)

    def string(self) -> str:
        n = self.u32()
        if n < 1 or self.pos + n > len(self.buf) or self.buf[self.pos + n - 1] != 0:
            raise ValueError("string")
        s = self.buf[self.pos : self.pos + n - 1].decode()
        self.pos += n
        return s


def read_diagnostics(data: bytes | memoryview) -> tuple[float, list[tuple[int, str, str, str, dict[str, str]]]] | None:
    """(stamp s, [(level byte, name, message, hardware_id, values)]) of a DiagnosticArray, None when it is not
    plain little-endian CDR or does not read cleanly to its end (the caller then uses the general decoder).

    Positions are kept in local variables, not a :class:`_Cursor`: a simulator truth message holds ~14 strings,
    and the method calls were half of its decoding (27 → 12 µs a message, measured on an hour's 3,600).
    """
    buf = bytes(data)
    size = len(buf)
    if buf[:4] != CDR_LE or size < 16:
        return None
    u32 = _U32.unpack_from

    def string(pos: int) -> tuple[str, int]:
        pos += -pos & 3  # aligned to 4 after the 4-byte encapsulation header: the same as from the start
        (n,) = u32(buf, pos)
        end = pos + 4 + n
        if n < 1 or end > size or buf[end - 1] != 0:
            raise ValueError("string")
        return buf[pos + 4 : end - 1].decode(), end

    def count(pos: int) -> tuple[int, int]:
        pos += -pos & 3
        return int(u32(buf, pos)[0]), pos + 4

    try:
        sec, nsec = _STAMP.unpack_from(buf, 4)
        _, pos = string(12)  # frame_id
        n_status, pos = count(pos)
        out = []
        for _ in range(n_status):
            if pos >= size:
                return None
            level = buf[pos]
            name, pos = string(pos + 1)
            message, pos = string(pos)
            hw, pos = string(pos)
            n_values, pos = count(pos)
            values = {}
            for _ in range(n_values):
                key, pos = string(pos)
                values[key], pos = string(pos)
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
        c = _Cursor(buf)
        declared = None
        for k in range(c.u32()):
            c.string()  # label
            size = c.u32()
            c.u32()  # stride
            declared = size if k == 0 else declared
        c.u32()  # data_offset
        n = c.u32()
    except (struct.error, ValueError, UnicodeDecodeError):
        return None
    item = np.dtype(dtype).itemsize
    if n:  # (an empty sequence is not padded)
        c.pos += (-(c.pos - 4)) % item
    if c.pos + item * n > len(buf) or len(buf) - (c.pos + item * n) > 3:
        return None
    return np.frombuffer(buf, dtype, n, c.pos).astype(np.float64), declared
