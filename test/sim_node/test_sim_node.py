"""sim_node over real rclpy (isolated DDS domain): timing, spectra, live changes, imu, /clock, shutdown."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from rosutil import Probe, start, stop
from scipy.signal import welch
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray

FAST = ("track_points:=262144",)


def wait_for_publisher(probe: Probe, topic: str, timeout: float = 20.0) -> None:
    assert probe.spin_until(lambda: probe.node.count_publishers(topic) > 0, timeout), f"no publisher on {topic}"


def set_param(probe: Probe, name: str, value) -> bool:
    client = AsyncParameterClient(probe.node, "sim_node")
    assert client.wait_for_services(timeout_sec=10.0)
    fut = client.set_parameters([Parameter(name, value=value)])
    probe.spin_until(fut.done, 10.0)
    return bool(fut.result().results[0].successful), fut.result().results[0].reason


@pytest.fixture
def probe():
    with Probe() as p:
        yield p


def test_contiguous_blocks_at_the_configured_rate_of_simulated_time(probe):
    """Block k of N samples is due at k·N/fs of simulated time: /clock (the stream's time) says when it was."""
    proc = start("sim_node", *FAST, "block_size:=512", "time_scale:=4.0")
    try:
        got: list[tuple[int, int]] = []
        clocks: list[float] = []
        probe.node.create_subscription(
            Float32MultiArray, "accel/floor",
            lambda m, info: got.append((info["publication_sequence_number"], len(m.data))), QoSProfile(depth=1000),
        )
        probe.node.create_subscription(
            Clock, "/clock", lambda m: clocks.append(m.clock.sec + m.clock.nanosec * 1e-9), QoSProfile(depth=1000)
        )
        wait_for_publisher(probe, "accel/floor")
        assert probe.spin_until(lambda: len(got) >= 60 and len(clocks) >= 60, 60.0)
        seqs = [g[0] for g in got]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "gap in publication sequence numbers"
        assert {g[1] for g in got} == {512}
        # one /clock per block, each one block of samples (512 / 2048 Hz = 0.25 s) after the previous
        steps = np.diff(clocks[-50:])
        np.testing.assert_allclose(steps, 512 / 2048, atol=1e-6)
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def amplitude_at(samples: np.ndarray, f0: float, fs: float = 2048.0) -> tuple[float, float]:
    f, p = welch(samples, fs=fs, nperseg=8192)
    k = int(np.argmax(np.where((f > f0 - 2) & (f < f0 + 2), p, 0)))
    amp = np.sqrt(2 * np.sum(p[k - 2 : k + 3]) * (f[1] - f[0]))
    return f[k], amp


def test_floor_peak_at_rotor_frequency_and_live_unbalance_doubling(probe):
    proc = start(
        "sim_node",
        *FAST,
        "scenario:=parked",
        "rotor_hz:=40.0",
        "unbalance_gm:=5.0",
        "noise_density:=0.00002",
        "block_size:=1024",
        "time_scale:=8.0",
    )
    try:
        data: list[np.ndarray] = []
        probe.node.create_subscription(
            Float32MultiArray, "accel/floor", lambda m: data.append(np.asarray(m.data)), QoSProfile(depth=200)
        )
        wait_for_publisher(probe, "accel/floor")
        probe.spin_until(lambda: len(data) >= 8 * 2, 20.0)  # transient: 8 s simulated
        data.clear()
        probe.spin_until(lambda: len(data) >= 2 * 24, 30.0)
        before = np.concatenate(data)
        f_peak, a1 = amplitude_at(before, 40.0)
        assert abs(f_peak - 40.0) <= 2048 / 8192
        ok, _ = set_param(probe, "unbalance_gm", 10.0)
        assert ok
        probe.spin_until(lambda: False, 0.5)
        data.clear()
        probe.spin_until(lambda: len(data) >= 2 * 24, 30.0)
        _, a2 = amplitude_at(np.concatenate(data[4:]), 40.0)
        assert a2 / a1 == pytest.approx(2.0, rel=0.05)
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_imu_stamps_step_by_one_sample_and_include_gravity(probe):
    proc = start("sim_node", *FAST, "format:=imu", "sample_rate_hz:=512.0", "block_size:=64", "frame_prefix:=car05/")
    try:
        msgs: list[Imu] = []
        deep = QoSProfile(depth=5000, reliability=qos_profile_sensor_data.reliability)
        probe.node.create_subscription(Imu, "accel/equipment", msgs.append, deep)
        wait_for_publisher(probe, "accel/equipment")
        probe.spin_until(lambda: len(msgs) >= 1500, 30.0)
        t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])
        steps = np.diff(t)
        # the sensor-data QoS is best effort: judge the steps between consecutive stamps received
        assert np.median(steps) == pytest.approx(1 / 512, abs=2e-9)
        assert np.allclose(steps[steps < 1.5 / 512], 1 / 512, atol=2e-9)
        z = np.array([m.linear_acceleration.z for m in msgs])
        assert z.mean() == pytest.approx(9.80665, abs=0.05)
        assert msgs[0].orientation_covariance[0] == -1.0
        assert msgs[0].header.frame_id == "car05/equipment_accel"
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_out_of_range_parameter_is_refused_and_publishing_goes_on(probe):
    proc = start("sim_node", *FAST, "time_scale:=4.0")
    try:
        got: list[int] = []
        probe.node.create_subscription(
            Float32MultiArray, "accel/center", lambda m: got.append(1), QoSProfile(depth=100)
        )
        wait_for_publisher(probe, "accel/center")
        ok, reason = set_param(probe, "speed_kmh", 900.0)
        assert not ok and "speed_kmh" in reason and "500" in reason  # the descriptor range refuses it
        ok, reason = set_param(probe, "sample_rate_hz", 1000.0)
        assert not ok  # structural: read-only
        n = len(got)
        assert probe.spin_until(lambda: len(got) > n + 10, 30.0)  # publishing goes on
        ok, _ = set_param(probe, "speed_kmh", 200.0)
        assert ok
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_sigint_shuts_down_cleanly(probe):
    proc = start("sim_node", *FAST)
    wait_for_publisher(probe, "accel/floor")  # running, not just started
    code, out, err = stop(proc)
    assert code == 0
    assert "Traceback" not in err and "Traceback" not in out
