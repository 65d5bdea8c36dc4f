"""Benchmark near the floor: ``analyze`` of a per-sample Imu bag and of a block bag against the floor baseline.

Both sides run as whole processes (start-up included), on the same bags in the same run, CPU time measured
(``resource.getrusage`` of the children):

- **ours**: ``carbody-monitor analyze BAG --json``;
- **baseline**: a Python process that iterates the same file's messages with the ``mcap`` library's reader
  (``make_reader(...).iter_messages``, the CRCs checked as ours are), takes the accelerometer value of each
  message at its byte offset (Imu: ``linear_acceleration.z``; block: the float32 samples) and runs one
  ``scipy.signal.welch`` per channel over the whole record with the monitor's segment length: the least any
  reader in Python does to get a PSD out of the bag.

The bags are written once into ``--cache`` (``dataset constant-300``, chunked as ``ros2 bag record`` chunks:
768 KiB; ``--imu-s`` seconds of 3 × 2048 Hz
Imu per sample, ``--block-s`` of 256-sample blocks — the issue's case — and of 2048-sample blocks, what
``dataset`` and ``sim_node`` write by default) and kept for later runs. Targets (issue 27): Imu ≤ 0.1×,
256-sample blocks ≤ 0.5× (2048-sample blocks: reported, the baseline reading 8× fewer messages too).

Each side runs ``--repeat`` times on each bag (default 3), alternating, and its best counts, as in the other
benchmarks: single runs of the same code on the hour of 256-sample blocks read 0.33, 0.40, 0.49 and 0.57 on
2026-12-25 within an hour (analyze 1.7–3.5 s of CPU, the baseline 5.2–6.2 s).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

from carbody_monitor.bag.mcap_writer import ROSBAG2_CHUNK_SIZE

BASELINE = r"""
import sys, numpy as np
from mcap.reader import make_reader
from scipy.signal import welch
kind, path, block = sys.argv[1], sys.argv[2], int(sys.argv[3])
off = None
vals = {}
with open(path, "rb") as f:
    for schema, channel, message in make_reader(f, validate_crcs=True).iter_messages():
        if not channel.topic.startswith("/accel/") or channel.topic.endswith("stream_info"):
            continue
        d = message.data
        if kind == "imu":
            if off is None:
                fl = int.from_bytes(d[12:16], "little")
                off = 4 + ((8 + 4 + fl + 7) // 8) * 8 + 216
            vals.setdefault(channel.topic, []).append(np.frombuffer(d, "<f8", 1, off)[0])
        else:
            n = int.from_bytes(d[-4 * block - 4:-4 * block], "little")
            vals.setdefault(channel.topic, []).append(np.frombuffer(d, "<f4", n, len(d) - 4 * n))
for topic, v in vals.items():
    x = np.asarray(v, float) if kind == "imu" else np.concatenate(v).astype(float)
    welch(x, 2048.0, nperseg=8192, noverlap=4096)
print(sum(len(v) for v in vals.values()))
"""


def cpu(cmd: list[str]) -> float:
    """CPU seconds (user + system) of a child process run to its end."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} ...: exit {res.returncode}: {res.stderr[-500:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def bag(cache: Path, fmt: str, seconds: float, block: int) -> Path:
    name = f"floor_{fmt}_{seconds:g}s" if fmt == "imu" else f"floor_{fmt}{block}_{seconds:g}s"
    out = cache / f"{name}_c{ROSBAG2_CHUNK_SIZE // 1024}k"  # bags written with other chunks are not reused
    if not (out / "metadata.yaml").is_file():
        print(f"writing {out} ...", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "carbody_monitor.cli", "dataset", "constant-300", "--format", fmt,
                        "--block-size", str(block), "--duration", f"{seconds:g}", "--out", str(out)],
                       check=True, capture_output=True)
    return out


#: (name, format, block size, target): the issue's per-sample Imu and 256-sample block bags, and blocks of what
#: ``dataset`` and ``sim_node`` write by default (2048 samples, 1 s)
CASES = (("imu", "imu", 1, "<= 0.1x"), ("block", "block", 256, "<= 0.5x"), ("block2048", "block", 2048, "-"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--imu-s", type=float, default=600.0)
    ap.add_argument("--block-s", type=float, default=3600.0)
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "carbody_bench_floor"))
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each side on each bag, alternating; the best of each")
    a = ap.parse_args()
    cache = Path(a.cache)
    cache.mkdir(parents=True, exist_ok=True)
    doc: dict[str, float] = {}
    for name, fmt, block, _target in CASES:
        seconds = a.imu_s if fmt == "imu" else a.block_s
        path = bag(cache, fmt, seconds, block)
        mcap_file = next(path.glob("*.mcap"))
        print(f"{name}: analyze and baseline ...", file=sys.stderr, flush=True)
        runs: dict[str, list[float]] = {"ours": [], "base": []}
        for _ in range(max(a.repeat, 1)):  # alternating, each side's best: this machine's speed drifts by tens of %
            runs["ours"].append(cpu([sys.executable, "-m", "carbody_monitor.cli", "analyze", str(path), "--json"]))
            runs["base"].append(cpu([sys.executable, "-c", BASELINE, fmt, str(mcap_file), str(block)]))
        ours, base = min(runs["ours"]), min(runs["base"])
        doc[f"{name}_ours_s"] = ours
        doc[f"{name}_baseline_s"] = base
        doc[f"{name}_ratio"] = ours / base
        doc[f"{name}_ours_s_per_hour"] = ours * 3600.0 / seconds
    if a.json:
        print(json.dumps(doc))
        return 0
    print(f"{'bag':<40} | {'ours CPU s':>10} | {'baseline s':>10} | ratio | target")
    for name, fmt, block, target in CASES:
        seconds = a.imu_s if fmt == "imu" else a.block_s
        what = "Imu per sample" if fmt == "imu" else f"{block}-sample blocks"
        label = f"{what} {seconds:g} s ({doc[name + '_ours_s_per_hour']:.1f} s/h)"
        print(f"{label:<40} | {doc[name + '_ours_s']:>10.1f} | {doc[name + '_baseline_s']:>10.1f} | "
              f"{doc[name + '_ratio']:.2f}x | {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
