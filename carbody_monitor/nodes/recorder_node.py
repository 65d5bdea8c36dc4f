"""recorder_node: records topics of any type as raw CDR into a rosbag2 v9 MCAP bag.

Types and offered QoS are discovered from the graph (a topic whose publishers all offer transient-local
durability, like ``accel/stream_info``, is subscribed transient-local, so a late recorder still gets the latched
message). The bag gets ``custom_data`` with the vehicle configuration and the sample rate the stream describes on
``accel/stream_info`` (the ``sample_rate_hz`` parameter only for streams that publish none). SIGINT/SIGTERM close
the bag (metadata.yaml written); after ``kill -9`` the chunks flushed every ``flush_period_s`` are recovered by
``carbody-monitor bag recover``.

A lifecycle node (:mod:`carbody_monitor.nodes.lifecycle`): configure opens the bag (or the event archive),
it records only while active (messages while inactive are counted, not written; the latest latched
``accel/stream_info`` is written at activation, so every bag has its stream's description), cleanup closes
the bag and a new configure opens a new one. ``autostart`` (default true) does configure and activate at
start; the launch files drive the transitions.

With ``mode: event`` (a car in service) nothing is recorded continuously: an
:class:`~carbody_monitor.onboard.events.EventArchive` in ``archive`` keeps ``pre_trigger_s`` before and
``post_trigger_s`` after each change of level of a watched ``/diagnostics`` status, a routine
snapshot per ``snapshot_period_s`` in the ``snapshot_speed_kmh`` band, all under ``quota_mb`` (oldest
snapshots deleted first, alarm bags last); an interrupted bag is rebuilt at the next start. Every bag
carries car, train, items and operating hours in its ``custom_data``.

``executor: batched`` (``config/onboard.yaml``: the drivers' 6,144 Imu messages a second) takes each topic's queue
every 0.2 s, not a callback per message; ``events``: rclpy's C++ events executor, which passes no message info (the
bag's sequence numbers 0, the QoS kept as first matched: best effort for a topic seen before its publishers).

A failure to write (a full disk, a vanished or unwritable output folder) stops the recording cleanly
(:mod:`carbody_monitor.nodes.recorder_sink`): the chunks already flushed stay readable, later messages are counted
as dropped, and ``/diagnostics`` carries ``<ns>/recorder_node: bag`` at ERROR with the reason until the node is stopped.
"""

from __future__ import annotations

import functools
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType, ROSClock
from rclpy.qos import DurabilityPolicy

from carbody_monitor import contract
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import CustomKey
from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.nodes.adaptive import contract_profile, offered_profile, subscribe, take_timer
from carbody_monitor.nodes.binding import ParameterBinding, run_node
from carbody_monitor.nodes.lifecycle import ManagedNode
from carbody_monitor.nodes.params import RecorderParams, load_recorder_params
from carbody_monitor.nodes.recorder_sink import RecorderSink
from carbody_monitor.nodes.recording import (
    event_inputs,
    initial_custom_data,
    stream_labels,
    to_bag_qos,
)
from carbody_monitor.nodes.ros_io import message_class
from carbody_monitor.onboard.events import EventArchive
from carbody_monitor.wire.errors import UnknownTypeError
from carbody_monitor.wire.qos import Qos


class RecorderNode(ManagedNode, RecorderSink):
    def __init__(self) -> None:
        super().__init__("recorder_node")
        p: RecorderParams = ParameterBinding(self, RecorderParams, load_recorder_params()).value
        self.p = p
        self.namespace = self.get_namespace().strip("/")
        self.archive: EventArchive | None = None
        self.writer: Any = None
        self.out = p.archive if p.mode == "event" else p.output
        self.latched: dict[str, tuple[bytes, int]] = {}  # the last message of each latched topic
        # a topic ending in "/*" stands for every topic under it (rotor/*: each item's tachometer reference)
        self.wanted = {self.resolve_topic_name(t) for t in p.topics if not t.endswith("/*")}
        self.prefixes = tuple(self.resolve_topic_name(t[:-2]) + "/" for t in p.topics if t.endswith("/*"))
        self.info_topic = self.resolve_topic_name(contract.STREAM_INFO_TOPIC)
        self.speed_topic = self.resolve_topic_name(contract.SPEED_TOPIC)
        self.event_topics = (self.info_topic, self.speed_topic, contract.DIAGNOSTICS_TOPIC)  # read, not only written
        if p.mode == "event":  # the states that trigger events, also when /diagnostics is not recorded
            self.wanted.add(contract.DIAGNOSTICS_TOPIC)
        self.subs: dict[str, Any] = {}
        self.types: dict[str, str] = {}
        self.registered, self.skipped = set[str](), set[str]()
        self.held: list[tuple[str, bytes, int]] = []
        self.failure: str | None = None
        # messages written, lost to a failure, arrived while not active (not recorded), malformed event inputs
        self.count = self.dropped = self.inactive = self.bad_inputs = 0
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, 10)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.discovery_period_s, self._discover, clock=self.steady)
        self.create_timer(p.flush_period_s, self._flush, clock=self.steady)
        self.create_timer(1.0, self._publish_status, clock=self.steady)
        if p.executor == "batched":  # every topic's queue taken every 0.2 s, not a callback per message
            take_timer(self, self.take_queued)
        self.sim_time = False  # use_sim_time (the log time is the ROS time): read by _discover, which subscribes
        self.start(p.autostart)
        self._discover()

    def configure(self) -> None:
        """Open the bag (continuous mode) or the event archive."""
        p = self.p
        out = p.output or f"rec_{self.get_clock().now().nanoseconds // 1_000_000_000}"
        custom = initial_custom_data(p, self.namespace)
        if p.mode == "event":
            self.archive = EventArchive(p.archive, p, custom, log=self.get_logger().info)
            if self.archive.hours < p.operating_hours:  # a new archive starts at the car's count
                self.archive.hours = p.operating_hours
            out = p.archive
        else:
            custom[CustomKey.EVENT_KIND] = "continuous"
            self.writer = BagWriter(out, compression=p.compression, split_size_bytes=int(p.split_size_mb * 1e6),
                                    split_duration_s=p.split_duration_s, flush_period_s=p.flush_period_s,
                                    custom_data=custom)
        self.out, self.registered, self.failure = out, set(), None
        everything = sorted(self.wanted) + [f"{x}*" for x in self.prefixes]
        self.get_logger().info(f"recording {', '.join(everything)} into {out} (while active)")

    def activated(self) -> None:
        for topic, (data, seq) in list(self.latched.items()):  # a latched message that came while inactive
            if topic not in self.registered:
                self._on_msg(topic, data, {"publication_sequence_number": seq})

    def cleanup(self) -> None:
        self.close()
        self.writer, self.archive = None, None

    def _discover(self) -> None:
        """Subscribe every wanted topic the graph shows, as soon as its type is known (publishers or not).

        The offered QoS is recorded at the topic's first message, when its publishers are known (a topic seen
        before its publisher, e.g. through the monitor's subscription, is then recorded from its first message).
        """
        self.sim_time = isinstance(clock := self.get_clock(), ROSClock) and clock.ros_time_is_active
        for topic, types in self.get_topic_names_and_types():
            wanted = topic in self.wanted or topic.startswith(self.prefixes)
            if not wanted or topic in self.subs or not types:
                continue
            msgtype = types[0]
            cls = message_class(msgtype)
            if cls is None:
                if topic not in self.skipped:
                    self.get_logger().warning(f"cannot record {topic}: type {msgtype} is not installed")
                    self.skipped.add(topic)
                continue
            # as ``ros2 bag record`` adapts to the offers; before any publisher, what the wire contract expects
            infos = self.get_publishers_info_by_topic(topic)
            adapts = self.p.executor != "events"  # the events executor passes no message info
            qos = offered_profile(infos, 1000) if infos else contract_profile(
                msgtype, topic == self.info_topic, 1000, adapts)
            self.types[topic] = msgtype
            self.subs[topic] = subscribe(  # batched: shared with analysis_node in one process (onboard_set)
                self, cls, topic, functools.partial(self._on_msg, topic), raw=True, initial=qos, with_info=adapts,
                # with use_sim_time the log time is the ROS time at arrival (rosbag2's node->now()), which only a
                # callback per message can read: a take's would put a whole batch at one instant (5 s at x25)
                batched=self.p.executor == "batched" and not self.sim_time,
                on_batch=functools.partial(self._on_batch, topic))
            self.get_logger().info(f"recording {topic} [{msgtype}]")
        for topic, sub in self.subs.items():  # publishers seen since: their offers may allow a stronger profile
            if sub.adapt():
                q = sub.qos
                self.get_logger().info(f"{topic}: now {q.reliability.name.lower()}, {q.durability.name.lower()}")

    def _register(self, topic: str) -> None:
        """Declare a topic in the bag at its first message, with the QoS its publishers offer."""
        infos = self.get_publishers_info_by_topic(topic)
        offered = [to_bag_qos(i.qos_profile) for i in infos]
        latched = topic == self.info_topic or (
            bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        )
        msgtype = self.types[topic]
        self.registered.add(topic)
        try:
            self._add_topic(topic, msgtype, offered, None, latched)
        except UnknownTypeError as exc:  # not in the Jazzy type store: record without a definition
            self.get_logger().warning(f"{topic}: {exc}; recording without a message definition")
            self._guard(self._add_topic, topic, msgtype, offered, ("", ""), latched)
        except OSError as exc:
            self._fail(exc)

    def _add_topic(
        self, topic: str, msgtype: str, offered: list[Qos], definition: tuple[str, str] | None, latched: bool
    ) -> None:
        if self.archive is not None:
            self.archive.add_topic(topic, msgtype, offered, definition, latched=latched)
        else:
            self.writer.add_topic(topic, msgtype, offered, definition)

    def _label_stream(self, data: bytes) -> None:
        """Label the bag with what the stream says of itself: its rate, block size, format and identity."""
        try:
            labels = stream_labels(self.p, self.namespace, data)
        except CarbodyMonitorError as exc:  # a malformed description is logged; the bag keeps the parameters' labels
            self.get_logger().warning(f"{self.info_topic}: unusable stream description ({exc})")
            return
        sink = self.archive if self.archive is not None else self.writer
        if self.failure is None and sink is not None:
            for key, value in labels.items():
                self._guard(sink.set_custom_data, key, value)

    def _on_msg(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        seq = info.get("publication_sequence_number") or 0 if isinstance(info, dict) else 0
        if topic == self.info_topic:
            self.latched[topic] = (data, int(seq))
        if not self.active or (self.writer is None and self.archive is None):
            self.inactive += 1
            return
        if topic not in self.registered and self.failure is None:
            self._register(topic)
        if topic == self.info_topic:
            self._label_stream(data)
        if self.failure is not None:
            self.dropped += 1
            return
        # the log time: the message's receive time (the system clock's), or with use_sim_time the ROS time
        now = 0 if self.sim_time else info.get("received_timestamp", 0)
        now = now or self.get_clock().now().nanoseconds
        if now == 0:  # use_sim_time and no /clock yet: hold the message until time starts
            self.held.append((topic, data, int(seq)))
            return
        sink = self.archive if self.archive is not None else self.writer
        for held in self.held:
            if not self._guard(sink.write, held[0], now, held[1], held[2]):
                return
            self.count += 1
        self.held.clear()
        if self._guard(sink.write, topic, now, data, int(seq)):
            self.count += 1
        if self.archive is not None:
            self._event_inputs(topic, data, now)

    def take_queued(self) -> None:
        """executor batched: every topic's queued messages (the signals held once per batch)."""
        for sub in self.subs.values():
            sub.take()

    def _on_batch(self, topic: str, items: list[tuple[bytes, dict[str, Any]]]) -> None:
        """executor batched: a take's messages of one topic; a registered data topic while recording goes straight
        to the bag (no per-message checks), the others message by message."""
        sink = self.archive if self.archive is not None else self.writer
        if (not self.active or sink is None or self.failure is not None or self.sim_time or self.held
                or topic not in self.registered or topic in self.event_topics):
            for data, info in items:
                self._on_msg(topic, data, info)
            return
        now = self.get_clock().now().nanoseconds
        times = [info.get("received_timestamp") or now for _, info in items]
        seqs = [info.get("publication_sequence_number", 0) for _, info in items]
        if self._guard(sink.write_batch, topic, times, [data for data, _ in items], seqs, n=len(items)):
            self.count += len(items)  # a failed batch is counted dropped (_guard): its chunk is lost with it

    def _event_inputs(self, topic: str, data: bytes, now: int) -> None:
        """Event mode: the monitor's states and the speed drive the archive (malformed ones are skipped)."""
        assert self.archive is not None
        try:
            states, speed = event_inputs(topic, data, self.get_namespace(), self.speed_topic)
        except Exception as exc:  # garbage on a topic: counted, the recording goes on
            self.bad_inputs += 1
            if self.bad_inputs == 1:
                self.get_logger().warning(f"{topic}: unreadable message in event mode ({exc})")
            return
        for name, level in states:
            self._guard(self.archive.state, name, level, now)
        if speed is not None:
            self._guard(self.archive.speed, speed, now)


def main(argv: list[str] | None = None) -> int:
    return run_node("recorder_node", __doc__, RecorderNode, argv, closer=close, executor=_executor)


def _executor(node: Any) -> Any:
    from carbody_monitor.nodes.binding import events_executor
    return events_executor() if isinstance(node, RecorderNode) and node.p.executor == "events" else None


def close(node: Any) -> None:
    """run_node's closer: the recorder's last messages taken and its bag closed (another node: nothing)."""
    if isinstance(node, RecorderNode):
        try:  # what was received before the stop (taking still works once the context is shut down)
            node.take_queued()
        except Exception as exc:  # nothing may keep the bag from being closed
            print(f"recorder_node: the last queued messages were not taken ({exc})", file=sys.stderr)
        node.close()


if __name__ == "__main__":
    sys.exit(main())
