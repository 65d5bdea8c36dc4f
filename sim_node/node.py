"""sim_node: synthetic accelerometer streams of a car from the vertical model.

Publishes ``accel/floor``, ``accel/center``, ``accel/equipment`` (block or imu format),
``vehicle/speed`` (std_msgs/Float64, m/s), ``sim/truth`` (diagnostic_msgs/DiagnosticArray: the
true unbalance, rotor frequency and speed) and, when ``time_scale`` is not 1, ``/clock``.

Block k carries samples k·N … (k+1)·N−1 and is published when the simulated time reaches
t0 + (k+1)·N/fs; the simulated time advances at ``time_scale`` × the steady clock, so a late
timer publishes the blocks it owes (catch-up) and never drifts.
"""

from __future__ import annotations

import array
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray, Float64, MultiArrayDimension

from carbody_monitor.model.scenarios import CHANNELS
from carbody_monitor.nodes.ros_params import declare_dataclass, read_dataclass, run_node, stamp, validating_callback
from sim_node.engine import Block, SimEngine, imu_stamps
from sim_node.params import LIVE, SimParams, load_sim_params

MAX_BLOCKS_PER_TICK = 400


class SimNode(Node):
    """Thin adapter: SimEngine blocks → ROS messages at simulated time."""

    def __init__(self) -> None:
        super().__init__("sim_node")
        declare_dataclass(self, SimParams, load_sim_params(), live=LIVE)
        p: SimParams = read_dataclass(self, SimParams, "sim_node parameters")
        self.engine = SimEngine(p)
        self.add_on_set_parameters_callback(validating_callback(self, SimParams, "sim_node", self.engine.apply))
        qos = qos_profile_sensor_data if p.format == "imu" else QoSProfile(depth=100)
        msg_type = Imu if p.format == "imu" else Float32MultiArray
        self.accel = {c: self.create_publisher(msg_type, f"accel/{c}", qos) for c in CHANNELS}
        self.speed_pub = self.create_publisher(Float64, "vehicle/speed", 10)
        self.truth_pub = self.create_publisher(DiagnosticArray, "sim/truth", 10)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10) if p.time_scale != 1.0 else None
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.t_base = self.get_clock().now().nanoseconds * 1e-9  # ROS time of simulated t = 0
        self.steady_start = self.steady.now().nanoseconds * 1e-9
        self.next_speed_t = 0.0
        self.next_truth_t = 0.0
        self.frames = {c: f"{p.frame_prefix}{c}_accel" for c in CHANNELS}
        # one tick per block period of the steady clock; a late tick publishes every block it owes
        period = max(self.engine.block_seconds / p.time_scale, 1e-3)
        self.create_timer(period, self._tick, clock=self.steady)
        self.get_logger().info(
            f"simulating car {self.engine.vehicle.car} ({self.engine.vehicle.monitored} monitored), "
            f"{p.format} {p.sample_rate_hz:g} Hz, time_scale {p.time_scale:g}"
            + (f", scenario {p.scenario}" if p.scenario else "")
        )

    def _sim_target(self) -> float:
        elapsed = self.steady.now().nanoseconds * 1e-9 - self.steady_start
        return elapsed * self.engine.p.time_scale

    def _tick(self) -> None:
        target = self._sim_target()
        eng = self.engine
        for _ in range(MAX_BLOCKS_PER_TICK):
            t_end = (eng.k + 1) * eng.block_seconds
            if t_end > target:
                break
            self._publish(eng.next_block(), t_end)

    def _publish(self, blk: Block, t_end: float) -> None:
        p = self.engine.p
        if p.format == "block":
            for c, x in blk.channels.items():
                m = Float32MultiArray()
                m.layout.dim = [MultiArrayDimension(label="samples", size=x.size, stride=x.size)]
                m.data = array.array("f", x.astype(np.float32).tobytes())
                self.accel[c].publish(m)
        else:
            times = imu_stamps(blk, p.sample_rate_hz, self.t_base)
            for c, x in blk.channels.items():
                pub, frame = self.accel[c], self.frames[c]
                for ti, zi in zip(times.tolist(), (x + p.gravity_ms2).tolist(), strict=True):
                    m = Imu()
                    m.header.stamp = stamp(ti)
                    m.header.frame_id = frame
                    m.orientation_covariance[0] = -1.0
                    m.linear_acceleration.z = zi
                    pub.publish(m)
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp(self.t_base + t_end)))
        if t_end >= self.next_speed_t:
            self.speed_pub.publish(Float64(data=blk.speed_kmh / 3.6))
            self.next_speed_t += 1.0 / p.speed_rate_hz
        if t_end >= self.next_truth_t:
            self.truth_pub.publish(self._truth(blk, t_end))
            self.next_truth_t += 1.0 / p.truth_rate_hz

    def _truth(self, blk: Block, t_end: float) -> DiagnosticArray:
        arr = DiagnosticArray()
        arr.header.stamp = stamp(self.t_base + t_end)
        for name, tr in blk.truth.items():
            st = DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=f"sim/truth/{name}",
                hardware_id=name,
                message="ground truth of the simulator",
            )
            st.values = [
                KeyValue(key="unbalance_gm", value=f"{tr['unbalance_gm']:.6g}"),
                KeyValue(key="rotor_hz", value=f"{tr['rotor_hz']:.6g}"),
                KeyValue(key="speed_kmh", value=f"{blk.speed_kmh:.6g}"),
                KeyValue(key="sim_time_s", value=f"{blk.t_start:.6f}"),
                KeyValue(key="monitored", value=str(name == self.engine.vehicle.monitored).lower()),
            ]
            arr.status.append(st)
        return arr


def main(argv: list[str] | None = None) -> int:
    return run_node("sim_node", __doc__, SimNode, argv)


if __name__ == "__main__":
    sys.exit(main())
