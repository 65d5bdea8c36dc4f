"""analysis_node: the condition monitor over ROS 2.

Subscribes ``accel/<channel>`` (block: std_msgs/Float32MultiArray, or imu: sensor_msgs/Imu) and
``vehicle/speed`` (std_msgs/Float64, m/s); publishes ``/diagnostics`` every ``report_period_s``
and ``psd/<channel>``. All analysis is :class:`carbody_monitor.analysis.monitor.Monitor`; this
node converts messages and publishes its report.
"""

from __future__ import annotations

import array
import functools
import math
import sys
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray, Float64, MultiArrayDimension

from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor, Report
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.analysis.trend import load_baselines
from carbody_monitor.model.parameters import load_vehicle_config
from carbody_monitor.nodes.ros_params import declare_dataclass, read_dataclass, run_node, validating_callback

LEVELS = {
    "OK": DiagnosticStatus.OK,
    "WARN": DiagnosticStatus.WARN,
    "ERROR": DiagnosticStatus.ERROR,
    "STALE": DiagnosticStatus.STALE,
}
LIVE = ("prominence_db", "limit_gm", "error_margin", "cusum_h", "min_duration_s", "growth_ratio", "publish_psd")


def _kv(key: str, value: Any) -> KeyValue:
    if isinstance(value, float):
        text = f"{value:.6g}" if math.isfinite(value) else "nan"
    else:
        text = "" if value is None else str(value)
    return KeyValue(key=key, value=text)


def report_to_diagnostics(rep: Report, prefix: str) -> list[DiagnosticStatus]:
    """Diagnostic statuses of a monitor report: one per channel, one per item, one for the speed."""
    out = []
    for name, ch in rep.channels.items():
        st = DiagnosticStatus(
            level=LEVELS[ch.status], name=f"{prefix}accel/{name}", message=ch.message, hardware_id=name
        )
        vals = [
            _kv("segments", ch.segments),
            _kv("weighted_rms_ms2", ch.weighted_rms),
            _kv("velocity_rms_mm_s", ch.velocity_rms_mm_s),
            _kv("iso10816_zone", ch.zone),
        ]
        vals += [_kv(f"count_{k}", v) for k, v in ch.counts.items()]
        for i, a in enumerate(ch.peaks):
            vals += [
                _kv(f"peak{i}_hz", a.peak.frequency_hz),
                _kv(f"peak{i}_amplitude_ms2", a.peak.amplitude),
                _kv(f"peak{i}_source", a.source),
                _kv(f"peak{i}_harmonic", a.harmonic),
            ]
        st.values = vals
        out.append(st)
    for name, it in rep.items.items():
        st = DiagnosticStatus(
            level=LEVELS[it.status], name=f"{prefix}equipment/{name}", message=it.message, hardware_id=name
        )
        vals = [
            _kv("frequency_hz", it.frequency_hz),
            _kv("state", it.status),
            _kv("cusum", it.state.cusum),
            _kv("learning_baseline", it.state.learning),
            _kv("first_warn_s", it.state.first_warn_s),
            _kv("first_error_s", it.state.first_error_s),
        ]
        vals += [_kv(f"amplitude_{s}_ms2", a) for s, a in it.amplitude.items()]
        vals += [_kv(f"ratio_{s}", r) for s, r in it.ratio.items()]
        if it.estimate is not None:
            vals += [
                _kv("unbalance_gm", it.estimate.unbalance_gm),
                _kv("unbalance_std_gm", it.estimate.std_gm),
                _kv("estimate_sensor", it.estimate.sensor),
            ]
        st.values = vals
        out.append(st)
    sp = DiagnosticStatus(
        level=LEVELS[rep.speed_status],
        name=f"{prefix}vehicle/speed",
        message="ok" if rep.speed_status == "OK" else "no vehicle/speed (floor baseline not judged)",
        hardware_id="speed",
    )
    sp.values = [_kv("speed_mps", rep.speed_mps)]
    out.append(sp)
    return out


class AnalysisNode(Node):
    """Thin adapter: messages → Monitor → /diagnostics and psd/<channel>."""

    def __init__(self) -> None:
        super().__init__("analysis_node")
        defaults = load_analysis_params()
        declare_dataclass(self, AnalysisParams, defaults, live=LIVE)
        self.params: AnalysisParams = read_dataclass(self, AnalysisParams, "analysis_node parameters")
        p = self.params
        vehicle = load_vehicle_config(p.vehicle_config or None)
        if p.car:
            vehicle = vehicle.with_car(p.car, p.monitored or None)
        elif p.monitored:
            vehicle = vehicle.with_car(vehicle.car, p.monitored)
        baselines = load_baselines(p.baseline_file) if p.baseline_file else None
        self.monitor = Monitor(p, vehicle, load_catalogue(p.catalogue or None), baselines)
        self.add_on_set_parameters_callback(validating_callback(self, AnalysisParams, "analysis_node", self._retune))
        self._subs = []
        # sensor-data QoS (best effort), with a queue deep enough for a second of IMU samples so
        # that a busy executor (a PSD analysis takes milliseconds) does not drop samples
        imu_qos = QoSProfile(depth=max(100, int(p.sample_rate_hz)), reliability=qos_profile_sensor_data.reliability)
        block_qos = QoSProfile(depth=100, reliability=qos_profile_sensor_data.reliability)
        for ch in p.channels:
            if p.format == "block":
                self._subs.append(
                    self.create_subscription(
                        Float32MultiArray,
                        f"accel/{ch}",
                        functools.partial(self._on_block, ch),  # (msg, info): rclpy passes message info
                        block_qos,
                    )
                )
            else:
                self._subs.append(
                    self.create_subscription(Imu, f"accel/{ch}", functools.partial(self._on_imu, ch), imu_qos)
                )
        self.create_subscription(Float64, "vehicle/speed", self._on_speed, 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.psd_pubs = {ch: self.create_publisher(Float32MultiArray, f"psd/{ch}", 10) for ch in p.channels}
        self._imu_buf: dict[str, tuple[list[float], list[float]]] = {ch: ([], []) for ch in p.channels}
        self.prefix = f"{self.get_namespace().rstrip('/')}/".lstrip("/")
        self.create_timer(p.report_period_s, self._on_timer)
        self.get_logger().info(
            f"monitoring {', '.join(p.channels)} ({p.format}, {p.sample_rate_hz:g} Hz), "
            f"monitored item {vehicle.monitored}"
        )

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _retune(self, params: AnalysisParams) -> None:
        self.monitor.retune(params)

    def _on_block(self, channel: str, msg: Float32MultiArray, info: dict[str, Any]) -> None:
        declared = msg.layout.dim[0].size if msg.layout.dim else None
        seq = info.get("publication_sequence_number") if isinstance(info, dict) else None
        self.monitor.feed_block(channel, msg.data, self._now(), seq=seq, declared_size=declared)

    def _on_imu(self, channel: str, msg: Imu) -> None:
        stamps, z = self._imu_buf[channel]
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        z.append(msg.linear_acceleration.z)
        if len(z) >= 64:
            self._flush_imu(channel)

    def _flush_imu(self, channel: str) -> None:
        stamps, z = self._imu_buf[channel]
        if z:
            self.monitor.feed_imu(channel, stamps, z, self._now())
            self._imu_buf[channel] = ([], [])

    def _on_speed(self, msg: Float64) -> None:
        self.monitor.set_speed(msg.data, self._now())

    def _on_timer(self) -> None:
        for ch in self._imu_buf:
            self._flush_imu(ch)
        now = self.get_clock().now()
        rep = self.monitor.update(now.nanoseconds * 1e-9)
        arr = DiagnosticArray()
        arr.header.stamp = now.to_msg()
        arr.status = report_to_diagnostics(rep, self.prefix)
        self.diag_pub.publish(arr)
        if self.get_parameter("publish_psd").value:
            for name, chan in self.monitor.channels.items():
                if name in self.psd_pubs and chan.welch.n_segments:
                    m = Float32MultiArray()
                    m.layout.dim = [MultiArrayDimension(label="frequency", size=chan.psd.size, stride=chan.psd.size)]
                    m.data = array.array("f", chan.psd.astype(np.float32).tobytes())
                    self.psd_pubs[name].publish(m)


def main(argv: list[str] | None = None) -> int:
    return run_node("analysis_node", __doc__, AnalysisNode, argv)


if __name__ == "__main__":
    sys.exit(main())
