"""Simulated accelerometer channels of one car, and the named scenarios of the field tests.

:class:`CarSimulation` wraps the exact :class:`~carbody_monitor.model.synthesis.Synthesizer`
with the three sensor channels of the wire contract (``floor`` above the monitored item,
``center`` at x = 0, ``equipment`` on the monitored item) and accelerometer noise (white noise
of a given density plus a small DC offset per sensor, seeded). The simulator node, the dataset
writer and the benchmarks all use it.

:class:`Scenario` holds a speed profile and the monitored item's unbalance profile as
piecewise-linear functions of simulated time.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.errors import ConfigError
from carbody_monitor.model.assembly import Output, assemble, carbody, equipment
from carbody_monitor.model.parameters import GM_TO_KGM, VehicleConfig
from carbody_monitor.model.synthesis import Synthesizer
from carbody_monitor.model.track import realise

Array = NDArray[np.float64]
KMH = 1 / 3.6
CHANNELS = ("floor", "center", "equipment")


@dataclasses.dataclass(frozen=True)
class SensorNoise:
    """Accelerometer noise: white density (m/s²/√Hz) and a DC offset (m/s²)."""

    density: float = 2e-4
    offset: float = 0.0


class CarSimulation:
    """Streams the three accelerometer channels of one car.

    Parameters
    ----------
    vehicle : VehicleConfig
        The car as fitted; ``monitored`` carries the equipment sensor.
    fs : float
        Sample rate, Hz.
    seed : int
        Seed of the track realisation and of the sensor noise.
    speed_kmh : float
        Initial speed.
    noise : dict, optional
        channel → :class:`SensorNoise` (default: 2e-4 m/s²/√Hz, offsets of a few mm/s²).
    track_points : int
        Grid points of the periodic track realisation (period = points × λ_min/16).
    """

    def __init__(
        self,
        vehicle: VehicleConfig,
        fs: float,
        seed: int,
        speed_kmh: float = 0.0,
        noise: dict[str, SensorNoise] | None = None,
        track_points: int = 1 << 22,
    ) -> None:
        self.vehicle = vehicle
        self.fs = float(fs)
        mon = vehicle.monitored_item
        self.outputs: dict[str, Output] = {
            "floor": carbody(mon.x_m),
            "center": carbody(0.0),
            "equipment": equipment(mon.name),
        }
        self.model = assemble(vehicle.vehicle, vehicle.equipment)
        profile = realise(vehicle.track, seed=seed, n_points=track_points)
        self.synth = Synthesizer(self.model, list(self.outputs.values()), self.fs, profile, speed_mps=speed_kmh * KMH)
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0xACCE1]))
        default_offsets = {"floor": 0.004, "center": -0.003, "equipment": 0.006}
        self.noise = noise or {c: SensorNoise(2e-4, default_offsets[c]) for c in CHANNELS}

    @property
    def time(self) -> float:
        """Simulated time of the next sample, s."""
        return self.synth.time

    @property
    def speed_kmh(self) -> float:
        return self.synth.speed * 3.6

    def set_speed_kmh(self, v: float) -> None:
        self.synth.set_speed(v * KMH)

    def set_unbalance_gm(self, item: str, gm: float) -> None:
        self.synth.set_unbalance(item, gm * GM_TO_KGM)

    def set_rotor_hz(self, item: str, f_hz: float) -> None:
        self.synth.set_rotor_frequency(item, f_hz)

    def step(self, n: int) -> dict[str, Array]:
        """The next ``n`` samples of each channel, m/s² (gravity not included)."""
        y = self.synth.step(n)
        out = {}
        for i, ch in enumerate(self.outputs):
            nz = self.noise.get(ch, SensorNoise(0.0, 0.0))
            sigma = nz.density * math.sqrt(self.fs / 2)
            out[ch] = y[i] + nz.offset + (sigma * self.rng.standard_normal(n) if sigma > 0 else 0.0)
        return out

    def truth(self) -> dict[str, dict[str, float]]:
        """True state of every item: unbalance (g·m) and rotor frequency (Hz), at the next sample."""
        return {
            name: {"unbalance_gm": r.unbalance / GM_TO_KGM, "rotor_hz": r.f_hz} for name, r in self.synth.rotors.items()
        }


def _interp(points: tuple[tuple[float, float], ...], t: float) -> float:
    ts = [p[0] for p in points]
    vs = [p[1] for p in points]
    return float(np.interp(t, ts, vs))


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A named run: car, monitored item, speed and unbalance profiles (piecewise linear in time)."""

    name: str
    description: str
    car: str
    monitored: str
    duration_s: float
    speed_points: tuple[tuple[float, float], ...]  # (t s, km/h)
    unbalance_points: tuple[tuple[float, float], ...] = ()  # (t s, g·m) of the monitored item; () = config
    unbalance_overrides: tuple[tuple[str, float], ...] = ()  # (item, g·m) fixed for the run
    mount_k_n_per_m: float | None = None  # monitored item's mount stiffness override

    def speed_kmh(self, t: float) -> float:
        return _interp(self.speed_points, t)

    def unbalance_gm(self, t: float) -> float | None:
        return _interp(self.unbalance_points, t) if self.unbalance_points else None

    def scaled(self, duration_s: float) -> Scenario:
        """The same scenario stretched or shrunk in time to ``duration_s``."""
        k = duration_s / self.duration_s
        return dataclasses.replace(
            self,
            duration_s=duration_s,
            speed_points=tuple((t * k, v) for t, v in self.speed_points),
            unbalance_points=tuple((t * k, u) for t, u in self.unbalance_points),
        )

    def vehicle(self, base: VehicleConfig) -> VehicleConfig:
        """The vehicle configuration this scenario runs on."""
        cfg = base.with_car(self.car, self.monitored)
        items = []
        for e in cfg.equipment:
            changes: dict[str, Any] = {}
            for name, gm in self.unbalance_overrides:
                if name == e.name:
                    changes["unbalance_gm"] = gm
            if e.name == self.monitored:
                if self.mount_k_n_per_m is not None:
                    changes["k_mount_n_per_m"] = self.mount_k_n_per_m
                if self.unbalance_points:
                    changes["unbalance_gm"] = self.unbalance_points[0][1]
            items.append(e.with_(**changes) if changes else e)
        return cfg.with_equipment(tuple(items))


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "parked-before-cleaning",
            "field test 1: parked, all equipment running, transformer fan blades dirty",
            "field_test_1",
            "transformer_fan",
            60.0,
            ((0.0, 0.0),),
        ),
        Scenario(
            "parked-after-cleaning",
            "field test 1: parked, all equipment running, after cleaning the fan blades",
            "field_test_1",
            "transformer_fan",
            60.0,
            ((0.0, 0.0),),
            unbalance_overrides=(("transformer_fan", 3.0), ("ventilator", 2.0)),
        ),
        Scenario(
            "validation-initial",
            "field test 2: 980 kg ventilating device at 300 km/h on its initial 12.3 Hz mount",
            "validation",
            "ventilator_980",
            60.0,
            ((0.0, 300.0),),
            mount_k_n_per_m=5.853e6,
        ),
        Scenario(
            "validation-final",
            "field test 2: 980 kg ventilating device at 300 km/h on the optimised 7.1 Hz mount",
            "validation",
            "ventilator_980",
            60.0,
            ((0.0, 300.0),),
            mount_k_n_per_m=1.951e6,
        ),
        Scenario(
            "constant-300",
            "cruise at 300 km/h, monitored unbalance as configured",
            "validation",
            "ventilator_980",
            600.0,
            ((0.0, 300.0),),
        ),
        Scenario(
            "unbalance-growth",
            "300 km/h; the ventilator's unbalance holds 4 g*m, then grows to 12 g*m",
            "validation",
            "ventilator_980",
            600.0,
            ((0.0, 300.0),),
            unbalance_points=((0.0, 4.0), (240.0, 4.0), (600.0, 12.0)),
        ),
        Scenario(
            "demo-growth",
            "in service at 300 km/h with all equipment running; the ventilator's unbalance grows 4 -> 14 g*m",
            "in_service",
            "ventilator_980",
            900.0,
            ((0.0, 300.0),),
            unbalance_points=((0.0, 4.0), (240.0, 4.0), (900.0, 14.0)),
        ),
        Scenario(
            "speed-run",
            "accelerate 0 -> 350 km/h, cruise, brake to a stop",
            "validation",
            "ventilator_980",
            600.0,
            ((0.0, 0.0), (180.0, 350.0), (420.0, 350.0), (600.0, 0.0)),
        ),
        Scenario(
            "parked",
            "parked with the equipment running",
            "validation",
            "ventilator_980",
            60.0,
            ((0.0, 0.0),),
        ),
    )
}


def scenario(name: str) -> Scenario:
    """The scenario called ``name``."""
    if name not in SCENARIOS:
        raise ConfigError(f"scenario = {name!r} is unknown (allowed: {', '.join(SCENARIOS)})")
    return SCENARIOS[name]


def run_blocks(
    sc: Scenario, base: VehicleConfig, fs: float, block: int, seed: int, duration_s: float | None = None
) -> Any:
    """Generate ``(t_start, channels, speed_kmh, truth)`` block by block for a scenario."""
    cfg = sc.vehicle(base)
    dur = sc.duration_s if duration_s is None else duration_s
    sim = CarSimulation(cfg, fs, seed, speed_kmh=sc.speed_kmh(0.0))
    n_total = round(dur * fs)
    done = 0
    while done < n_total:
        n = min(block, n_total - done)
        t0 = done / fs
        t1 = (done + n) / fs
        sim.set_speed_kmh(sc.speed_kmh(t1))
        u = sc.unbalance_gm(t1)
        if u is not None:
            sim.set_unbalance_gm(cfg.monitored, u)
        truth = sim.truth()
        speed = sim.speed_kmh
        yield t0, sim.step(n), speed, truth
        done += n
