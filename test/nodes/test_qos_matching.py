"""Every subscription of the nodes comes to accept the publishers users have (rclpy's QoS compatibility check).

Publishers users have: sensor drivers (best effort, volatile: rclpy's sensor-data profile), reliable
publishers (ROS defaults, `ros2 topic pub`), and latched ones (reliable, transient local). A subscription made
before its publisher starts from the wire contract's profile and is remade with what its publisher offers
(nodes/adaptive.py), so whichever kind publishes, the node matches it.
"""

from __future__ import annotations

import pytest
from rclpy.qos import (
    DurabilityPolicy,
    LivelinessPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
    qos_profile_sensor_data,
)
from rosutil import Probe, start, stop
from std_msgs.msg import Float64

AUTO = LivelinessPolicy.AUTOMATIC  # what system_default is on every DDS (rclpy's check cannot know that)
SENSOR = QoSProfile(depth=5, reliability=qos_profile_sensor_data.reliability, liveliness=AUTO)
RELIABLE = QoSProfile(depth=10, liveliness=AUTO)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, liveliness=AUTO
)

# topic (relative to the node's namespace) -> the publisher profiles it must accept
MUST_ACCEPT = {
    "accel/floor": (SENSOR, RELIABLE),
    "accel/center": (SENSOR, RELIABLE),
    "accel/equipment": (SENSOR, RELIABLE),
    "vehicle/speed": (SENSOR, RELIABLE),
    "accel/stream_info": (LATCHED,),
}


def _as_requested(q: QoSProfile) -> QoSProfile:
    """The discovered profile as the node requested it: DDS reports an unset deadline/lease as infinite."""
    out = QoSProfile(depth=max(q.depth, 1), reliability=q.reliability, durability=q.durability, liveliness=q.liveliness)
    for name in ("deadline", "liveliness_lease_duration"):
        if getattr(q, name).nanoseconds < 2**62:  # a finite value the node really asked for is kept
            setattr(out, name, getattr(q, name))
    return out


def subscription_profiles(probe: Probe, topic: str, node: str) -> list[QoSProfile]:
    infos = probe.node.get_subscriptions_info_by_topic(topic)
    return [_as_requested(i.qos_profile) for i in infos if i.node_name == node]


@pytest.mark.parametrize("kind", ["sensor", "reliable"])
@pytest.mark.parametrize("fmt", ["block", "imu"])
def test_the_analysis_node_comes_to_accept_best_effort_and_reliable_sensors_and_speed(fmt, kind):
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float32MultiArray

    offered = SENSOR if kind == "sensor" else RELIABLE
    proc = start("analysis_node", f"format:={fmt}", args=())
    try:
        with Probe() as probe:
            assert probe.spin_until(lambda: bool(subscription_profiles(probe, "/vehicle/speed", "analysis_node")), 20)
            accel_type = Imu if fmt == "imu" else Float32MultiArray
            pubs = {t: probe.node.create_publisher(Float64 if t == "vehicle/speed" else accel_type, t, offered)
                    for t in MUST_ACCEPT if t != "accel/stream_info"}

            def compatible(topic: str, pub: QoSProfile) -> bool:
                subs = subscription_profiles(probe, f"/{topic}", "analysis_node")
                return any(qos_check_compatible(pub, sub)[0] == QoSCompatibility.OK for sub in subs)

            for topic in pubs:  # the node remakes its subscription within a second or two of seeing the publisher
                assert probe.spin_until(lambda t=topic: compatible(t, offered), 30), (topic, kind)
            assert compatible("accel/stream_info", LATCHED)
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_the_recorder_matches_a_best_effort_speed_publisher(tmp_path):
    with Probe() as probe:
        probe.node.create_publisher(Float64, "/vehicle/speed", SENSOR)
        rec = start("recorder_node", f"output:={tmp_path / 'rec'}")
        try:
            assert probe.spin_until(lambda: bool(subscription_profiles(probe, "/vehicle/speed", "recorder_node")), 20)
            (sub,) = subscription_profiles(probe, "/vehicle/speed", "recorder_node")
            assert qos_check_compatible(SENSOR, sub)[0] == QoSCompatibility.OK
        finally:
            code, _, err = stop(rec)
    assert code == 0, err
