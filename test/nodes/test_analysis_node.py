"""analysis_node over real rclpy: diagnostics from clean data, and garbage never stops it."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosutil import Probe, change_state, lifecycle_state, start, stop
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray, Float64, MultiArrayDimension

from carbody_monitor.sim.car import CarSimulation
from carbody_monitor.wire.report_status import task_of

SMALL = (
    "resolution_hz:=1.0",
    "n_averages:=4",
    "baseline_s:=5.0",
    "stale_timeout_s:=2.0",
    "speed_timeout_s:=2.0",
    "problem_hold_s:=30.0",
)


class Diag:
    def __init__(self, probe: Probe) -> None:
        self.last: dict[str, tuple[int, str, dict[str, str]]] = {}
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._cb, 10)

    def _cb(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.last[task_of(s.name)] = (
                s.level[0] if isinstance(s.level, bytes) else s.level,
                s.message,
                {kv.key: kv.value for kv in s.values},
            )

    def level(self, name: str) -> int | None:
        return self.last[name][0] if name in self.last else None


def block_msg(x, declared=None):
    m = Float32MultiArray()
    m.layout.dim = [MultiArrayDimension(label="samples", size=declared or len(x), stride=declared or len(x))]
    m.data = np.asarray(x, dtype=np.float32)
    return m


@pytest.fixture(scope="module")
def sim_blocks(cfg):
    sim = CarSimulation(cfg, 2048.0, seed=2, speed_kmh=300.0, track_points=1 << 18)
    return [sim.step(1024) for _ in range(60)]


def test_block_garbage_is_reported_per_channel_and_the_node_keeps_running(sim_blocks):
    proc = start("analysis_node", *SMALL)
    try:
        with Probe() as probe:
            diag = Diag(probe)
            pubs = {
                c: probe.node.create_publisher(Float32MultiArray, f"accel/{c}", QoSProfile(depth=100))
                for c in ("floor", "center", "equipment")
            }
            speed = probe.node.create_publisher(Float64, "vehicle/speed", 10)
            assert probe.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()), 20.0)

            def send(k, skip=(), mutate=None):
                for c, p in pubs.items():
                    if c in skip:
                        continue
                    x = sim_blocks[k][c]
                    p.publish(mutate(c, x) if mutate else block_msg(x))
                speed.publish(Float64(data=300 / 3.6))
                probe.spin_for(0.12)

            for k in range(24):
                send(k)
            assert probe.spin_until(lambda: diag.level("accel/equipment") == 0 and diag.level("accel/floor") == 0, 10)
            eq = diag.last["equipment/ventilator_980"]
            assert "37.5" in eq[1] and "unbalance_gm" in eq[2]
            # the topic's rate, as diagnostic_updater's FrequencyStatus reports it (no stream_info: no target yet)
            def counted():  # the report after the last of the 24 blocks (an earlier one may count fewer)
                return int(diag.last.get("accel/floor frequency", (0, "", {}))[2].get("Events since startup", 0)) >= 20

            assert probe.spin_until(counted, 10)
            level, message, values = diag.last["accel/floor frequency"]
            assert level == 0 and "Actual frequency (Hz)" in values
            assert message == "Target frequency not known yet (no stream description)"

            def garbage(c, x):
                if c == "floor":
                    y = x.copy()
                    y[3] = np.nan
                    return block_msg(y)
                if c == "center":
                    return block_msg(x, declared=999)  # layout claims 999 samples
                return block_msg(x)

            send(24, mutate=garbage)
            for k in range(25, 30):
                send(k)
            assert probe.spin_until(lambda: diag.level("accel/floor") == 2, 10)
            assert diag.last["accel/floor"][2]["count_nonfinite"] == "1"
            assert diag.level("accel/center") == 1 and diag.last["accel/center"][2]["count_malformed"] == "1"
            assert diag.level("accel/equipment") == 0
            # the centre sensor stalls, the speed topic goes quiet
            for k in range(30, 50):
                for c in ("floor", "equipment"):
                    pubs[c].publish(block_msg(sim_blocks[k][c]))
                probe.spin_for(0.12)
            assert probe.spin_until(lambda: diag.level("accel/center") == 3, 10)
            assert diag.level("vehicle/speed") == 3
            assert proc.poll() is None
    finally:
        code, _, err = stop(proc)
    assert code == 0, err
    assert "Traceback" not in err


def test_imu_gaps_reordering_and_rate_mismatch(sim_blocks):
    proc = start("analysis_node", *SMALL, "format:=imu", "channels:=[equipment]", "rate_fit_s:=1.0")
    try:
        with Probe() as probe:
            diag = Diag(probe)
            pub = probe.node.create_publisher(
                Imu, "accel/equipment", QoSProfile(depth=5000, reliability=qos_profile_sensor_data.reliability)
            )
            assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
            z = np.concatenate([b["equipment"] for b in sim_blocks[:4]]) + 9.81
            t0 = 1000.0

            def send(ts, zs):
                for i, (ti, zi) in enumerate(zip(ts, zs, strict=True)):
                    m = Imu()
                    m.header.stamp.sec = int(ti)
                    m.header.stamp.nanosec = round((ti - int(ti)) * 1e9)
                    m.header.frame_id = "equipment_accel"
                    m.orientation_covariance[0] = -1.0
                    m.linear_acceleration.z = float(zi)
                    pub.publish(m)
                    if i % 200 == 0:
                        probe.spin_for(0.01)

            t = t0 + np.arange(z.size) / 2048.0
            keep = np.ones(z.size, bool)
            keep[1000:1200] = False  # 200 samples lost: 98 ms, more than max_fill_s (a gap, not a dropout)
            t_bad = t.copy()
            t_bad[2000] = t_bad[1990]  # a stamp going back
            send(t_bad[keep], z[keep])
            assert probe.spin_until(
                lambda: (
                    "accel/equipment" in diag.last
                    and diag.last["accel/equipment"][2].get("count_gap", "0") != "0"
                    and diag.last["accel/equipment"][2].get("count_out_of_order", "0") != "0"
                ),
                15,
            )
            vals = diag.last["accel/equipment"][2]
            assert vals["count_out_of_order"] == "1"
            assert diag.level("accel/equipment") == 1
            # stamps at 2000 Hz where 2048 Hz is configured
            t2 = t[-1] + 1 + np.arange(4000) / 2000.0
            send(t2, np.resize(z, 4000))
            assert probe.spin_until(lambda: diag.last["accel/equipment"][2].get("count_rate_mismatch", "0") != "0", 15)
            # garbage bytes on the Imu topic (the raw path's slow decoder): counted as malformed, node alive
            for _ in range(3):
                pub.publish(b"\x00\x01\x00\x00not an imu")
            assert probe.spin_until(lambda: diag.last["accel/equipment"][2].get("count_malformed", "0") == "3", 15)
            assert proc.poll() is None
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_a_4096_hz_simulator_is_analysed_at_its_rate_from_the_first_psd():
    """The node's sample_rate_hz says 2048 Hz; the stream says 4096 Hz: the first PSD is on the 4096 Hz grid."""
    node = start("analysis_node", *SMALL, "sample_rate_hz:=2048.0")
    sim = None
    try:
        with Probe() as probe:
            diag = Diag(probe)
            psds: list[int] = []
            probe.node.create_subscription(Float32MultiArray, "psd/floor", lambda m: psds.append(len(m.data)), 10)
            assert probe.spin_until(lambda: "accel/floor" in diag.last, 20.0)
            sim = start("sim_node", "track_points:=262144", "sample_rate_hz:=4096.0", "block_size:=512")

            def analysed(segments: int) -> bool:
                v = diag.last.get("accel/equipment", (0, "", {}))[2]
                return int(v.get("segments", "0") or 0) >= segments

            assert probe.spin_until(lambda: analysed(1), 30.0)
            assert float(diag.last["accel/equipment"][2]["sample_rate_hz"]) == 4096.0  # the first analysis
            assert probe.spin_until(lambda: analysed(4), 30.0)  # the first full average
            assert psds and psds[0] == 4096 // 2 + 1
            v = diag.last["accel/equipment"][2]
            peaks = {
                (v[f"peak{i}_source"], v[f"peak{i}_harmonic"]): float(v[f"peak{i}_hz"])
                for i in range(12)
                if f"peak{i}_hz" in v
            }
            # 1 Hz at 4096 Hz: 4096-sample segments; on a wrong 2048 Hz grid the 37.5 Hz line would read 18.75 Hz
            assert abs(peaks["ventilator_980", "1"] - 37.5) <= 2.0, peaks
            assert abs(peaks["ventilator_980", "2"] - 75.0) <= 2.0, peaks
            assert v["count_rate_mismatch"] == "0"
    finally:
        if sim is not None:
            stop(sim)
        code, _, err = stop(node)
    assert code == 0, err


def test_a_driver_topic_its_axis_its_stamps_rate_and_an_odometry_speed():
    """A driver's per-sample Imu on its own topic, no stream_info, at 497 Hz; the speed from nav_msgs/Odometry."""
    from nav_msgs.msg import Odometry

    proc = start("analysis_node", *SMALL, "format:=imu", 'topics:=["floor=/imu_floor/data:y"]', "rate_fit_s:=2.0",
                 "speed_topic:=/odom")
    try:
        with Probe() as probe:
            diag = Diag(probe)
            qos = QoSProfile(depth=5000, reliability=qos_profile_sensor_data.reliability)
            pub = probe.node.create_publisher(Imu, "/imu_floor/data", qos)
            odom = probe.node.create_publisher(Odometry, "/odom", 10)
            assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
            fs, n = 497.0, 497 * 12
            rng = np.random.default_rng(6)
            t = 2000.0 + np.arange(n) / fs
            y = 0.08 * np.sin(2 * np.pi * 24.0 * np.arange(n) / fs) + 0.01 * rng.standard_normal(n)
            for i in range(n):
                m = Imu()
                m.header.stamp.sec, m.header.stamp.nanosec = int(t[i]), round((t[i] - int(t[i])) * 1e9)
                m.linear_acceleration.y, m.linear_acceleration.z = float(y[i]), 9.81
                pub.publish(m)
                if i % 100 == 0:
                    o = Odometry()
                    o.header.stamp = m.header.stamp
                    o.twist.twist.linear.x = 25.0
                    odom.publish(o)
                    probe.spin_for(0.01)

            def analysed():
                v = diag.last.get("accel/floor", (0, "", {}))[2]
                return v.get("sample_rate_hz") and int(v.get("segments", "0")) >= 1

            assert probe.spin_until(analysed, 30.0), diag.last
            v = diag.last["accel/floor"][2]
            assert abs(float(v["sample_rate_hz"]) - 497.0) < 0.5  # from the stamps, not the 2048 Hz parameter
            peaks = [float(v[f"peak{i}_hz"]) for i in range(12) if f"peak{i}_hz" in v]
            assert any(abs(f - 24.0) < 1.0 for f in peaks), peaks  # the y axis
            def speed_ok():
                o = Odometry()
                o.header.stamp.sec = int(t[-1])
                o.twist.twist.linear.x = 25.0
                odom.publish(o)  # a live odometry keeps publishing (the speed goes stale after speed_timeout_s)
                return diag.level("vehicle/speed") == 0

            assert probe.spin_until(speed_ok, 10.0)
            assert float(diag.last["vehicle/speed"][2]["speed_mps"]) == 25.0
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_the_lifecycle_monitor_reports_only_while_active():
    """autostart:=false: no /diagnostics from the monitor until configure and activate; none after deactivate."""
    from lifecycle_msgs.msg import Transition

    node = start("analysis_node", "autostart:=false", "report_period_s:=0.2", *SMALL)
    try:
        with Probe("lifecycle_monitor_probe") as probe:
            diag = Diag(probe)
            assert lifecycle_state(probe, "analysis_node") == "unconfigured"
            probe.spin_for(1.5)
            assert not diag.last  # not active: no report
            assert change_state(probe, "analysis_node", Transition.TRANSITION_CONFIGURE)
            assert change_state(probe, "analysis_node", Transition.TRANSITION_ACTIVATE)
            assert probe.spin_until(lambda: bool(diag.last), 20.0)
            assert lifecycle_state(probe, "analysis_node") == "active"
            assert change_state(probe, "analysis_node", Transition.TRANSITION_DEACTIVATE)
            probe.spin_for(0.5)
            diag.last.clear()
            probe.spin_for(1.5)
            assert not diag.last and lifecycle_state(probe, "analysis_node") == "inactive"
    finally:
        code, _, err = stop(node)
    assert code == 0, err


@pytest.mark.parametrize("executor", ["batched", "events"])
def test_per_sample_imu_with_the_contract_speed_and_rotor_topics_is_analysed(executor):
    """The onboard case: per-sample Imu (taken in batches, the default, or served by rclpy's events executor, which
    passes no message info to any callback) with std_msgs/Float64 speed and a rotor reference on their contract
    topics: analysed, no crash."""
    from std_msgs.msg import Float64MultiArray

    proc = start("analysis_node", *SMALL, "format:=imu", "channels:=[floor]", "rate_fit_s:=2.0",
                 f"executor:={executor}")
    try:
        with Probe() as probe:
            diag = Diag(probe)
            qos = QoSProfile(depth=5000, reliability=qos_profile_sensor_data.reliability)
            pub = probe.node.create_publisher(Imu, "accel/floor", qos)
            speed = probe.node.create_publisher(Float64, "vehicle/speed", 10)
            rotor = probe.node.create_publisher(Float64MultiArray, "rotor/ventilator_980", 10)
            assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and speed.get_subscription_count() > 0
                                    and rotor.get_subscription_count() > 0, 20.0)
            fs, n = 512.0, 512 * 10
            t = 3000.0 + np.arange(n) / fs
            z = 9.81 + 0.05 * np.sin(2 * np.pi * 37.5 * np.arange(n) / fs)
            for i in range(n):
                m = Imu()
                m.header.stamp.sec, m.header.stamp.nanosec = int(t[i]), round((t[i] - int(t[i])) * 1e9)
                m.linear_acceleration.z = float(z[i])
                pub.publish(m)
                if i % 128 == 0:
                    speed.publish(Float64(data=83.3))
                    rotor.publish(Float64MultiArray(data=[float(t[i]), 37.5, 0.0]))
                    probe.spin_for(0.01)
            assert probe.spin_until(lambda: int(diag.last.get("accel/floor", (0, "", {}))[2].get("segments", "0"))
                                    >= 1, 30.0), diag.last
            assert proc.poll() is None  # still running
    finally:
        code, _, err = stop(proc)
    assert code == 0, err
