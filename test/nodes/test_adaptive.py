"""Batched subscriptions (nodes/adaptive.py): taken by a timer, not by the executor; shared in one process."""

from __future__ import annotations

import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64

from carbody_monitor.nodes.adaptive import subscribe


def test_two_nodes_of_one_process_share_one_batched_subscription_and_each_gets_every_message_once():
    """The onboard set's two nodes in one process: one DDS subscription per topic, every message handed to both
    callbacks once, in order, with its publication sequence number; the executor never takes it itself."""
    ctx = Context()
    rclpy.init(context=ctx)
    a, b, src = (Node(n, context=ctx) for n in ("monitor_like", "recorder_like", "source"))
    try:
        got: dict[str, list[tuple[float, int]]] = {"a": [], "b": []}
        from carbody_monitor.wire.messages import decode_float64

        def keep(name):
            return lambda data, info: got[name].append((decode_float64(data), info["publication_sequence_number"]))

        qos = QoSProfile(depth=100)
        sa = subscribe(a, Float64, "speed_like", keep("a"), raw=True, initial=qos, batched=True)
        sb = subscribe(b, Float64, "speed_like", keep("b"), raw=True, initial=qos, batched=True)
        other = subscribe(b, Float64, "speed_like", keep("b"), raw=False, initial=qos, batched=True)
        assert sa is sb and other is not sa  # joined; a typed subscription is another one
        b.destroy_subscription(other.sub)
        pub = src.create_publisher(Float64, "speed_like", qos)
        ex = SingleThreadedExecutor(context=ctx)
        for n in (a, b, src):
            ex.add_node(n)
        end = time.monotonic() + 20
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 1  # one DDS subscription for the two nodes
        for v in range(50):
            pub.publish(Float64(data=float(v)))
        for _ in range(20):
            ex.spin_once(timeout_sec=0.05)
        assert got == {"a": [], "b": []}  # the executor left the queue alone
        end = time.monotonic() + 20
        while len(got["a"]) < 50 and time.monotonic() < end:
            sa.take()
            time.sleep(0.05)
        assert [v for v, _ in got["a"]] == [float(v) for v in range(50)]
        assert got["b"] == got["a"] and [s for _, s in got["a"]] == list(range(1, 51))
        assert sa.received == 50 and sa.take() == 0
    finally:
        for n in (a, b, src):
            n.destroy_node()
        rclpy.shutdown(context=ctx)
