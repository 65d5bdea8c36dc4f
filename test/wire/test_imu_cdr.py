"""The batched raw Imu decoder equals the general deserialiser, for any frame_id and mixed batches."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from carbody_monitor.wire.imu_cdr import decode_batch, layout
from carbody_monitor.wire.messages import decode_imu, imu_cdr


@pytest.mark.parametrize("frame_id", ["", "a", "car05/floor", "x" * 7, "x" * 8, "accelerometer_equipment_12"])
def test_the_batch_equals_the_general_decoder(frame_id):
    rng = np.random.default_rng(len(frame_id))
    t = 1.7e9 + np.cumsum(rng.uniform(0, 1e-3, 50))
    z = 9.80665 + rng.standard_normal(50)
    msgs = [imu_cdr(float(ti), float(zi), frame_id) for ti, zi in zip(t, z, strict=True)]
    stamps, got, bad = decode_batch(msgs)
    assert bad == 0
    ref = np.array([decode_imu(m) for m in msgs])
    np.testing.assert_array_equal(stamps, ref[:, 0])
    np.testing.assert_array_equal(got, ref[:, 1])


def test_a_batch_mixing_layouts_and_a_big_endian_message_is_decoded_in_order():
    msgs = [imu_cdr(1.0 + i, float(i), "floor") for i in range(5)]
    msgs.insert(2, imu_cdr(10.0, -3.0, "a_much_longer_frame_id"))
    store = get_typestore(Stores.ROS2_JAZZY)
    be = store.deserialize_cdr(msgs[0], "sensor_msgs/msg/Imu")
    be.linear_acceleration.z = 42.0
    msgs.append(bytes(store.serialize_cdr(be, "sensor_msgs/msg/Imu", little_endian=False)))  # XCDR1 big endian
    msgs.insert(4, b"\x00\x01\x00\x00garbage")  # truncated: left out and counted
    stamps, z, bad = decode_batch(msgs)
    assert bad == 1
    assert z.tolist() == [0.0, 1.0, -3.0, 2.0, 3.0, 4.0, 42.0]
    assert stamps[2] == 10.0


def test_layout_offsets():
    # frame_id "" has L = 1 (the NUL): body 13 -> aligned 16, z at 4 + 16 + 216
    assert layout(1) == 236 and layout(4) == 236 and layout(5) == 244
