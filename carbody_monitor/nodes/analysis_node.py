"""analysis_node: the condition monitor over ROS 2.

Subscribes ``accel/<channel>`` (block: std_msgs/Float32MultiArray, or imu: sensor_msgs/Imu),
``accel/stream_info`` (latched: the stream's sample rate, block size and the time of its first
sample) and ``vehicle/speed`` (std_msgs/Float64, m/s); publishes ``/diagnostics`` every
``report_period_s`` and ``psd/<channel>``. All analysis is
:class:`carbody_monitor.analysis.monitor.Monitor`; this node converts messages and publishes its report.

The sample rate comes from the stream: data that arrives before ``accel/stream_info`` is held for
up to ``stream_info_timeout_s`` (so the first PSD is on the right grid), after which a stream
without one is analysed at the ``sample_rate_hz`` parameter. The stream's identity (its vehicle
configuration, car and monitored item) is used where the parameters leave them empty, as ``analyze``
uses a bag's: the monitor is built by :func:`carbody_monitor.analysis.factory.setup_monitor` either way.
A lifecycle node (:mod:`carbody_monitor.nodes.lifecycle`): data is analysed and reported only while active;
cleanup forgets what was learned (a new configure starts a new monitor). ``autostart`` (default true).
"""

from __future__ import annotations

import functools
import sys
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray, Float64, Float64MultiArray

from carbody_monitor import contract
from carbody_monitor.analysis.factory import setup_monitor
from carbody_monitor.analysis.ingest import ImuBatcher
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.live.foxglove_view import LiveView
from carbody_monitor.nodes.adaptive import AdaptiveSubscription, subscribe, take_timer
from carbody_monitor.nodes.binding import ParameterBinding, run_node
from carbody_monitor.nodes.lifecycle import ManagedNode
from carbody_monitor.nodes.ros_io import psd_message, rclpy_qos
from carbody_monitor.nodes.stamp_hold import StampHold
from carbody_monitor.nodes.stream_description import StreamDescription
from carbody_monitor.wire.diagnostics import StreamIdentity, StreamInfo
from carbody_monitor.wire.frequency_status import FrequencyCheck
from carbody_monitor.wire.imu_cdr import decode_batch
from carbody_monitor.wire.messages import decode_rotor, decode_speed, diagnostics_cdr
from carbody_monitor.wire.qos import STREAM_INFO_QOS
from carbody_monitor.wire.report_status import frequency_statuses, message_rates, report_statuses, stream_problem_status

RAW_BATCH = 64  #: raw IMU messages decoded at once (32 ms of one 2 kHz sensor)
#: the speed types the node reads (decoded by wire.messages.decode_speed)
SPEED_MSG: dict[str, Any] = {contract.FLOAT64: Float64, contract.TWIST_STAMPED: TwistStamped,
                             contract.ODOMETRY: Odometry}
IDLE_REPORT_S = 0.5  #: steady-clock period of the watchdog that reports data a stopped ROS clock would not


class AnalysisNode(StreamDescription, ManagedNode):
    """Thin adapter: messages → Monitor → /diagnostics and psd/<channel>."""

    def __init__(self) -> None:
        super().__init__("analysis_node")
        self.binding = ParameterBinding(self, AnalysisParams, load_analysis_params())
        p: AnalysisParams = self.binding.value
        self.setup = setup_monitor(p)
        self.monitor = self.setup.monitor()
        self.identity: StreamIdentity | None = None
        self.binding.on_change(self.monitor_retune)
        self.stream: dict[str, StreamInfo] = {}
        self.stream_problem = ""
        self.held: list[tuple[str, Any, float, int | None, int | None]] = []
        self.hold_since: float | None = None  # arrival of the first block held for the stream description
        # the contract's profiles (reliable blocks, speed and references; best-effort per-sample Imu), each remade
        # with what its publisher offers once that is known (nodes/adaptive.py): a reliable publisher loses nothing
        # on a loaded machine, a best-effort driver is matched too. The queues hold seconds of data.
        depth = max(1000, int(2 * p.sample_rate_hz)) if p.format == "imu" else 1000
        self.batcher = ImuBatcher()
        mapping = contract.parse_topic_map(p.topics)
        channels = self.setup.machine.sensors if self.setup.machine is not None else tuple(mapping) or p.channels
        self.axis = {ch: mapping[ch].axis if ch in mapping else "z" for ch in channels}
        self.raw_imu: dict[str, list[bytes]] = {ch: [] for ch in channels}
        self.stamp_hold = StampHold(p.rate_fit_s)  # stamped samples held until their rate is known
        self.adaptive: list[AdaptiveSubscription] = []
        # rclpy's events executor (per-sample Imu) passes no message info to any callback: none may ask for it
        self.with_info = not (p.executor == "events" and p.format == "imu")
        self.accel_subs: dict[str, AdaptiveSubscription] = {}
        self.rates = {ch: FrequencyCheck(tolerance=p.topic_rate_tolerance) for ch in channels}  # the topics' rates
        for ch in channels:
            topic = mapping[ch].topic if ch in mapping else contract.accel_topic(ch)
            kw: dict[str, Any]
            if p.format == "block":  # (msg, info): the message info carries the publication sequence number
                cb, kind, kw = functools.partial(self._on_block, ch), Float32MultiArray, {}
            elif p.imu_decode == "raw":  # bytes decoded 64 at a time, or a take's at once (wire/imu_cdr.py)
                cb, kind = functools.partial(self._on_imu_raw, ch), Imu
                kw = {"raw": True, "on_batch": functools.partial(self._on_imu_batch, ch)}
            else:
                cb, kind, kw = functools.partial(self._on_imu, ch), Imu, {}
            self.accel_subs[ch] = self._subscribe(kind, topic, cb, depth, batched=p.executor == "batched", **kw)
        if p.executor == "batched":  # the accel topics' queues taken every 0.2 s, not a callback per message
            take_timer(self, self.take_queued)
        self.create_subscription(  # raw CDR: decoded by the bag layer's one stream_info decoder
            DiagnosticArray, contract.STREAM_INFO_TOPIC, self._on_stream_info, rclpy_qos(STREAM_INFO_QOS), raw=True
        )
        self.speed_sub: Any = None
        if not p.speed_topic:
            self.speed_sub = self._subscribe(Float64, contract.SPEED_TOPIC, self._on_speed, 100)
        self.rotor_subs: dict[str, Any] = {}
        self._subscribe_rotors()
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, 10)
        self.psd_pubs = {ch: self.create_publisher(Float32MultiArray, contract.psd_topic(ch), 10) for ch in channels}
        self.create_timer(p.report_period_s, self._on_timer)
        self.live = LiveView(p.foxglove_port) if p.foxglove_port else None  # Foxglove's WebSocket live view
        # a replay's /clock stops with its last message: a sim-time timer then never fires again and the last
        # data would never be reported. This steady-clock watchdog reports when data came but ROS time stands
        # still; it changes when a report is published, never what it says (that is data time only).
        self._reported_at: int | None = None  # ROS time (ns) of the last report
        self._data_since_report = False
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(IDLE_REPORT_S, self._on_idle, clock=steady)
        self.create_timer(1.0, self._on_graph, clock=steady)
        who = (f"machine {self.setup.machine.machine}" if self.setup.machine is not None else
               f"car {self.setup.vehicle.car}, monitored item {self.setup.vehicle.monitored}")
        self.get_logger().info(
            f"monitoring {', '.join(f'{c} ({self.axis[c]})' for c in channels)} ({p.format}), {who}; sample rate "
            f"from accel/stream_info (else for stamped samples from {p.rate_fit_s:g} s of their stamps, for "
            f"blocks {p.sample_rate_hz:g} Hz after {p.stream_info_timeout_s:g} s)"
        )
        self.start(p.autostart)

    def take_queued(self) -> None:
        for sub in self.accel_subs.values():
            sub.take()

    def _on_graph(self) -> None:
        """Once a second: adapt the subscriptions to their publishers' QoS; subscribe ``speed_topic`` once its
        type is known (std_msgs/Float64, geometry_msgs/TwistStamped or nav_msgs/Odometry)."""
        for a in self.adaptive:
            a.adapt()
        topic = self.binding.value.speed_topic
        if self.speed_sub is not None or not topic:
            return
        name = self.resolve_topic_name(topic)
        types = dict(self.get_topic_names_and_types()).get(name, [])
        kind = next((t for t in types if t in SPEED_MSG), None)
        if kind is not None:
            msg_type = SPEED_MSG[kind]
            cb = functools.partial(self._on_speed_raw, kind)
            self.speed_sub = self._subscribe(msg_type, topic, cb, 100, raw=True, info=False)
        elif types and not self.stream_problem:
            self.stream_problem = f"speed_topic {name}: type {', '.join(types)} (allowed: {', '.join(SPEED_MSG)})"

    def _subscribe(
        self, msg_type: Any, topic: str, cb: Any, depth: int, raw: bool = False, info: bool | None = None,
        batched: bool = False, on_batch: Any = None,
    ) -> AdaptiveSubscription:
        """The contract's profile: reliable, best effort for Imu; the message info asked for unless ``info`` is
        False or the node runs on the events executor, which passes none (the speed and rotor topics too)."""
        info = self.with_info if info is None else info and self.with_info
        reliability = ReliabilityPolicy.BEST_EFFORT if msg_type is Imu else ReliabilityPolicy.RELIABLE
        initial = QoSProfile(depth=depth, reliability=reliability)
        latest_value = msg_type not in (Imu, Float32MultiArray)  # speed and rotor references: a repeat is harmless
        sub = subscribe(self, msg_type, topic, cb, depth, raw=raw, initial=initial, with_info=info,
                        repeats_harmless=latest_value, batched=batched, on_batch=on_batch)
        self.adaptive.append(sub)
        return sub

    def _subscribe_rotors(self) -> None:
        """Optional tachometer references of the watched items: the rotor frequency from the best evidence."""
        for item in self.monitor.items:
            if item not in self.rotor_subs:
                cb = functools.partial(self._on_rotor, item)
                self.rotor_subs[item] = self._subscribe(Float64MultiArray, contract.rotor_topic(item), cb, 100, True)

    def monitor_retune(self, params: AnalysisParams) -> None:
        self.monitor.retune(params)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _feed(self, ch: str, data: Any, now: float, seq: int | None, declared: int | None) -> None:
        t_first = self._block_time(ch, seq)
        self.monitor.feed_block(ch, data, now, seq=seq, declared_size=declared, t_first=t_first)
        self._data_since_report = True

    # ------------------------------------------------------------------ data
    def _on_block(self, channel: str, msg: Float32MultiArray, info: dict[str, Any]) -> None:
        if not self.active:
            return
        declared = msg.layout.dim[0].size if msg.layout.dim else None
        seq = info.get("publication_sequence_number") if isinstance(info, dict) else None
        now = self._now()
        if self._waiting(now):
            self.held.append((channel, np.asarray(msg.data, dtype=np.float32), now, seq, declared))
            return
        if self.held:
            self._release()
        self._feed(channel, msg.data, now, seq, declared)

    def _on_imu(self, channel: str, msg: Imu, info: Any = None) -> None:
        if not self.active:
            return
        value = getattr(msg.linear_acceleration, self.axis[channel])
        batch = self.batcher.add(channel, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, value)
        if batch is not None:
            self._feed_imu(channel, np.asarray(batch[0]), np.asarray(batch[1]), self._now())

    def _feed_imu(self, channel: str, stamps: Any, z: Any, now: float) -> None:
        """Stamped samples: to the monitor, or held until their rate is known (no stream description yet)."""
        self._data_since_report = True
        if self.stream or self.stamp_hold.done:
            self.monitor.feed_imu(channel, stamps, z, now)
            return
        fit = self.stamp_hold.add(channel, stamps, z, now)
        if fit is None:
            return
        p = self.binding.value
        if abs(fit.rate_hz / self.monitor.input_rate_hz - 1) > p.rate_tolerance:
            self.get_logger().info(f"no accel/stream_info: {fit.text()}; analysing at {fit.rate_hz:.6g} Hz")
            self.monitor = self.setup.monitor(fit.rate_hz)
            self._subscribe_rotors()
        for ch, t, x, at in self.stamp_hold.release():
            self.monitor.feed_imu(ch, t, x, at)

    def _on_imu_raw(self, channel: str, data: bytes, info: Any = None) -> None:
        if not self.active:
            return
        buf = self.raw_imu[channel]
        buf.append(data)
        if len(buf) >= RAW_BATCH:
            self._feed_raw(channel)

    def _on_imu_batch(self, channel: str, items: list[tuple[bytes, Any]]) -> None:
        """executor batched: a take's raw Imu messages of one channel, decoded at once."""
        if self.active:
            self.raw_imu[channel].extend(data for data, _ in items)
            self._feed_raw(channel)

    def _feed_raw(self, channel: str) -> None:
        buf = self.raw_imu[channel]
        if not buf:
            return
        self.raw_imu[channel] = []
        stamps, z, bad = decode_batch(buf, self.axis[channel])
        now = self._now()
        self.monitor.report_malformed(channel, bad, now)
        if z.size:
            self._feed_imu(channel, stamps, z, now)

    def _on_speed(self, msg: Float64, info: Any = None) -> None:
        self.monitor.set_speed(msg.data, self._now())

    def _on_speed_raw(self, kind: str, data: bytes, info: Any = None) -> None:
        try:
            v, stamp = decode_speed(data, kind)
        except Exception:  # a malformed speed message is ignored (the speed goes STALE if none is readable)
            return
        now = self._now()
        self.monitor.set_speed(v, stamp if stamp is not None else now, now)

    def _on_rotor(self, item: str, data: bytes, info: Any = None) -> None:
        try:
            t_s, f_hz, _ = decode_rotor(data)
        except Exception:  # a malformed reference is ignored: the equipment sensor or the nominal frequency serve
            return
        self.monitor.set_rotor_hz(item, f_hz, t_s)  # stamped in the stream's clock, as the blocks are

    def _on_idle(self) -> None:
        if self._data_since_report and self.get_clock().now().nanoseconds == self._reported_at:
            self._on_timer()

    def cleanup(self) -> None:
        self.monitor = self.setup.monitor()  # what was learned is forgotten; the next activation starts anew

    def _on_timer(self) -> None:
        if not self.active:
            return
        self.take_queued()  # batched: the report counts every message received until now (the topics' rates)
        if self.held and not self._waiting(self._now()):
            self._release()
        for ch, stamps, z in self.batcher.drain():
            self._feed_imu(ch, np.asarray(stamps), np.asarray(z), self._now())
        for ch in self.raw_imu:
            self._feed_raw(ch)
        now = self.get_clock().now()
        self._reported_at, self._data_since_report = now.nanoseconds, False
        rep = self.monitor.update(now.nanoseconds * 1e-9)
        statuses = report_statuses(rep, self.get_namespace())
        if self.stream_problem:
            statuses.append(stream_problem_status(self.get_namespace(), self.stream_problem))
        received = {c: s.received for c, s in self.accel_subs.items()}
        statuses += frequency_statuses(self.get_namespace(), self.rates, received, message_rates(rep, self.stream),
                                       now.nanoseconds * 1e-9)
        self.diag_pub.publish(diagnostics_cdr(now.nanoseconds * 1e-9, statuses))  # type: ignore[arg-type]
        if self.live is not None:
            self.live.publish(rep)
        if self.binding.value.publish_psd:
            for name, c in rep.channels.items():
                if name in self.psd_pubs and c.psd is not None:
                    self.psd_pubs[name].publish(psd_message(c.psd))


def _executor(node: Any) -> Any:
    from carbody_monitor.nodes.binding import events_executor

    # imu only: the block callbacks take the message info (publication sequence numbers), which the events
    # executor does not pass; at 8 blocks/s per channel the default executor costs nothing worth saving
    p = node.binding.value
    return events_executor() if p.executor == "events" and p.format == "imu" else None


def main(argv: list[str] | None = None) -> int:
    return run_node("analysis_node", __doc__, AnalysisNode, argv, executor=_executor)


if __name__ == "__main__":
    sys.exit(main())
