"""player_node: replays any rosbag2 MCAP bag at its recorded timing × ``rate``.

Raw CDR bytes are published as recorded. Topics can be included/excluded and prefixed (replay
as another car); ``/clock`` can be published with the bag time.

One message is restated: ``accel/stream_info`` gives the time of the block with a given *publication*
sequence number, and a replay numbers its blocks from 1 again. When the bag's first block of a channel
was not the stream's first (an event bag cut from a long recording), the description is rewritten for
the player's own numbering — the same start time of the same sample — so the replay keeps the
recording's data times (the monitor's alarms at the same data times live, replayed and offline).

Types that are not installed here are skipped with one warning listing them. Playback runs in its own
thread, which waits on the steady clock until each message's due time; the executor thread only serves ROS.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import threading
import time
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg

from carbody_monitor import contract
from carbody_monitor.bag.reader import Bag, open_bag
from carbody_monitor.contract import StreamKey
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.nodes.binding import ParameterBinding, run_node
from carbody_monitor.nodes.params import PlayerParams, load_player_params
from carbody_monitor.nodes.ros_io import message_class, rclpy_qos, stamp
from carbody_monitor.wire.diagnostics import parse_stream_info
from carbody_monitor.wire.messages import decode_diagnostics, diagnostics_cdr
from carbody_monitor.wire.qos import Qos


def publisher_qos(bag: Bag, topic: str) -> QoSProfile:
    """The first offered QoS of the recorded topic (reliable, depth 1000 when unknown; depth >= 10)."""
    offered = bag.topics[topic].qos
    q = offered[0] if offered else Qos(depth=1000)
    return rclpy_qos(dataclasses.replace(q, depth=max(q.depth if q.depth > 0 else 1000, 10)))


def first_block_sequences(bag: Bag, topics: list[str]) -> dict[str, int]:
    """channel → recorded publication sequence number of its first block message in the bag."""
    wanted = {t: ch for t in topics if (ch := contract.channel_of(t)) and bag.topics[t].msgtype == contract.BLOCK}
    out: dict[str, int] = {}
    for m in bag.messages(wanted):
        out.setdefault(wanted[m.topic], m.sequence)
        if len(out) == len(wanted):
            break
    return out


def restate_stream_info(data: bytes, first_blocks: dict[str, int]) -> bytes:
    """A stream_info whose block times hold for a publisher that numbers the replayed blocks from 1."""
    try:
        stamp, statuses = decode_diagnostics(data)
        info = parse_stream_info(statuses)
    except Exception:  # not ours to judge: the monitor reports an unusable description
        return data
    changed = []
    for st in statuses:
        ch = contract.channel_of(st.name)
        si = info.get(ch) if ch else None
        seq0 = first_blocks.get(ch or "")
        if si is None or not seq0 or seq0 == si.first_sequence:
            changed.append(st)
            continue
        start_ns = round(si.block_start_s(seq0) * 1e9)
        values = {**st.values, StreamKey.START_TIME_NS: str(start_ns), StreamKey.FIRST_SEQUENCE: "1"}
        changed.append(dataclasses.replace(st, values=values))
    return diagnostics_cdr(stamp, changed) if changed != statuses else data


class PlayerNode(Node):
    def __init__(self) -> None:
        super().__init__("player_node")
        self.p: PlayerParams = ParameterBinding(self, PlayerParams, load_player_params()).value
        if not self.p.bag:
            raise CarbodyMonitorError("player_node: parameter bag is empty (give -p bag:=PATH)")
        self.bag = open_bag(self.p.bag)
        for w in self.bag.warnings:
            self.get_logger().warning(w)
        self.bag.scan()
        for w in self.bag.warnings:
            self.get_logger().warning(w)
        include = set(self.p.topics)
        self.pubs: dict[str, Any] = {}
        skipped = []
        for name, t in sorted(self.bag.topics.items()):
            if (include and name not in include) or name in self.p.exclude:
                continue
            cls = message_class(t.msgtype)
            if cls is None:
                skipped.append(f"{name} [{t.msgtype}]")
                continue
            out = (self.p.prefix.rstrip("/") + "/" + name.lstrip("/")) if self.p.prefix else name
            self.pubs[name] = self.create_publisher(cls, out, publisher_qos(self.bag, name))
        if skipped:
            self.get_logger().warning(f"skipping topics whose types are not installed: {', '.join(skipped)}")
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10) if self.p.clock else None
        self.first_blocks = first_block_sequences(self.bag, list(self.pubs))
        self.errors: list[float] = []
        self.published = 0
        self.done = threading.Event()
        self.stopping = threading.Event()  # set by stop(): the playing thread ends before the node is destroyed
        self.thread = threading.Thread(target=self._play, daemon=True)
        self.thread.start()

    def _matched(self) -> bool:
        """Someone listens, and every subscriber the graph shows on a played topic is matched to its publisher."""
        pubs = list(self.pubs.values())
        listening = any(pub.get_subscription_count() > 0 for pub in pubs)
        return listening and all(pub.get_subscription_count() >= self.count_subscribers(pub.topic_name) for pub in pubs)

    def stop(self) -> None:
        """End the playing thread and wait for it (the closer, before the node's publishers are destroyed: a
        publish racing a SIGINT's context shutdown raised in the thread and could hold the process)."""
        self.stopping.set()
        self.thread.join(timeout=5.0)

    def _running(self) -> bool:
        return not self.stopping.is_set() and rclpy.ok(context=self.context)

    def _play(self) -> None:
        try:
            self._play_bag()
        except rclpy_implementation.RCLError:
            if self._running():  # a publish refused while the node runs is a real error
                raise
            # the context was shut down (a signal) between the check and the publish: the node is stopping

    def _play_bag(self) -> None:
        deadline = time.monotonic() + self.p.start_delay_s  # at most: matching is the condition, not the clock
        while time.monotonic() < deadline and not self._matched():
            if self.stopping.wait(0.05):
                return
        while self._running():
            t0_bag: int | None = None
            start = time.monotonic()
            for m in self.bag.messages(self.pubs.keys()):
                if not self._running():
                    return
                if t0_bag is None:
                    t0_bag = m.log_time_ns
                due = start + (m.log_time_ns - t0_bag) * 1e-9 / self.p.rate
                delay = due - time.monotonic()
                if delay > 0.002 and self.stopping.wait(delay - 0.001):
                    return
                while time.monotonic() < due:  # the last millisecond: spin for precision
                    pass
                self.errors.append(time.monotonic() - due)
                if self.clock_pub is not None:
                    self.clock_pub.publish(ClockMsg(clock=stamp(m.log_time_ns * 1e-9)))
                data = m.data
                if contract.channel_of(m.topic) is None and m.topic.endswith(contract.STREAM_INFO_TOPIC):
                    data = restate_stream_info(m.data, self.first_blocks)
                self.pubs[m.topic].publish(data)
                self.published += 1
            if not self.p.loop:
                break
        if not self._running():
            return
        if self.errors:
            med = statistics.median(self.errors) * 1e3
            self.get_logger().info(f"played {self.published} messages; median publish-time error {med:.3f} ms")
        for pub in self.pubs.values():  # reliable subscribers get everything before the node goes
            pub.wait_for_all_acked(Duration(seconds=10))
        self.done.set()
        self.context.try_shutdown()  # played to the end: the node's work is done


def stop_playing(node: Node) -> None:
    """The closer: the playing thread ends before the node is destroyed."""
    if isinstance(node, PlayerNode):
        node.stop()


def main(argv: list[str] | None = None) -> int:
    return run_node("player_node", __doc__, PlayerNode, argv, closer=stop_playing)


if __name__ == "__main__":
    sys.exit(main())
