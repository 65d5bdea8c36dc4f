"""The mismatch harness: data from a car that differs from the configuration the monitor is given.

A real car is known only within tolerances. :class:`Mismatch` says how the "true" car differs from the
configured one (first bending, the monitored item's mount stiffness and mass, sensor gains, sensor noise and
offsets, missing sensors); :class:`Profile` says what happens over time (speed, unbalance steps and ramps,
rotor drift, a mount stiffness change). :func:`synthesise` streams that car's sensor blocks;
:mod:`carbody_monitor.validation.robustness` feeds them to a monitor configured with the *nominal* car and
judges it against the truth.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator

import numpy as np

from carbody_monitor.contract import CENTER, CHANNELS, EQUIPMENT, FLOOR, KMH
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.sim.car import DEFAULT_OFFSETS_MS2, CarSimulation, SensorNoise

Array = np.ndarray


@dataclasses.dataclass(frozen=True)
class Mismatch:
    """How the true car differs from its configuration (relative changes; 0 = as configured)."""

    bending_rel: float = 0.0
    mount_stiffness_rel: float = 0.0
    mass_rel: float = 0.0
    gain_rel: tuple[float, float, float] = (0.0, 0.0, 0.0)  # floor, center, equipment sensitivities
    noise_density: float = 2e-4  # m/s²/√Hz
    offsets_ms2: tuple[float, float, float] = DEFAULT_OFFSETS_MS2
    channels: tuple[str, ...] = CHANNELS  # the sensors that exist (floor-only: no equipment)

    @staticmethod
    def issue_case() -> Mismatch:
        """The mismatch of a real car the robustness issue measured: bending −8 %, mount +15 %, mass −5 %,
        gains +3 %, noise 6e-4 m/s²/√Hz, DC offsets."""
        return Mismatch(-0.08, 0.15, -0.05, (0.03, 0.03, 0.03), 6e-4, (0.02, -0.015, 0.03))

    @staticmethod
    def draw(cfg: VehicleConfig, rng: np.random.Generator) -> Mismatch:
        """A car drawn within the configured tolerances (normal, 1σ = the tolerance)."""
        t = cfg.tolerances
        return Mismatch(
            float(rng.normal(0, t.first_bending_rel)),
            float(rng.normal(0, t.mount_stiffness_rel)),
            float(rng.normal(0, t.equipment_mass_rel)),
            tuple(float(g) for g in rng.normal(0, t.sensor_gain_rel, 3)),  # type: ignore[arg-type]
            4e-4,
            tuple(float(o) for o in rng.normal(0, 0.01, 3)),  # type: ignore[arg-type]
        )

    def floor_only(self) -> Mismatch:
        return dataclasses.replace(self, channels=tuple(c for c in self.channels if c != EQUIPMENT))


def true_car(cfg: VehicleConfig, m: Mismatch, stiffness_factor: float = 1.0) -> VehicleConfig:
    """The car the data come from: ``cfg`` with the mismatch applied to its monitored item and body."""
    e = cfg.monitored_item
    k = e.stiffness * (1 + m.mount_stiffness_rel) * stiffness_factor
    e2 = dataclasses.replace(e.with_(k_mount_n_per_m=k), mass_kg=e.mass_kg * (1 + m.mass_rel))
    out = cfg.replace_item(e2)
    if out.vehicle.f_1 is not None:
        body = dataclasses.replace(out.vehicle, f_1=out.vehicle.f_1 * (1 + m.bending_rel))
        out = dataclasses.replace(out, vehicle=body)
    return out


@dataclasses.dataclass(frozen=True)
class Profile:
    """What happens over time t (s): speed (km/h), the monitored item's unbalance (g·m) and rotor drift."""

    speed_kmh: Callable[[float], float] = lambda t: 300.0
    unbalance_gm: Callable[[float], float] = lambda t: 4.0
    rotor_rel: Callable[[float], float] = lambda t: 0.0  # relative change of the rotor frequency
    mount_change_at_s: float | None = None  # the mount stiffness changes at this time ...
    mount_change_rel: float = 0.0  # ... by this fraction (+0.2: hardening)


@dataclasses.dataclass(frozen=True)
class Block:
    t_end: float  # s, time of the end of the block
    samples: dict[str, Array]  # m/s², per existing channel
    speed_mps: float
    unbalance_gm: float  # the truth
    rotor_hz: float  # the truth


def synthesise(
    cfg: VehicleConfig,
    m: Mismatch,
    profile: Profile,
    duration_s: float,
    fs: float = 2048.0,
    block: int = 2048,
    seed: int = 1,
) -> Iterator[Block]:
    """Blocks of the true car's sensors (``cfg`` is the configured car; the mismatch makes the true one)."""
    item = cfg.monitored
    f0 = cfg.monitored_item.rotor_frequency or 0.0
    gains = dict(zip((FLOOR, CENTER, EQUIPMENT), m.gain_rel, strict=True))
    offsets = dict(zip((FLOOR, CENTER, EQUIPMENT), m.offsets_ms2, strict=True))
    noise = {c: SensorNoise(m.noise_density, offsets[c]) for c in CHANNELS}

    def make(factor: float, part: int) -> CarSimulation:
        return CarSimulation(true_car(cfg, m, factor), fs, seed + 7919 * part, profile.speed_kmh(0.0), noise, 1 << 20)

    sim = make(1.0, 0)
    changed = False
    t = 0.0
    n_blocks = int(duration_s * fs / block)
    for _ in range(n_blocks):
        if profile.mount_change_at_s is not None and not changed and t >= profile.mount_change_at_s:
            sim = make(1.0 + profile.mount_change_rel, 1)
            changed = True
        sim.set_speed_kmh(profile.speed_kmh(t))
        sim.set_unbalance_gm(item, profile.unbalance_gm(t))
        f_rot = f0 * (1 + profile.rotor_rel(t))
        sim.set_rotor_hz(item, f_rot)
        y = sim.step(block)
        t += block / fs
        samples = {c: y[c] * (1 + gains[c]) for c in m.channels}
        yield Block(t, samples, profile.speed_kmh(t) * KMH, profile.unbalance_gm(t), f_rot)
