"""The simulator's engine: scenario or manual control over a :class:`CarSimulation` (no rclpy).

Block ``k`` holds samples ``k·N … (k+1)·N−1``; time is simulated time from the start, s.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.model.parameters import VehicleConfig, load_vehicle_config
from carbody_monitor.model.scenarios import CHANNELS, CarSimulation, Scenario, SensorNoise, scenario
from sim_node.params import SimParams

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Block:
    index: int
    t_start: float  # s of simulated time
    channels: dict[str, Array]  # m/s², without gravity
    speed_kmh: float  # at the block end
    truth: dict[str, dict[str, float]]


def vehicle_for(p: SimParams) -> tuple[VehicleConfig, Scenario | None]:
    """The vehicle configuration and scenario the parameters select."""
    base = load_vehicle_config(p.vehicle_config or None)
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


class SimEngine:
    """Produces contiguous blocks; live parameter changes take effect at the next block."""

    def __init__(self, p: SimParams) -> None:
        self.p = p
        self.vehicle, self.scenario = vehicle_for(p)
        noise = {
            c: SensorNoise(p.noise_density, p.dc_offsets_ms2[i] if i < len(p.dc_offsets_ms2) else 0.0)
            for i, c in enumerate(CHANNELS)
        }
        v0 = self.scenario.speed_kmh(0.0) if self.scenario else p.speed_kmh
        self.sim = CarSimulation(self.vehicle, p.sample_rate_hz, p.seed, v0, noise, p.track_points)
        self.k = 0
        self.manual_speed = self.scenario is None
        self.manual_unbalance = self.scenario is None or not self.scenario.unbalance_points
        self.u_ref = self.vehicle.monitored_item.unbalance_gm  # g·m at t_ref
        self.t_ref = 0.0
        self.growth = p.growth_gm_per_h

    @property
    def block_seconds(self) -> float:
        return self.p.block_size / self.p.sample_rate_hz

    def apply(self, new: SimParams) -> None:
        """Apply live changes (speed, unbalance, growth, rotor frequency)."""
        old, t = self.p, self.k * self.block_seconds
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
        n = self.p.block_size
        t0 = self.k * self.block_seconds
        t1 = t0 + self.block_seconds
        self.sim.set_speed_kmh(self.speed_at(t1))
        if self.vehicle.monitored_item.rotor_frequency is not None:
            self.sim.set_unbalance_gm(self.vehicle.monitored, self.unbalance_at(t1))
        truth = self.sim.truth()
        chans = self.sim.step(n)
        blk = Block(self.k, t0, chans, self.sim.speed_kmh, truth)
        self.k += 1
        return blk


def imu_stamps(block: Block, fs: float, t_base: float) -> Array:
    """Sample times (s) of a block's samples: t_base + (k·N + i)/fs."""
    n = next(iter(block.channels.values())).size
    return t_base + (block.index * n + np.arange(n)) / fs  # type: ignore[no-any-return]
