"""Field-style datasets written straight from the simulation engine, faster than real time, deterministic per seed.

The bag holds exactly what a recording of ``sim_node`` holds — the same engine makes the blocks,
the speed samples and the truth records at the same rates: ``/accel/floor``, ``/accel/center``,
``/accel/equipment`` (block or imu), ``/accel/stream_info``, ``/vehicle/speed`` and ``/sim/truth``,
stamped from ``start_ns``. ``custom_data`` holds the sample rate, the format, the scenario, the seed
and the vehicle configuration used (YAML).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from carbody_monitor import contract
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import CHANNELS, CustomKey
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.sim.engine import Block, SimEngine
from carbody_monitor.sim.params import SimParams
from carbody_monitor.wire.diagnostics import identity_of, stream_statuses, truth_statuses
from carbody_monitor.wire.messages import block_cdr, diagnostics_cdr, float64_cdr, imu_cdr, rotor_cdr
from carbody_monitor.wire.qos import SPEED_QOS, STREAM_INFO_QOS, TRUTH_QOS, accel_qos

START_NS = 1_700_000_000_000_000_000  # a fixed epoch: the same seed gives the same bag, byte for byte


def _ns(start_ns: int, t_s: float) -> int:
    return start_ns + round(t_s * 1e9)


def write_dataset(
    name: str,
    out: str | Path,
    duration_s: float | None = None,
    params: SimParams | None = None,
    *,
    seed: int | None = None,
    base: VehicleConfig | None = None,
    compression: str = "zstd",
    start_ns: int = START_NS,
    declared: VehicleConfig | None = None,
    custom_extra: dict[str, str] | None = None,
    progress: bool = True,
    flush_period_s: float = 0.0,
) -> Path:
    """Write the scenario ``name`` as a bag folder ``out``; returns its path.

    ``params`` are the simulator's settings (sample rate, block size, format, seed, noise, rates);
    its ``scenario`` and ``scenario_duration_s`` are set from ``name`` and ``duration_s``, its
    ``seed`` from ``seed`` when given. ``declared`` is the vehicle configuration stored in the bag when it
    is not the one the data come from (a real car the analysis knows only nominally); ``custom_extra``
    adds ``custom_data`` entries (car, train, operating hours). Chunks are closed by size as ``ros2 bag record``
    closes them; ``flush_period_s`` also closes one every so much message time (s), as the recorder does (a bag
    as a recording killed on a car leaves it).
    """
    p = dataclasses.replace(params or SimParams(), scenario=name, scenario_duration_s=duration_s or 0.0)
    if seed is not None:
        p = dataclasses.replace(p, seed=seed)
    eng = SimEngine(p, base)
    assert eng.scenario is not None
    cfg = eng.vehicle
    dur = eng.scenario.duration_s
    extra = dict(custom_extra or {})
    identity = identity_of(declared or cfg, extra.get(CustomKey.CAR, "") or p.car_id, extra.get(CustomKey.TRAIN, ""))
    custom = {
        CustomKey.SAMPLE_RATE_HZ: f"{p.sample_rate_hz:g}",
        CustomKey.FORMAT: p.format,
        CustomKey.BLOCK_SIZE: str(p.block_size),
        CustomKey.SCENARIO: name,
        CustomKey.SEED: str(p.seed),
        **identity.custom_data(),
        CustomKey.RATE_SOURCE: "stream_info",
        **extra,
    }
    with BagWriter(out, compression=compression, custom_data=custom, flush_period_s=flush_period_s) as w:
        topics = _Topics(w, p.format, cfg.monitored)
        info = [*stream_statuses(eng.stream_info(start_ns)), identity.status()]
        w.write(topics.info, start_ns, diagnostics_cdr(start_ns * 1e-9, info), 1)
        last_pct = -1
        for blk in eng.blocks(dur):
            _write_block(w, topics, blk, p, start_ns, cfg.monitored)
            pct = int(100 * blk.t_end / dur)
            if progress and pct // 10 != last_pct // 10:
                print(f"dataset {name}: {min(pct, 100)} %", file=sys.stderr, flush=True)
                last_pct = pct
    return Path(out)


class _Topics:
    """The dataset's topics, declared in the bag with the publishers' QoS of the live simulator."""

    def __init__(self, w: BagWriter, fmt: str, monitored: str) -> None:
        msgtype = contract.IMU if fmt == "imu" else contract.BLOCK
        self.accel = {c: "/" + contract.accel_topic(c) for c in CHANNELS}
        self.speed, self.truth, self.info = (
            "/" + t for t in (contract.SPEED_TOPIC, contract.TRUTH_TOPIC, contract.STREAM_INFO_TOPIC)
        )
        self.rotor = "/" + contract.rotor_topic(monitored)
        for topic in self.accel.values():
            w.add_topic(topic, msgtype, [accel_qos(fmt)])
        w.add_topic(self.info, contract.DIAG, [STREAM_INFO_QOS])
        w.add_topic(self.speed, contract.FLOAT64, [SPEED_QOS])
        w.add_topic(self.truth, contract.DIAG, [TRUTH_QOS])
        w.add_topic(self.rotor, contract.FLOAT64_ARRAY, [SPEED_QOS])


def _write_block(w: BagWriter, topics: _Topics, blk: Block, p: SimParams, start_ns: int, monitored: str) -> None:
    """One block of the engine as the live simulator publishes it: accelerometers, speed, rotor, truth."""
    end_ns = _ns(start_ns, blk.t_end)
    if p.format == "block":
        for ch, topic in topics.accel.items():
            w.write(topic, end_ns, block_cdr(blk.channels[ch]), blk.index + 1)
    else:
        for i, ti in enumerate(blk.sample_times(p.sample_rate_hz).tolist()):
            ns = _ns(start_ns, ti)
            for ch, topic in topics.accel.items():
                z = float(blk.channels[ch][i]) + p.gravity_ms2
                w.write(topic, ns, imu_cdr(start_ns * 1e-9 + ti, z, contract.frame_id(ch, p.frame_prefix)))
    for t, v in blk.speeds:
        w.write(topics.speed, _ns(start_ns, t), float64_cdr(v))
    if blk.rotor is not None:
        ref = rotor_cdr(start_ns * 1e-9 + blk.t_start, blk.rotor[0], blk.rotor[1])
        w.write(topics.rotor, end_ns, ref, blk.index + 1)
    if blk.truth is not None:
        st = truth_statuses(blk.truth, blk.speed_kmh, blk.t_end, monitored)
        w.write(topics.truth, end_ns, diagnostics_cdr(start_ns * 1e-9 + blk.t_end, st))
