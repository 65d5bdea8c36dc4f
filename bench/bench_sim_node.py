"""Benchmark of sim_node: the highest time_scale received by a second process without gaps, and CPU at 1x.

For block mode (2048 Hz, 3 channels, 256-sample blocks) and imu mode (1024 Hz, one message per
sample), sim_node runs as its own process; this process subscribes to every accel topic
(reliable for blocks, best effort for imu) and to /clock, and counts publication-sequence gaps
(blocks) or missing stamps (imu). A time scale "holds" when nothing is lost and the simulated
clock advances at >= 95 % of the requested rate. CPU is read from /proc for the simulator alone.
Baseline: real time (time_scale 1). Targets: block mode >= 50x real time; at 1x < 5 % of one core.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float32MultiArray

from carbody_monitor.contract import CHANNELS

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
BIN = Path(sys.executable).parent


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def trial(mode: str, scale: float, seconds: float) -> dict[str, float]:
    fs = 2048.0 if mode == "block" else 1024.0
    cmd = [
        str(BIN / "sim_node"),
        "--ros-args",
        "-p",
        f"format:={mode}",
        "-p",
        f"sample_rate_hz:={fs}",
        "-p",
        f"time_scale:={scale}",
        "-p",
        "track_points:=1048576",
        "-p",
        "block_size:=256",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("bench_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stats = {"lost": 0, "received": 0}
    last: dict[str, int | float] = {}
    clocks: list[tuple[float, float]] = []
    counting = [False]

    def on_block(ch: str, msg: Float32MultiArray, info: dict) -> None:
        seq = info["publication_sequence_number"]
        if counting[0]:
            stats["received"] += 1
            if ch in last:
                stats["lost"] += max(0, seq - int(last[ch]) - 1)
        last[ch] = seq

    def on_imu(ch: str, msg: Imu) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if counting[0]:
            stats["received"] += 1
            if ch in last:
                stats["lost"] += max(0, round((t - float(last[ch])) * fs) - 1)
        last[ch] = t

    for ch in CHANNELS:
        if mode == "block":
            node.create_subscription(
                Float32MultiArray, f"accel/{ch}", lambda m, i, c=ch: on_block(c, m, i), QoSProfile(depth=1000)
            )
        else:
            node.create_subscription(
                Imu,
                f"accel/{ch}",
                lambda m, c=ch: on_imu(c, m),
                QoSProfile(depth=5000, reliability=qos_profile_sensor_data.reliability),
            )
    node.create_subscription(
        Clock,
        "/clock",
        lambda m: clocks.append((time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)) if counting[0] else None,
        100,
    )
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end and not last:
            ex.spin_once(timeout_sec=0.05)
        warm = time.monotonic() + 2.0
        while time.monotonic() < warm:
            ex.spin_once(timeout_sec=0.01)
        counting[0] = True
        c0, t0 = cpu_seconds(proc.pid), time.monotonic()
        while time.monotonic() < t0 + seconds:
            ex.spin_once(timeout_sec=0.01)
        c1, t1 = cpu_seconds(proc.pid), time.monotonic()
        counting[0] = False
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    achieved = scale
    if len(clocks) > 2:
        achieved = (clocks[-1][1] - clocks[0][1]) / (clocks[-1][0] - clocks[0][0])
    return {
        "mode": mode,
        "time_scale": scale,
        "achieved": achieved,
        "lost": stats["lost"],
        "received": stats["received"],
        "cpu_core_fraction": (c1 - c0) / (t1 - t0),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    best = {}
    for mode, scales in (("block", (1.0, 10.0, 25.0, 50.0, 100.0, 200.0)), ("imu", (1.0, 2.0, 4.0, 8.0))):
        best[mode] = 0.0
        for s in scales:
            r = trial(mode, s, args.seconds)
            holds = r["lost"] == 0 and r["achieved"] >= 0.95 * s and r["received"] > 0
            r["holds"] = holds
            rows.append(r)
            print(
                f"{mode} x{s:g}: achieved x{r['achieved']:.1f}, lost {r['lost']}, received {r['received']}, "
                f"CPU {100 * r['cpu_core_fraction']:.1f} % of a core",
                file=sys.stderr,
            )
            if holds:
                best[mode] = s
            else:
                break
    cpu1 = {r["mode"]: r["cpu_core_fraction"] for r in rows if r["time_scale"] == 1.0}
    doc = {"rows": rows, "max_time_scale": best, "cpu_at_1x": cpu1}
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{'mode':<28} | {'max time_scale, no loss':>24} | {'CPU at 1x (% core)':>18} | target")
    print(
        f"{'block 2048 Hz x 3, N=256':<28} | {best['block']:>24g} | {100 * cpu1.get('block', float('nan')):>18.1f} "
        "| >= 50x, < 5 %"
    )
    print(f"{'imu 1024 Hz x 3':<28} | {best['imu']:>24g} | {100 * cpu1.get('imu', float('nan')):>18.1f} | (reported)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
