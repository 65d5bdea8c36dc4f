"""Benchmark of the analysis node's IMU ingest: three sensors at 2 kHz each, per-sample sensor_msgs/Imu.

A publisher process (this script with ``--publish``) sends pre-serialised Imu messages on
``accel/floor``, ``accel/center`` and ``accel/equipment`` at 2048 Hz each (in 8 ms bursts, as a
driver's USB frames), stamped per sample. The analysis node runs as its own process with
``format: imu`` and, in turn: ours (``imu_decode: raw``, ``executor: events``: raw CDR decoded in
numpy batches, callbacks dispatched by rclpy's C++ EventsExecutor); the typed messages on the
events executor (to separate the two gains); and the baseline, the previous path (``imu_decode:
typed``, ``executor: single``: one rclpy message object per sample, rclpy's SingleThreadedExecutor).
CPU of the node alone is read from /proc over a measured window after a warm-up. Target: under
60 % of one core for ours; the ratio baseline/ours is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 50))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
BIN = Path(sys.executable).parent
RATE = 2048.0
CHANNELS = ("floor", "center", "equipment")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def publish(seconds: float) -> None:
    """The drivers: 3 x 2048 Hz of serialised Imu, for ``seconds`` (prints the messages sent)."""
    import numpy as np
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu

    from carbody_monitor.wire.messages import imu_cdr

    rclpy.init()
    node = rclpy.create_node("imu_drivers")
    pubs = {c: node.create_publisher(Imu, f"accel/{c}", qos_profile_sensor_data) for c in CHANNELS}
    rng = np.random.default_rng(1)
    z = 9.80665 + 0.01 * rng.standard_normal(4096)
    t0 = time.time()
    sent = 0
    k = 0
    end = t0 + seconds
    while time.time() < end:
        due = int((time.time() - t0) * RATE)
        while k < due:
            for c, pub in pubs.items():
                pub.publish(imu_cdr(t0 + k / RATE, float(z[k % z.size]), f"{c}_accel"))
            sent += 3
            k += 1
        time.sleep(0.008)
    print(json.dumps({"sent": sent, "seconds": time.time() - t0}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def measure(decode: str, executor: str, seconds: float, warmup: float) -> dict[str, float]:
    node = subprocess.Popen(
        [str(BIN / "analysis_node"), "--ros-args", "-p", "format:=imu", "-p", f"imu_decode:={decode}",
         "-p", f"executor:={executor}", "-p", "stream_info_timeout_s:=0.5"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    time.sleep(3.0)
    pub = subprocess.Popen([sys.executable, __file__, "--publish", str(seconds + warmup + 1)],
                           stdout=subprocess.PIPE, text=True)
    time.sleep(warmup)
    c0, w0 = cpu_seconds(node.pid), time.monotonic()
    time.sleep(seconds)
    c1, w1 = cpu_seconds(node.pid), time.monotonic()
    out, _ = pub.communicate(timeout=60)
    node.send_signal(2)
    node.communicate(timeout=20)
    pubdoc = json.loads(out.strip().splitlines()[-1])
    return {"core_fraction": (c1 - c0) / (w1 - w0), "sent_per_s": pubdoc["sent"] / pubdoc["seconds"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--warmup", type=float, default=5.0)
    ap.add_argument("--publish", type=float, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.publish is not None:
        publish(a.publish)
        return 0
    ours = measure("raw", "events", a.seconds, a.warmup)
    typed = measure("typed", "events", a.seconds, a.warmup)
    base = measure("typed", "single", a.seconds, a.warmup)
    doc = {
        "ours_core": ours["core_fraction"],
        "typed_events_core": typed["core_fraction"],
        "baseline_core": base["core_fraction"],
        "ratio": base["core_fraction"] / ours["core_fraction"],
        "sent_per_s": min(ours["sent_per_s"], typed["sent_per_s"], base["sent_per_s"]),
    }
    if a.json:
        print(json.dumps(doc))
    else:
        print(f"imu ingest 3 x 2048 Hz: ours {100 * doc['ours_core']:.0f} % of a core, typed on the events executor "
              f"{100 * doc['typed_events_core']:.0f} %, previous path {100 * doc['baseline_core']:.0f} % -> "
              f"{doc['ratio']:.1f}x; published >= {doc['sent_per_s']:.0f} msg/s (target 6144)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
