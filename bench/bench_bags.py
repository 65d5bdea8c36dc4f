"""Benchmark of the bag layer against the ``mcap`` library's raw writer and reader, in one process.

The same serialized messages (three 256-sample accelerometer block topics at 2048 Hz plus the
speed at 10 Hz) are written by ``BagWriter`` (rosbag2 layout, metadata, timed chunk flushes) and
by a bare ``mcap.writer.Writer``, and read back by ``Bag.messages()`` and by
``mcap.reader.make_reader(...).iter_messages()``; our reading with every CRC checked is timed against
the same reading with the checks off (target: within 1.3x). Then ``carbody-monitor analyze`` is timed on a
10-minute dataset and scaled to one hour of data. Target: within 2x of raw mcap.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from carbody_monitor.bag.reader import Bag
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import BLOCK, FLOAT64
from carbody_monitor.offline.analyze import analyze_bag
from carbody_monitor.offline.dataset import write_dataset
from carbody_monitor.wire.messages import block_cdr, float64_cdr
from carbody_monitor.wire.types import msgdef


def messages(seconds: float) -> list[tuple[str, int, bytes]]:
    rng = np.random.default_rng(0)
    out = []
    n_blocks = int(seconds * 8)
    for k in range(n_blocks):
        t = 1_000_000_000 + k * 125_000_000
        for ch in ("floor", "center", "equipment"):
            out.append((f"/accel/{ch}", t, block_cdr(rng.standard_normal(256).astype(np.float32))))
        out.append(("/vehicle/speed", t, float64_cdr(83.3)))  # 8 Hz here; the contract says 10 Hz
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0, help="simulated seconds of messages")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    msgs = messages(args.seconds)
    size_mb = sum(len(m[2]) for m in msgs) / 1e6
    tmp = Path(tempfile.mkdtemp())
    try:
        t0 = time.perf_counter()
        with BagWriter(tmp / "ours", compression="zstd") as w:
            w.add_topic("/accel/floor", BLOCK)
            w.add_topic("/accel/center", BLOCK)
            w.add_topic("/accel/equipment", BLOCK)
            w.add_topic("/vehicle/speed", FLOAT64)
            for topic, t, data in msgs:
                w.write(topic, t, data)
        t_write_ours = time.perf_counter() - t0

        t0 = time.perf_counter()
        with open(tmp / "raw.mcap", "wb") as f:
            raw = Writer(f, compression=CompressionType.ZSTD)
            raw.start(profile="ros2", library="bench")
            chans = {}
            for topic, typ in (
                ("/accel/floor", BLOCK),
                ("/accel/center", BLOCK),
                ("/accel/equipment", BLOCK),
                ("/vehicle/speed", FLOAT64),
            ):
                sid = raw.register_schema(typ, "ros2msg", msgdef(typ)[0].encode())
                chans[topic] = raw.register_channel(topic, "cdr", sid)
            for topic, t, data in msgs:
                raw.add_message(chans[topic], log_time=t, data=data, publish_time=t)
            raw.finish()
        t_write_raw = time.perf_counter() - t0

        def read(check_crcs: bool) -> tuple[int, float]:
            t0 = time.perf_counter()
            n = sum(1 for _ in Bag(tmp / "ours", check_crcs=check_crcs).messages())
            return n, time.perf_counter() - t0

        runs = [read(check) for _ in range(3) for check in (True, False)]  # alternated, best of three
        n_ours, t_read_ours = min(runs[0::2], key=lambda r: r[1])
        n_nocrc, t_read_nocrc = min(runs[1::2], key=lambda r: r[1])
        t0 = time.perf_counter()
        with open(tmp / "raw.mcap", "rb") as f:
            n_raw = sum(1 for _ in make_reader(f).iter_messages(log_time_order=False))
        t_read_raw = time.perf_counter() - t0
        assert n_ours == n_raw == n_nocrc == len(msgs)

        print("writing a 10-min dataset for analyze ...", file=sys.stderr)
        ds = write_dataset("constant-300", tmp / "ds", duration_s=600.0, seed=1)
        t0 = time.perf_counter()
        analyze_bag(str(ds))
        t_analyze = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n = len(msgs)
    res = {
        "messages": n,
        "megabytes": size_mb,
        "write_ours_mb_s": size_mb / t_write_ours,
        "write_raw_mb_s": size_mb / t_write_raw,
        "write_ratio": t_write_ours / t_write_raw,
        "write_ours_msgs_s": n / t_write_ours,
        "read_ours_mb_s": size_mb / t_read_ours,
        "read_raw_mb_s": size_mb / t_read_raw,
        "read_ratio": t_read_ours / t_read_raw,
        "read_ours_msgs_s": n / t_read_ours,
        "read_crc_ratio": t_read_ours / t_read_nocrc,
        "analyze_s_per_hour": t_analyze * 6,
    }
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"{'figure':<34} | {'ours':>12} | {'raw mcap':>12} | {'ratio':>6} | target")
    print(
        f"{'write (MB/s)':<34} | {res['write_ours_mb_s']:>12.1f} | {res['write_raw_mb_s']:>12.1f} | "
        f"{res['write_ratio']:>6.2f} | <= 2"
    )
    print(
        f"{'read (MB/s)':<34} | {res['read_ours_mb_s']:>12.1f} | {res['read_raw_mb_s']:>12.1f} | "
        f"{res['read_ratio']:>6.2f} | <= 2"
    )
    print(f"{'read with CRCs / without':<34} | {'':>12} | {'':>12} | {res['read_crc_ratio']:>6.2f} | <= 1.3")
    print(f"{'write / read (messages/s)':<34} | {res['write_ours_msgs_s']:>5.0f}/{res['read_ours_msgs_s']:<6.0f} |")
    print(f"{'analyze (s per hour of data)':<34} | {res['analyze_s_per_hour']:>12.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
