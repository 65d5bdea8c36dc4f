"""Benchmark: player_node's replay timing — how close each message is published to its recorded offset.

Plays a 20 s dataset bag and subscribes to it: the publish time (the DDS source timestamp) of each message
against its recorded log time, up to the constant start offset of the replay. Baseline: the bag's own
recorded timing. Target: median error under 1 ms. A timing figure of this machine, so a benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test" / "helpers"))
os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from rclpy.qos import QoSProfile  # noqa: E402
from rosutil import Probe, start, stop  # noqa: E402
from std_msgs.msg import Float32MultiArray  # noqa: E402

from carbody_monitor.bag.reader import open_bag  # noqa: E402
from carbody_monitor.offline.dataset import write_dataset  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = write_dataset("validation-initial", Path(tmp) / "vi", duration_s=20.0, seed=8, progress=False)
        recorded = [m.log_time_ns for m in open_bag(bag).messages(["/accel/floor"])]
        with Probe() as probe:
            got: list[int] = []
            probe.node.create_subscription(
                Float32MultiArray, "/car05/accel/floor", lambda m, info: got.append(info["source_timestamp"]),
                QoSProfile(depth=1000),
            )
            proc = start("player_node", f"bag:={bag}", "prefix:=/car05", "topics:=[/accel/floor]")
            try:
                probe.spin_until(lambda: len(got) >= len(recorded), 120.0)
                proc.wait(timeout=60)
            finally:
                stop(proc)
    offset_ms = (np.array(got[: len(recorded)], dtype=np.int64) - np.array(recorded, dtype=np.int64)) * 1e-6
    err_ms = np.abs(offset_ms - np.median(offset_ms))
    res = {"messages": len(got), "recorded": len(recorded), "median_error_ms": float(statistics.median(err_ms)),
           "p99_error_ms": float(np.percentile(err_ms, 99))}
    if args.json:
        print(json.dumps(res))
    else:
        print(f"player: {res['messages']}/{res['recorded']} messages, publish-time error median "
              f"{res['median_error_ms']:.3f} ms, p99 {res['p99_error_ms']:.3f} ms (target: median < 1 ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
