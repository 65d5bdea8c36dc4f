"""Unbalance estimate from a measured 1× amplitude through the vertical model's FRF.

For an item of unbalance ``U`` (kg·m) turning at ``Ω``, the 1× force is ``U·Ω²`` and the
acceleration amplitude at a sensor is ``A = |H(Ω)|·U·Ω²``, with ``H`` the FRF from the item's
force to that sensor's acceleration. Hence ``U = A / (|H(Ω)|·Ω²)``; reported in g·m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from carbody_monitor.model.assembly import Output, assemble, carbody, equipment
from carbody_monitor.model.frf import force_frf
from carbody_monitor.model.parameters import VehicleConfig


@dataclasses.dataclass(frozen=True)
class UnbalanceEstimate:
    """Unbalance estimate (g·m) with its standard uncertainty from the PSD statistics."""

    unbalance_gm: float
    std_gm: float
    sensor: str  # "equipment" or "floor"
    frequency_hz: float


class UnbalanceEstimator:
    """|H(Ω)| of each fitted item to the equipment sensor (its own) and the floor sensor.

    Parameters
    ----------
    vehicle : VehicleConfig
        The car as fitted; ``monitored`` carries the equipment accelerometer and the floor
        sensor is above it.
    """

    def __init__(self, vehicle: VehicleConfig) -> None:
        self.vehicle = vehicle
        self.model = assemble(vehicle.vehicle, vehicle.equipment)
        self.x_floor = vehicle.monitored_item.x_m
        self._cache: dict[tuple[str, str, float], float] = {}

    def knows(self, item: str) -> bool:
        return any(e.name == item for e in self.vehicle.equipment)

    def _output(self, item: str, sensor: str) -> Output:
        if sensor == "equipment":
            return equipment(item)
        return carbody(self.x_floor)

    def gain(self, item: str, sensor: str, f_hz: float) -> float:
        """|H(f)| from the item's force to the sensor's acceleration, (m/s²)/N."""
        key = (item, sensor, round(f_hz, 4))
        if key not in self._cache:
            h = force_frf(self.model, [self._output(item, sensor)], item, [f_hz])[0, 0]
            self._cache[key] = float(np.abs(h))
        return self._cache[key]

    def estimate(self, item: str, sensor: str, f_hz: float, amplitude: float, rel_std: float) -> UnbalanceEstimate:
        """Unbalance from a 1× peak amplitude (m/s², 0-pk) at ``f_hz`` measured by ``sensor``."""
        omega2 = (2 * math.pi * f_hz) ** 2
        g = self.gain(item, sensor, f_hz)
        u_gm = amplitude / (g * omega2) * 1e3 if g > 0 else math.nan
        return UnbalanceEstimate(u_gm, abs(u_gm) * rel_std, sensor, f_hz)
