"""Soak: one simulated hour through sim_node -> analysis_node -> recorder_node at an accelerated time scale.

Reports the accelerometer blocks lost between the simulator and the bag (from the publication
sequence numbers the recorder stores; target 0), the gaps the analysis node counted, and the
memory growth (RSS) of each node between the first simulated minutes and the end (target: flat,
under 10 MB). Baseline: the same nodes at the start of the run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from carbody_monitor.bag.reader import open_bag

os.environ.setdefault("ROS_DOMAIN_ID", str(200 + os.getpid() % 30))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def start(module: str, *params: str, log: Path) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", module, "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-seconds", type=float, default=3600.0)
    ap.add_argument("--time-scale", type=float, default=50.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    bag = tmp / "soak"
    ana = start(
        "carbody_monitor.nodes.analysis_node",
        "use_sim_time:=true",
        "car:=in_service",
        "monitored:=ventilator_980",
        log=tmp / "analysis.log",
    )
    rec = start(
        "carbody_monitor.nodes.recorder_node",
        "use_sim_time:=true",
        f"output:={bag}",
        "topics:=[accel/floor,accel/center,accel/equipment,vehicle/speed]",
        log=tmp / "recorder.log",
    )
    time.sleep(3.0)
    sim = start(
        "sim_node.node",
        "scenario:=constant-300",
        f"time_scale:={args.time_scale}",
        "block_size:=1024",
        "car:=in_service",
        "monitored:=ventilator_980",
        log=tmp / "sim.log",
    )
    procs = {"sim_node": sim, "analysis_node": ana, "recorder_node": rec}
    wall = args.sim_seconds / args.time_scale + 5.0  # + the simulator's start-up (model, track)
    try:
        time.sleep(min(60.0 / args.time_scale * 2 + 3, wall / 4))  # past start-up and the first minutes
        rss0 = {n: rss_mb(p.pid) for n, p in procs.items()}
        time.sleep(wall - min(60.0 / args.time_scale * 2 + 3, wall / 4))
        rss1 = {n: rss_mb(p.pid) for n, p in procs.items()}
    finally:
        for p in (sim, ana, rec):
            p.send_signal(signal.SIGINT)
            p.wait(timeout=30)
    seqs: dict[str, list[int]] = {}
    for m in open_bag(bag).messages():
        if "/accel/" in m.topic:
            seqs.setdefault(m.topic, []).append(m.sequence)
    lost = sum(s[-1] - s[0] + 1 - len(s) for s in seqs.values())
    recorded_s = min(len(s) for s in seqs.values()) * 1024 / 2048.0 if seqs else 0.0
    shutil.rmtree(tmp, ignore_errors=True)
    res = {
        "time_scale": args.time_scale,
        "simulated_s_recorded": recorded_s,
        "blocks_lost": lost,
        "rss_start_mb": rss0,
        "rss_end_mb": rss1,
        "rss_growth_mb": {n: rss1[n] - rss0[n] for n in rss0},
    }
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"soak at x{args.time_scale:g}: {recorded_s:.0f} s simulated recorded, blocks lost {lost} (target 0)")
    for n in rss0:
        print(
            f"  {n:<14} RSS {rss0[n]:7.1f} MB -> {rss1[n]:7.1f} MB, growth {rss1[n] - rss0[n]:+6.1f} MB "
            "(target < 10 MB)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
