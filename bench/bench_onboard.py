"""Benchmark of the onboard set as it runs on a car: CPU of each process with 3 × 2048 Hz per-sample Imu in.

``launch/onboard.launch.py``'s nodes — ``analysis_node`` (ingest and the 1× analysis) and ``recorder_node`` in
event mode (its ring of the last ``pre_trigger_s`` and the bags it writes) — run on ``config/onboard.yaml`` as
the launch file starts them by default: both in one process (``onboard_set``, each Imu topic taken once for
both); measured too as two processes (``one_process:=false``) and with a live-view server (``foxglove_port``).
The accelerometer "drivers" are ``player_node`` replaying a ``dataset constant-300 --format imu`` bag (one
``sensor_msgs/Imu`` per sample, 3 × 2048 Hz, with the speed and rotor topics) at its recorded timing. After a
warm-up, CPU (user + system, from /proc) is read for each process over ``--seconds`` of wall time. The bearing
channel (an envelope on a 12 kHz equipment sensor) is measured by ``bench_bearing.py``, whose CPU seconds per
10 minutes of data are printed here as a share of one core.

Target (issue 27): analysis + recorder ≤ 20 % of one core in total. The player is reported beside it: it stands
for the drivers and is not part of the onboard set. The baseline, run the same way: the floor of the rclpy
wiring itself as two consumers would have it — two processes, each a node with a raw subscription to the three
Imu topics on rclpy's events executor whose callback does nothing; the ratio is the onboard total over that.
Also measured, the take floor: one process with the onboard set's three subscriptions (raw, best effort, its batched
depth), emptied by take every take period in a plain loop with nothing done — what receiving the messages costs
in Python at all (the middleware's threads and one take a message). The onboard total less it is the set's own
work; the floor itself is outside what the set can change.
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
from typing import Any

from carbody_monitor.bag.mcap_writer import ROSBAG2_CHUNK_SIZE

os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 50))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def imu_bag(cache: Path, seconds: float) -> Path:
    out = cache / f"onboard_imu_{seconds:g}s_c{ROSBAG2_CHUNK_SIZE // 1024}k"
    if not (out / "metadata.yaml").is_file():
        print(f"writing {out} ...", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "carbody_monitor.cli", "dataset", "constant-300", "--format", "imu",
                        "--duration", f"{seconds:g}", "--out", str(out)], check=True, capture_output=True)
    return out


def node(exe: str, log: Path, *params: str) -> subprocess.Popen[bytes]:
    """``exe`` on config/onboard.yaml; ``params`` as "node:name:=value" (a bare -p does not override the file's
    /**/<node> section: rcl's order)."""
    cmd = [str(BIN / exe), "--ros-args", "--params-file", str(ROOT / "config" / "onboard.yaml")]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=open(log, "wb"))  # the child keeps it open


FLOOR_SUBSCRIBER = """
import sys, rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu
rclpy.init()
node = rclpy.create_node(sys.argv[1])
for ch in ("floor", "center", "equipment"):
    node.create_subscription(Imu, "accel/" + ch, lambda data: None, qos_profile_sensor_data, raw=True)
ex = EventsExecutor()
ex.add_node(node)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.2)
except KeyboardInterrupt:
    pass
"""


#: the least a Python process does to have the messages at all: the onboard set's subscriptions (raw, best effort
#: as the drivers offer, its batched depth) emptied by take every take period, with no executor and nothing done
TAKER = """
import sys, time, rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from carbody_monitor.nodes.adaptive import BATCHED_DEPTH, TAKE_PERIOD_S
rclpy.init()
node = rclpy.create_node(sys.argv[1])
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=BATCHED_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)
subs = [node.create_subscription(Imu, "accel/" + ch, lambda data: None, qos, raw=True)
        for ch in ("floor", "center", "equipment")]
try:
    while True:
        time.sleep(TAKE_PERIOD_S)
        for s in subs:
            with s.handle:
                while s.handle.take_message(s.msg_type, True) is not None:
                    pass
except KeyboardInterrupt:
    pass
"""


def floor_node(name: str, log: Path, script: str = FLOOR_SUBSCRIBER) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", script, name], stdout=subprocess.DEVNULL,
                            stderr=open(log, "wb"))


def onboard_processes(variant: str, work: Path) -> dict[str, subprocess.Popen[bytes]]:
    """The processes of a variant: the onboard set in one process (``onboard_set``, as the launch file starts it),
    in two, with the live view, or the baseline's two do-nothing subscribers."""
    archive = f"recorder_node:archive:={work / 'archive'}"
    if variant == "baseline":
        return {"floor_a": floor_node("floor_a", work / "floor_a.log"),
                "floor_b": floor_node("floor_b", work / "floor_b.log")}
    if variant == "take floor":
        return {"taker": floor_node("taker", work / "taker.log", TAKER)}
    if variant == "two processes":
        return {"analysis_node": node("analysis_node", work / "analysis_node.log"),
                "recorder_node": node("recorder_node", work / "recorder_node.log", archive)}
    live = ("analysis_node:foxglove_port:=18765",) if variant == "with live view" else ()
    return {"onboard_set": node("onboard_set", work / "onboard_set.log", archive, *live)}


def trial(bag: Path, work: Path, seconds: float, warmup: float, variant: str) -> dict[str, Any]:
    """CPU % of one core per process of ``variant`` and of the player standing for the drivers; the bags opened."""
    shutil.rmtree(work / "archive", ignore_errors=True)
    procs = onboard_processes(variant, work)
    time.sleep(3.0)  # the subscribers up before the drivers start
    procs["player (drivers)"] = subprocess.Popen(
        [str(BIN / "player_node"), "--ros-args", "-p", f"bag:={bag}", "-p", "start_delay_s:=2.0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(warmup)
        for name, p in procs.items():
            if p.poll() is not None:
                log = work / f"{name}.log"
                tail = log.read_text(errors="replace")[-3000:] if log.is_file() else ""
                raise SystemExit(f"{name} ended during the warm-up (exit {p.returncode}): {tail}")
        c0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        t0 = time.monotonic()
        time.sleep(seconds)
        c1 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        wall = time.monotonic() - t0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    doc: dict[str, Any] = {n: 100.0 * (c1[n] - c0[n]) / wall for n in procs}
    doc["total"] = sum(v for n, v in doc.items() if n != "player (drivers)")
    # the bags the recorder opened and why: the dataset's alarm at ~27 s; one at the drivers' start would be false
    logs = "".join(p.read_text(errors="replace") for p in work.glob("*.log"))
    doc["bags"] = [line.split("]: ", 1)[-1] for line in logs.splitlines() if " bag " in line and "opened" in line]
    return doc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=40.0, help="measured wall time per variant (s)")
    ap.add_argument("--warmup", type=float, default=45.0,
                    help="s before measuring: the rate fit, the first PSDs, and the alarm the dataset raises at ~27 s "
                         "(its bag written from the ring then: a one-off; measured after, it keeps writing)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "carbody_bench_onboard"))
    a = ap.parse_args()
    cache = Path(a.cache)
    cache.mkdir(parents=True, exist_ok=True)
    bag = imu_bag(cache, a.warmup + a.seconds + 30.0)
    doc: dict[str, dict[str, Any]] = {}
    for variant in ("onboard", "two processes", "with live view", "baseline", "take floor"):
        print(f"{variant} ...", file=sys.stderr, flush=True)
        with tempfile.TemporaryDirectory() as work:
            doc[variant] = trial(bag, Path(work), a.seconds, a.warmup, variant)
    be = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_bearing.py"), "--json"], capture_output=True,
                        text=True)
    if be.returncode == 0:
        b = json.loads(be.stdout.strip().splitlines()[-1])
        doc["bearing channel"] = {"share_of_core": b["core_share_percent"], "rate_hz": b["rate_hz"]}
    for variant in ("onboard", "two processes", "with live view"):
        doc[variant]["vs_baseline"] = doc[variant]["total"] / doc["baseline"]["total"]
    doc["onboard"]["above_take_floor"] = doc["onboard"]["total"] - doc["take floor"]["total"]
    if a.json:
        print(json.dumps(doc))
        return 0
    print("CPU, % of one core, 3 x 2048 Hz per-sample Imu in (target: total <= 20 %)")
    print("onboard: onboard_set, both nodes in one process (launch/onboard.launch.py's default)")
    print("baseline: two processes whose raw Imu subscriptions (events executor) do nothing")
    print("take floor: one process taking the three Imu topics every take period (no executor), doing nothing")
    print(f"{'variant':<16} | {'per process':<42} | total | player (drivers) | total / baseline")
    for variant, d in doc.items():
        if variant == "bearing channel":
            print(f"bearing channel (bench_bearing, {d['rate_hz']:g} Hz equipment sensor): "
                  f"{d['share_of_core']:.1f} % of one core")
            continue
        per = ", ".join(f"{n} {v:.1f}" for n, v in d.items()
                        if n not in ("total", "vs_baseline", "player (drivers)", "bags", "above_take_floor"))
        ratio = f"{d['vs_baseline']:.2f}" if "vs_baseline" in d else ("1.00" if variant == "baseline" else "")
        print(f"{variant:<16} | {per:<42} | {d['total']:>5.1f} | {d['player (drivers)']:>16.1f} | {ratio}")
        for line in d.get("bags", []):
            print(f"    {line}")
    print(f"the onboard set above the take floor (its own work: decoding, analysis, ring, bags, executor): "
          f"{doc['onboard']['above_take_floor']:.1f} % of one core; the floor alone is "
          f"{doc['take floor']['total'] / 20.0:.0%} of the 20 % target")
    return 0


if __name__ == "__main__":
    sys.exit(main())
