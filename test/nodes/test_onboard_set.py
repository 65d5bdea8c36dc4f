"""onboard_set: the monitor and the event recorder in one process, as the onboard launch file starts them."""

from __future__ import annotations

import numpy as np
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosutil import Probe, start, stop
from sensor_msgs.msg import Imu
from testpaths import ROOT

from carbody_monitor.wire.messages import decode_diagnostics

CHANNELS = ("floor", "center", "equipment")


def test_one_process_serves_both_nodes_with_one_subscription_per_accelerometer_topic(tmp_path):
    """config/onboard.yaml as on a car: both nodes report on /diagnostics under their own names, each Imu topic
    has one subscription (taken once for both), and SIGINT closes the archive cleanly."""
    from diagnostic_msgs.msg import DiagnosticArray

    arch = tmp_path / "archive"
    proc = start("onboard_set", f"recorder_node:archive:={arch}", params_file=str(ROOT / "config" / "onboard.yaml"))
    try:
        with Probe("onboard_probe") as probe:
            names: dict[str, dict[str, str]] = {}

            def on_diag(data: bytes) -> None:
                for st in decode_diagnostics(data)[1]:
                    names[st.name] = st.values

            probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100, raw=True)
            qos = QoSProfile(depth=5000, reliability=qos_profile_sensor_data.reliability)
            pubs = {ch: probe.node.create_publisher(Imu, f"accel/{ch}", qos) for ch in CHANNELS}
            assert probe.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 30.0)
            t0, fs = 5000.0, 512.0
            for i in range(int(8 * fs)):  # 8 s of 512 Hz per-sample Imu, in real time
                t = t0 + i / fs
                for pub in pubs.values():
                    m = Imu()
                    m.header.stamp.sec, m.header.stamp.nanosec = int(t), round((t - int(t)) * 1e9)
                    m.linear_acceleration.z = 9.81 + 0.01 * float(np.sin(2 * np.pi * 30.0 * t))
                    pub.publish(m)
                if i % 32 == 0:
                    probe.spin_for(0.05)
            assert probe.spin_until(lambda: any(n.endswith("recorder_node: bag") for n in names)
                                    and any("analysis_node: accel/floor frequency" in n for n in names), 20.0), names
            # the recorder subscribed every topic it records (its log) and joined the monitor's subscriptions
            for ch in CHANNELS:
                assert probe.node.count_subscribers(f"/accel/{ch}") == 1
            rec = next(v for n, v in names.items() if n.endswith("recorder_node: bag"))
            floor = next(v for n, v in names.items() if "analysis_node: accel/floor frequency" in n)
            assert int(rec["messages"]) > 0 and int(floor["Events since startup"]) > 0
    finally:
        code, _, err = stop(proc, timeout=30.0)
    assert code == 0, err
    assert "recording /accel/floor [sensor_msgs/msg/Imu]" in err and "recorder_node: closed" in err, err
