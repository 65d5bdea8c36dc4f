"""Field-style datasets written straight from the model, faster than real time, deterministic per seed.

The bag has the topics and formats of a live recording of ``sim_node``: ``/accel/floor``,
``/accel/center``, ``/accel/equipment`` (block or imu), ``/vehicle/speed`` at 10 Hz and
``/sim/truth`` at 1 Hz, stamped from ``start_ns``; ``custom_data`` holds the sample rate, the
format, the scenario, the seed and the vehicle configuration used (YAML).
"""

from __future__ import annotations

import sys
from pathlib import Path

from carbody_monitor.bag.messages import BLOCK, DIAG, FLOAT64, IMU, block_cdr, float64_cdr, imu_cdr, truth_cdr
from carbody_monitor.bag.qos import Qos
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.model.parameters import VehicleConfig, load_vehicle_config, vehicle_config_to_yaml
from carbody_monitor.model.scenarios import CHANNELS, run_blocks, scenario

START_NS = 1_700_000_000_000_000_000  # a fixed epoch: the same seed gives the same bag, byte for byte


def write_dataset(
    name: str,
    out: str | Path,
    duration_s: float | None = None,
    seed: int = 1,
    fs: float = 2048.0,
    block: int = 256,
    fmt: str = "block",
    base: VehicleConfig | None = None,
    compression: str = "zstd",
    start_ns: int = START_NS,
) -> Path:
    """Write the scenario ``name`` as a bag folder ``out``; returns its path."""
    sc = scenario(name)
    base = base or load_vehicle_config()
    cfg = sc.vehicle(base)
    dur = sc.duration_s if duration_s is None else duration_s
    if duration_s is not None and sc.duration_s != duration_s:
        sc = sc.scaled(duration_s)
    custom = {
        "carbody_monitor.sample_rate_hz": f"{fs:g}",
        "carbody_monitor.format": fmt,
        "carbody_monitor.block_size": str(block),
        "carbody_monitor.scenario": name,
        "carbody_monitor.seed": str(seed),
        "carbody_monitor.monitored": cfg.monitored,
        "carbody_monitor.vehicle_config": vehicle_config_to_yaml(cfg),
    }
    accel_qos = [Qos(depth=100)] if fmt == "block" else [Qos(depth=5, reliability="best_effort")]
    with BagWriter(out, compression=compression, custom_data=custom) as w:
        for ch in CHANNELS:
            w.add_topic(f"/accel/{ch}", BLOCK if fmt == "block" else IMU, accel_qos)
        w.add_topic("/vehicle/speed", FLOAT64, [Qos(depth=10)])
        w.add_topic("/sim/truth", DIAG, [Qos(depth=10)])
        next_speed = next_truth = 0.0
        last_pct = -1
        for t0, chans, speed_kmh, truth in run_blocks(sc, base, fs, block, seed, dur):
            n = next(iter(chans.values())).size
            t_end = t0 + n / fs
            if fmt == "block":
                ns = start_ns + round(t_end * 1e9)
                for ch in CHANNELS:
                    w.write(f"/accel/{ch}", ns, block_cdr(chans[ch]))
            else:
                for i in range(n):
                    ti = t0 + i / fs
                    ns = start_ns + round(ti * 1e9)
                    for ch in CHANNELS:
                        w.write(
                            f"/accel/{ch}", ns, imu_cdr(start_ns * 1e-9 + ti, chans[ch][i] + 9.80665, f"{ch}_accel")
                        )
            while next_speed <= t_end:
                w.write("/vehicle/speed", start_ns + round(t_end * 1e9), float64_cdr(speed_kmh / 3.6))
                next_speed += 0.1
            if t0 >= next_truth:
                w.write("/sim/truth", start_ns + round(t0 * 1e9), truth_cdr(t0, truth, speed_kmh, cfg.monitored))
                next_truth += 1.0
            pct = int(100 * t_end / dur)
            if pct // 10 != last_pct // 10:
                print(f"dataset {name}: {pct} %", file=sys.stderr, flush=True)
                last_pct = pct
    return Path(out)
