"""The DiagnosticArray and multi-array byte readers give what rosbags' deserializer gives, and decline what they
cannot read."""

from __future__ import annotations

import numpy as np
import pytest

from carbody_monitor.contract import BLOCK, DIAG, FLOAT64_ARRAY
from carbody_monitor.wire.cdr_read import read_block, read_diagnostics, read_float64_array
from carbody_monitor.wire.diagnostics import Status
from carbody_monitor.wire.messages import block_cdr, diagnostics_cdr
from carbody_monitor.wire.types import deserialize, serialize, typestore


def _rosbags(data: bytes) -> tuple[float, list]:
    msg = deserialize(data, DIAG)
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, [
        (int(s.level), s.name, s.message, s.hardware_id, {kv.key: kv.value for kv in s.values}) for s in msg.status]


def _random_array(rng: np.random.Generator) -> bytes:
    def text() -> str:  # every length mod 4 (the alignment of what follows), some beyond ASCII
        return "".join(rng.choice(list("abcé/_ 0°")) for _ in range(int(rng.integers(0, 9))))
    statuses = [Status(text(), str(rng.choice(["OK", "WARN", "ERROR", "STALE"])), text(), text(),
                       {text() + str(j): text() for j in range(int(rng.integers(0, 4)))})
                for _ in range(int(rng.integers(0, 4)))]
    return diagnostics_cdr(float(rng.uniform(0, 2e9)), statuses, frame_id=text())


def test_reads_what_rosbags_reads() -> None:
    rng = np.random.default_rng(11)
    for _ in range(300):
        data = _random_array(rng)
        got = read_diagnostics(data)
        assert got is not None
        want = _rosbags(data)
        assert got[0] == pytest.approx(want[0], abs=1e-9)
        assert got[1] == want[1]


def test_declines_other_encodings_and_damaged_bytes() -> None:
    data = diagnostics_cdr(1.5, [Status("a", "OK", "m", "h", {"k": "v"})])
    assert read_diagnostics(b"\x01\x01" + data[2:]) is None  # big-endian header
    assert read_diagnostics(data + b"\x00" * 8) is None  # more than padding after the message
    for cut in range(len(data) - 3):
        assert read_diagnostics(data[:cut]) is None  # truncated anywhere


def test_blocks_read_as_rosbags_reads_them() -> None:
    rng = np.random.default_rng(12)
    for n in (0, 1, 3, 256, 2048):
        data = block_cdr(rng.standard_normal(n).astype(np.float32))
        got = read_block(data)
        msg = deserialize(data, BLOCK)
        assert got is not None
        assert np.array_equal(got[0], np.asarray(msg.data, dtype=np.float64))
        assert got[1] == int(msg.layout.dim[0].size) == n
    data = block_cdr(np.ones(8, np.float32))
    assert read_block(data[:-4]) is None and read_block(data + bytes(4)) is None
    assert read_block(b"\x01\x01" + data[2:]) is None


def test_float64_arrays_read_as_rosbags_reads_them() -> None:
    """Labels of every length mod 4 and 8 before values aligned to 8, empty arrays and layouts included."""
    types, rng = typestore().types, np.random.default_rng(13)
    for _ in range(200):
        dims = [types["std_msgs/msg/MultiArrayDimension"](label="l" * int(rng.integers(0, 9)),
                                                          size=int(rng.integers(0, 9)), stride=1)
                for _ in range(int(rng.integers(0, 3)))]
        layout = types["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=int(rng.integers(0, 3)))
        x = rng.standard_normal(int(rng.integers(0, 6)))
        data = serialize(types[FLOAT64_ARRAY](layout=layout, data=x), FLOAT64_ARRAY)
        got = read_float64_array(data)
        assert got is not None
        assert np.array_equal(got[0], np.asarray(deserialize(data, FLOAT64_ARRAY).data))
        assert got[1] == (dims[0].size if dims else None)
    data = serialize(types[FLOAT64_ARRAY](layout=types["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0),
                                          data=np.array([1.5, 20.0, 0.25])), FLOAT64_ARRAY)
    for cut in range(len(data) - 3):
        assert read_float64_array(data[:cut]) is None  # truncated anywhere
    assert read_float64_array(data + bytes(8)) is None and read_float64_array(b"\x01\x01" + data[2:]) is None
