"""The named scenarios of the field tests.

:class:`Scenario` holds a speed profile and the monitored item's unbalance profile as
piecewise-linear functions of simulated time; the simulation engine
(:mod:`carbody_monitor.sim.engine`) runs them.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from carbody_monitor.errors import ConfigError
from carbody_monitor.model.bearing import BearingSpec
from carbody_monitor.model.vehicle import VehicleConfig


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
    bearing: BearingSpec | None = None  # the monitored item's bearing (its geometry in the run's vehicle)
    bearing_defect: str = ""  # outer_race, inner_race, rolling_element, cage: a defect in it
    bearing_points: tuple[tuple[float, float], ...] = ()  # (t s, m/s² per impact) of the defect

    def speed_kmh(self, t: float) -> float:
        return _interp(self.speed_points, t)

    def unbalance_gm(self, t: float) -> float | None:
        return _interp(self.unbalance_points, t) if self.unbalance_points else None

    def bearing_ms2(self, t: float) -> float:
        """The defect's impact amplitude at ``t`` (m/s²; 0 before it appears)."""
        return max(_interp(self.bearing_points, t), 0.0) if self.bearing_points else 0.0

    def scaled(self, duration_s: float) -> Scenario:
        """The same scenario stretched or shrunk in time to ``duration_s``."""
        k = duration_s / self.duration_s
        return dataclasses.replace(
            self,
            duration_s=duration_s,
            speed_points=tuple((t * k, v) for t, v in self.speed_points),
            unbalance_points=tuple((t * k, u) for t, u in self.unbalance_points),
            bearing_points=tuple((t * k, a) for t, a in self.bearing_points),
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
                if self.bearing is not None:
                    changes["bearing"] = self.bearing
            items.append(e.with_(**changes) if changes else e)
        return cfg.with_equipment(tuple(items))


#: The ventilator's fan bearing in the bearing scenario: a deep-groove ball bearing of the 6310 size
#: (8 balls of 22.2 mm on a 77.5 mm pitch circle).
VENTILATOR_BEARING = BearingSpec(elements=8, element_diameter_m=0.0222, pitch_diameter_m=0.0775)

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
        Scenario(
            "bearing-defect-growth",
            "the 980 kg ventilator at 300 km/h: an outer-race defect of its fan bearing appears at 120 s and grows "
            "(record at 10-25 kHz: dataset --sample-rate 12000)",
            "validation",
            "ventilator_980",
            600.0,
            ((0.0, 300.0),),
            bearing=VENTILATOR_BEARING,
            bearing_defect="outer_race",
            bearing_points=((0.0, 0.0), (120.0, 0.0), (120.01, 0.3), (600.0, 3.0)),
        ),
    )
}


def scenario(name: str) -> Scenario:
    """The scenario called ``name``."""
    if name not in SCENARIOS:
        raise ConfigError(f"scenario = {name!r} is unknown (allowed: {', '.join(SCENARIOS)})")
    return SCENARIOS[name]
