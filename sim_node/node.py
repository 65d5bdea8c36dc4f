"""sim_node: synthetic accelerometer streams of a car from the vertical model.

Publishes ``accel/floor``, ``accel/center``, ``accel/equipment`` (block or imu format),
``accel/stream_info`` (latched: sample rate, block size, format and the time of the first
sample), ``vehicle/speed`` (std_msgs/Float64, m/s), ``sim/truth`` (diagnostic_msgs/DiagnosticArray:
the true unbalance, rotor frequency and speed) and, when ``time_scale`` is not 1, ``/clock``.

Block k carries samples k·N … (k+1)·N−1 and is published when the simulated time reaches
t0 + (k+1)·N/fs; the simulated time advances at ``time_scale`` × the steady clock, so a late
timer publishes the blocks it owes (catch-up) and never drifts. The stream itself comes from
:class:`carbody_monitor.sim.engine.SimEngine`, the same engine ``carbody-monitor dataset`` uses.
"""

from __future__ import annotations

import array
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray, Float64, Float64MultiArray, MultiArrayDimension

from carbody_monitor import contract
from carbody_monitor.contract import CHANNELS
from carbody_monitor.nodes.binding import ParameterBinding, run_node
from carbody_monitor.nodes.ros_io import rclpy_qos, stamp
from carbody_monitor.sim.engine import Block, SimEngine
from carbody_monitor.sim.params import SimParams, load_sim_params
from carbody_monitor.wire.diagnostics import Status, identity_of, stream_statuses, truth_statuses
from carbody_monitor.wire.messages import diagnostics_cdr, rotor_cdr
from carbody_monitor.wire.qos import SPEED_QOS, STREAM_INFO_QOS, TRUTH_QOS, accel_qos

MAX_BLOCKS_PER_TICK = 400


class SimNode(Node):
    """Thin adapter: SimEngine blocks → ROS messages at simulated time."""

    def __init__(self) -> None:
        super().__init__("sim_node")
        self.binding = ParameterBinding(self, SimParams, load_sim_params())
        p: SimParams = self.binding.value
        self.engine = SimEngine(p)
        self.binding.on_change(self.engine.apply)
        msg_type = Imu if p.format == "imu" else Float32MultiArray
        qos = rclpy_qos(accel_qos(p.format))
        self.accel = {c: self.create_publisher(msg_type, contract.accel_topic(c), qos) for c in CHANNELS}
        self.info_pub = self.create_publisher(DiagnosticArray, contract.STREAM_INFO_TOPIC, rclpy_qos(STREAM_INFO_QOS))
        self.speed_pub = self.create_publisher(Float64, contract.SPEED_TOPIC, rclpy_qos(SPEED_QOS))
        self.truth_pub = self.create_publisher(DiagnosticArray, contract.TRUTH_TOPIC, rclpy_qos(TRUTH_QOS))
        self.rotor_pub = self.create_publisher(
            Float64MultiArray, contract.rotor_topic(self.engine.vehicle.monitored), rclpy_qos(SPEED_QOS)
        )
        self.clock_pub = self.create_publisher(ClockMsg, contract.CLOCK_TOPIC, 10) if p.time_scale != 1.0 else None
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.ended = False
        self.started = False
        self.t_base = 0.0
        self.steady_start = 0.0
        self.frames = {c: contract.frame_id(c, p.frame_prefix) for c in CHANNELS}
        # one tick per block period of the steady clock; a late tick publishes every block it owes
        period = max(self.engine.block_seconds / p.time_scale, 1e-3)
        self.create_timer(period, self._tick, clock=self.steady)
        waits = f"; waiting for {p.wait_for_subscribers} subscribers" if p.wait_for_subscribers else ""
        self.get_logger().info(
            f"simulating car {self.engine.vehicle.car} ({self.engine.vehicle.monitored} monitored), "
            f"{p.format} {p.sample_rate_hz:g} Hz, time_scale {p.time_scale:g}"
            + (f", scenario {p.scenario}" if p.scenario else "") + waits
        )

    def _ready(self) -> bool:
        """``wait_for_subscribers`` matched on every accelerometer publisher (DDS matches a new publisher to
        existing subscribers some time after it is made; what is published before is lost to them)."""
        n = self.engine.p.wait_for_subscribers
        return all(pub.get_subscription_count() >= n for pub in self.accel.values())

    def _begin(self) -> None:
        """Simulated t = 0 is now: the stream's start, described on accel/stream_info (latched)."""
        p = self.engine.p
        start_ns = self.get_clock().now().nanoseconds  # ROS time of simulated t = 0
        self.t_base = start_ns * 1e-9
        self.steady_start = self.steady.now().nanoseconds * 1e-9
        # whose stream: the car's identity (its namespace unless car_id says another) and the simulated vehicle
        identity = identity_of(self.engine.vehicle, p.car_id or self.get_namespace().strip("/"), p.train_id)
        info = [*stream_statuses(self.engine.stream_info(start_ns)), identity.status()]
        self._publish_statuses(self.info_pub, self.t_base, info)
        self.started = True

    def _publish_statuses(self, pub: object, t_s: float, statuses: list[Status]) -> None:
        pub.publish(diagnostics_cdr(t_s, statuses))  # type: ignore[attr-defined]  # raw CDR: one encoder

    def _sim_target(self) -> float:
        elapsed = self.steady.now().nanoseconds * 1e-9 - self.steady_start
        return elapsed * self.engine.p.time_scale

    def _tick(self) -> None:
        if not self.started:
            if not self._ready():
                return
            self._begin()
        target = self._sim_target()
        eng = self.engine
        stop = eng.p.stop_after_s
        if stop > 0:
            target = min(target, stop)
        for _ in range(MAX_BLOCKS_PER_TICK):
            if eng.time + eng.block_seconds > target + 1e-9:
                break
            self._publish(eng.next_block())
        if stop > 0 and eng.time + eng.block_seconds > stop + 1e-9 and not self.ended:
            self.ended = True
            self.get_logger().info(f"simulation ended at {eng.time:g} s (stop_after_s); publishing stopped")

    def _publish(self, blk: Block) -> None:
        p = self.engine.p
        if p.format == "block":
            for c, x in blk.channels.items():
                m = Float32MultiArray()
                m.layout.dim = [MultiArrayDimension(label=contract.SAMPLES_LABEL, size=x.size, stride=x.size)]
                m.data = array.array("f", x.astype(np.float32).tobytes())
                self.accel[c].publish(m)
        else:
            times = (self.t_base + blk.sample_times(p.sample_rate_hz)).tolist()
            for c, x in blk.channels.items():
                pub, frame = self.accel[c], self.frames[c]
                for ti, zi in zip(times, (x + p.gravity_ms2).tolist(), strict=True):
                    m = Imu()
                    m.header.stamp = stamp(ti)
                    m.header.frame_id = frame
                    m.orientation_covariance[0] = -1.0
                    m.linear_acceleration.z = zi
                    pub.publish(m)
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp(self.t_base + blk.t_end)))
        for _, v in blk.speeds:
            self.speed_pub.publish(Float64(data=v))
        if blk.rotor is not None:  # the tachometer reference of the monitored rotor, raw CDR (one encoder)
            self.rotor_pub.publish(rotor_cdr(self.t_base + blk.t_start, *blk.rotor))  # type: ignore[arg-type]
        if blk.truth is not None:
            st = truth_statuses(blk.truth, blk.speed_kmh, blk.t_end, self.engine.vehicle.monitored)
            self._publish_statuses(self.truth_pub, self.t_base + blk.t_end, st)


def main(argv: list[str] | None = None) -> int:
    return run_node("sim_node", __doc__, SimNode, argv)


if __name__ == "__main__":
    sys.exit(main())
