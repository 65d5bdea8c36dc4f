"""player_node over real rclpy: timing, rosbag2's own bags, skipped types, prefix, and offline = online analysis."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile
from rosutil import Probe, start, stop
from std_msgs.msg import Float64, String
from testpaths import ROSBAG2_BAGS

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.offline.analyze import analyze_bag
from carbody_monitor.offline.dataset import write_dataset
from carbody_monitor.wire.report_status import task_of


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory):
    return write_dataset("validation-initial", tmp_path_factory.mktemp("p") / "vi", duration_s=20.0, seed=8)


def test_rosbag2_split_bag_replays_and_unknown_types_are_skipped():
    with Probe() as probe:
        got: list[str] = []
        probe.node.create_subscription(String, "/chatter", lambda m: got.append(m.data), QoSProfile(depth=5000))
        # at the recorded rate (500 messages/s for 6.4 s): the publisher offers the recorded reliable KEEP_LAST, depth
        # 10 as rosbag2's player does, and at rate 5 (2,500 messages/s) such a writer overwrote samples not yet
        # acknowledged while both CI lanes loaded the 2 cores (150 and 281 of 3,177 lost, in two runs)
        proc = start("player_node", f"bag:={ROSBAG2_BAGS / 'multiple_files'}")
        try:
            probe.spin_until(lambda: len(got) >= 3177, 60.0)
        finally:
            stop(proc)
    assert len(got) == 3177
    proc = start("player_node", f"bag:={ROSBAG2_BAGS / 'cdr_test'}")
    proc.wait(timeout=30)  # nothing it can play: it ends by itself
    code, _, err = stop(proc)
    assert code == 0
    assert "skipping topics whose types are not installed" in err and "test_msgs/msg/BasicTypes" in err


def test_offline_analysis_equals_analysis_node_fed_by_player(short_bag):
    offline = analyze_bag(str(short_bag)).to_json()
    with Probe() as probe:
        last: dict[str, dict[str, str]] = {}

        def on(msg):
            for s in msg.status:
                last[task_of(s.name)] = {kv.key: kv.value for kv in s.values} | {"_message": s.message}

        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on, 10)
        node = start("analysis_node", "use_sim_time:=true")
        # the node is up once its subscriptions are in the graph (then the player's first messages reach it)
        assert probe.spin_until(lambda: probe.node.count_subscribers("/accel/floor") >= 1, 60.0)
        player = start("player_node", f"bag:={short_bag}", "clock:=true", "rate:=2.0")
        try:
            assert player.wait(timeout=90) == 0
            # the node's last report after the bag's end (a loaded machine may take a few seconds)
            probe.spin_for(3.0)
            probe.spin_until(lambda: "unbalance_gm" in last.get("equipment/ventilator_980", {}), 15.0)
        finally:
            stop(player)
            stop(node)
    online = last["equipment/ventilator_980"]
    off = offline["equipment"]["ventilator_980"]
    assert float(online["unbalance_gm"]) == pytest.approx(off["unbalance_gm"], rel=1e-3)
    assert float(online["frequency_hz"]) == pytest.approx(off["frequency_hz"], abs=1e-3)
    assert online["status"] == off["confirmed_status"]  # the confirmed state, the same on both paths
    assert online["evidence_status"] == off["evidence_status"] and online["confirmed"] == str(off["confirmed"]).lower()
    on_peaks = [float(last["accel/equipment"][f"peak{i}_hz"]) for i in range(3)]
    off_peaks = [p["frequency_hz"] for p in offline["channels"]["/accel/equipment"]["peaks"][:3]]
    np.testing.assert_allclose(on_peaks, off_peaks, atol=1e-3)


def test_loop_replays_again(tmp_path):
    bag = write_dataset("parked", tmp_path / "p", duration_s=2.0, seed=1)
    n_bag = sum(1 for m in open_bag(bag).messages() if m.topic == "/vehicle/speed")
    with Probe() as probe:
        got: list[float] = []
        probe.node.create_subscription(Float64, "/vehicle/speed", lambda m: got.append(m.data), QoSProfile(depth=100))
        proc = start("player_node", f"bag:={bag}", "loop:=true", "rate:=4.0", "topics:=[/vehicle/speed]")
        try:
            probe.spin_until(lambda: len(got) > 2 * n_bag, 30.0)
        finally:
            code, _, err = stop(proc)
    assert len(got) > 2 * n_bag, f"{len(got)} received, the bag holds {n_bag}"
    assert code == 0, err
