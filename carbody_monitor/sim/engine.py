"""The simulation engine: the block stream of one car, for ``sim_node`` and for ``dataset`` (no rclpy).

Block ``k`` holds samples ``k·N … (k+1)·N−1`` of every channel; times are simulated seconds
from the start. With each block the engine says which ``vehicle/speed`` samples and which
``sim/truth`` record fall due inside it, at the rates of :class:`SimParams`, so the live node and
the offline dataset writer publish exactly the same stream.

Speed, unbalance and rotor frequency move linearly across a block (the synthesiser ramps them
from their value at the block start to the target at its end), so the speed of a sample due
inside a block is interpolated on that same ramp and the truth is the state at the block end.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor import contract
from carbody_monitor.contract import CHANNELS, EQUIPMENT, StreamKey
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.scenarios import Scenario, scenario
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.sim.bearing_fault import BearingFault
from carbody_monitor.sim.car import CarSimulation, SensorNoise
from carbody_monitor.sim.params import SimParams

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Block:
    """One block of the stream."""

    index: int
    t_start: float  # s of simulated time, first sample
    t_end: float  # s, first sample of the next block
    channels: dict[str, Array]  # m/s², without gravity
    speed_kmh: float  # at the block end
    speeds: tuple[tuple[float, float], ...]  # (t s, m/s): vehicle/speed samples due in (t_start, t_end]
    truth: dict[str, dict[str, float]] | None  # item → {unbalance_gm, rotor_hz} at t_end, when due
    rotor: tuple[float, float] | None = None  # the monitored rotor at t_start: (frequency Hz, angle rad)

    def sample_times(self, fs: float) -> Array:
        """Times (s) of the block's samples."""
        n = next(iter(self.channels.values())).size
        return self.t_start + np.arange(n) / fs  # type: ignore[no-any-return]


def vehicle_for(p: SimParams, base: VehicleConfig | None = None) -> tuple[VehicleConfig, Scenario | None]:
    """The vehicle configuration and scenario the parameters select (``base``: instead of the file)."""
    base = base if base is not None else load_vehicle_config(p.vehicle_config or None)
    sc = scenario(p.scenario) if p.scenario else None
    if sc is not None and p.scenario_duration_s > 0:
        sc = sc.scaled(p.scenario_duration_s)
    cfg = sc.vehicle(base) if sc else base
    if p.car or p.monitored:
        cfg = cfg.with_car(p.car or cfg.car, p.monitored or None)
    mon = cfg.monitored_item
    changes: dict[str, Any] = {}
    if p.rotor_hz > 0:
        changes.update(rotor_hz=p.rotor_hz, rotor_rpm=None)
    if p.harmonic2_ratio >= 0:
        changes["harmonic2_ratio"] = p.harmonic2_ratio
    if p.unbalance_gm >= 0 and mon.rotor_frequency is not None:
        changes["unbalance_gm"] = p.unbalance_gm
    if changes:
        cfg = cfg.replace_item(mon.with_(**changes))
    if p.track_spectrum:
        cfg = dataclasses.replace(cfg, track=dataclasses.replace(cfg.track, spectrum=p.track_spectrum))
    return cfg, sc


def _due(t0: float, t1: float, rate: float) -> list[float]:
    """Times k/rate in (t0, t1] (k integer), plus t = 0 for the first block."""
    k0 = int(np.floor(t0 * rate + 1e-9)) + 1 if t0 > 0 else 0
    k1 = int(np.floor(t1 * rate + 1e-9))
    return [k / rate for k in range(k0, k1 + 1)]


class SimEngine:
    """Produces contiguous blocks; live parameter changes take effect at the next block.

    Parameters
    ----------
    p : SimParams
    base : VehicleConfig, optional
        Vehicle configuration to use instead of ``p.vehicle_config``.
    """

    def __init__(self, p: SimParams, base: VehicleConfig | None = None) -> None:
        self.p = p
        self.vehicle, self.scenario = vehicle_for(p, base)
        offsets = p.dc_offsets_ms2
        noise = {
            c: SensorNoise(p.noise_density, offsets[i] if i < len(offsets) else 0.0) for i, c in enumerate(CHANNELS)
        }
        v0 = self.scenario.speed_kmh(0.0) if self.scenario else p.speed_kmh
        self.sim = CarSimulation(self.vehicle, p.sample_rate_hz, p.seed, v0, noise, p.track_points)
        self.k = 0
        self.manual_speed = self.scenario is None
        self.manual_unbalance = self.scenario is None or not self.scenario.unbalance_points
        self.u_ref = self.vehicle.monitored_item.unbalance_gm  # g·m at t_ref
        self.t_ref = 0.0
        self.growth = p.growth_gm_per_h
        self.bearing = self._bearing_fault()

    def _bearing_fault(self) -> BearingFault | None:
        """The monitored item's bearing defect (SimParams' or the scenario's), when its bearing is declared."""
        defect = self.p.bearing_defect or (self.scenario.bearing_defect if self.scenario else "")
        item = self.vehicle.monitored_item
        if not defect or item.bearing is None or item.rotor_frequency is None:
            return None
        orders = item.bearing.defect_orders()
        shaft = item.rotor_frequency
        f = orders[defect] * shaft * (2.0 if defect == "rolling_element" else 1.0)
        mod = {"inner_race": shaft, "rolling_element": orders["cage"] * shaft}.get(defect, 0.0)
        resonance = min(self.p.bearing_resonance_hz, 0.4 * self.p.sample_rate_hz)
        return BearingFault(self.p.sample_rate_hz, f, mod, resonance, seed=self.p.seed + 7)

    def bearing_at(self, t: float) -> float:
        """The defect's impact amplitude at ``t`` (m/s²): the scenario's, else the parameter's."""
        if self.scenario is not None and self.scenario.bearing_points and not self.p.bearing_amplitude_ms2:
            return self.scenario.bearing_ms2(t)
        return self.p.bearing_amplitude_ms2

    @property
    def block_seconds(self) -> float:
        return self.p.block_size / self.p.sample_rate_hz

    @property
    def time(self) -> float:
        """Simulated time of the next block's first sample, s."""
        return self.k * self.block_seconds

    def apply(self, new: SimParams) -> None:
        """Apply live changes (speed, unbalance, growth, rotor frequency)."""
        old, t = self.p, self.time
        if new.speed_kmh != old.speed_kmh:
            self.manual_speed = True
        if new.unbalance_gm != old.unbalance_gm and new.unbalance_gm >= 0:
            self.manual_unbalance = True
            self.u_ref, self.t_ref = new.unbalance_gm, t
        if new.growth_gm_per_h != old.growth_gm_per_h:
            self.u_ref, self.t_ref = self.unbalance_at(t), t
            self.growth = new.growth_gm_per_h
            self.manual_unbalance = True
        if new.rotor_hz != old.rotor_hz and new.rotor_hz > 0:
            self.sim.set_rotor_hz(self.vehicle.monitored, new.rotor_hz)
        self.p = new

    def unbalance_at(self, t: float) -> float:
        if not self.manual_unbalance and self.scenario is not None:
            u = self.scenario.unbalance_gm(t)
            assert u is not None
            return u
        return max(self.u_ref + self.growth * (t - self.t_ref) / 3600.0, 0.0)

    def speed_at(self, t: float) -> float:
        if self.manual_speed or self.scenario is None:
            return self.p.speed_kmh
        return self.scenario.speed_kmh(t)

    def next_block(self) -> Block:
        """The next block, with the speed samples and the truth due inside it."""
        t0 = self.time
        t1 = t0 + self.block_seconds
        v_start = self.sim.speed_kmh
        self.sim.set_speed_kmh(self.speed_at(t1))
        if self.vehicle.monitored_item.rotor_frequency is not None:
            self.sim.set_unbalance_gm(self.vehicle.monitored, self.unbalance_at(t1))
        r = self.sim.synth.rotors.get(self.vehicle.monitored)
        rotor = (float(r.f_hz), float(r.angle)) if r is not None else None  # the angle of the first sample
        chans = self.sim.step(self.p.block_size)
        if self.bearing is not None:
            chans[EQUIPMENT] = chans[EQUIPMENT] + self.bearing.block(self.p.block_size, self.bearing_at(t0))
        v_end = self.sim.speed_kmh
        speeds = tuple(
            (t, (v_start + (v_end - v_start) * (t - t0) / (t1 - t0)) * contract.KMH)
            for t in _due(t0, t1, self.p.speed_rate_hz)
        )
        truth = self.sim.truth() if _due(t0, t1, self.p.truth_rate_hz) else None
        blk = Block(self.k, t0, t1, chans, v_end, speeds, truth, rotor)
        self.k += 1
        return blk

    def blocks(self, duration_s: float) -> Iterator[Block]:
        """Blocks until ``duration_s`` of simulated time is covered (the last one may run past it)."""
        while self.time < duration_s - 1e-12:
            yield self.next_block()

    def stream_info(self, start_time_ns: int, first_sequence: int = 1) -> dict[str, dict[str, str]]:
        """What the stream says of itself, per channel (the ``accel/stream_info`` key–values).

        ``start_time_ns`` is the time of the first sample of the first block, whose publication
        sequence number is ``first_sequence``: block with sequence ``s`` starts at
        ``start + (s − first)·N/fs``.
        """
        p = self.p
        common = {
            StreamKey.SAMPLE_RATE_HZ: f"{p.sample_rate_hz:.10g}",
            StreamKey.BLOCK_SIZE: str(p.block_size),
            StreamKey.FORMAT: p.format,
            StreamKey.START_TIME_NS: str(int(start_time_ns)),
            StreamKey.FIRST_SEQUENCE: str(int(first_sequence)),
            StreamKey.GRAVITY_MS2: f"{p.gravity_ms2:.10g}" if p.format == "imu" else "0",
        }
        return {c: {**common, StreamKey.FRAME_ID: contract.frame_id(c, p.frame_prefix)} for c in CHANNELS}
