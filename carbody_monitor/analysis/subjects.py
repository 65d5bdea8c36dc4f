"""What a monitor watches: a car of the vehicle model, or machines without one.

The :class:`~carbody_monitor.analysis.monitor.Monitor` runs the same epochs, line tests, detectors and
report for both; what differs is here:

- :class:`CarSubject`: the items of the catalogue fitted to the car, their rotor frequencies from the vehicle
  configuration, the car's modes (peak labels), the unbalance estimate through the model's FRF, the mount
  of the monitored item, and which sensors see an item (the equipment sensor sees its own item only);
- :class:`MachineSubject` (a machine file, :mod:`carbody_monitor.analysis.machine`): items read on their own
  sensor, no model (no g·m, no modes, no mount), growth on the ω²-normalised amplitude, every item order
  tracked (:mod:`carbody_monitor.analysis.orders`).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.catalogue import Catalogue, Watched
from carbody_monitor.analysis.detectors import ItemJudge
from carbody_monitor.analysis.items import ItemWatch
from carbody_monitor.analysis.lines import item_sensors
from carbody_monitor.analysis.machine import MachineConfig, MachineItem
from carbody_monitor.analysis.modes import Mode, car_modes
from carbody_monitor.analysis.mount import MountTracker
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.spectrum import WelchParams
from carbody_monitor.analysis.unbalance import Influence, UnbalanceEstimator
from carbody_monitor.contract import EQUIPMENT, FLOOR, ITEM_SENSORS
from carbody_monitor.model.bearing import BearingSpec
from carbody_monitor.model.vehicle import VehicleConfig

Array = NDArray[np.float64]
MOUNT_REFIT_SEGMENTS = 16  #: new segment pairs between two fits of the mount (about 32 s at 4 s segments, 50 %)


class Subject(Protocol):
    """What the monitor needs to know of what it watches."""

    kind: str  # "car" or "machine"
    name: str  # the car of the vehicle configuration, or the machine's name
    monitored: str  # the item carrying the equipment sensor ('' for machines)
    watched: tuple[Watched, ...]
    order_tolerance_hz: float
    estimator: UnbalanceEstimator | None
    normalise_growth: bool  # growth judged on the amplitude normalised by ω² (no model to say what ω does)

    def modes(self, resolution_hz: float, f_max_hz: float) -> list[Mode]: ...

    def sensors_of(self, item: str, channels: Any) -> tuple[str, ...]: ...

    def own_sensor(self, item: str) -> str | None: ...

    def mount(self, p: AnalysisParams, f: Array, welch: WelchParams) -> MountTracker | None: ...

    def item_watch(self, w: Watched, p: AnalysisParams) -> ItemWatch: ...

    def channels(self, p: AnalysisParams) -> tuple[str, ...]: ...

    def bearings(self) -> dict[str, tuple[str, BearingSpec]]: ...


class CarSubject:
    """A car of the vehicle model (see the module doc)."""

    kind = "car"
    normalise_growth = False

    def __init__(
        self,
        vehicle: VehicleConfig,
        catalogue: Catalogue,
        calibration: dict[tuple[str, str], Influence] | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.name = vehicle.car
        self.monitored = vehicle.monitored
        self.watched = catalogue.watch(vehicle)
        self.order_tolerance_hz = catalogue.order_tolerance_hz
        self.estimator: UnbalanceEstimator | None = UnbalanceEstimator(vehicle, calibration)

    def modes(self, resolution_hz: float, f_max_hz: float) -> list[Mode]:
        return car_modes(self.vehicle, resolution_hz, f_max_hz)

    def sensors_of(self, item: str, channels: Any) -> tuple[str, ...]:
        return item_sensors(item, self.monitored, channels)

    def own_sensor(self, item: str) -> str | None:
        return EQUIPMENT if item == self.monitored else None

    def channels(self, p: AnalysisParams) -> tuple[str, ...]:
        return p.channels

    def bearings(self) -> dict[str, tuple[str, BearingSpec]]:
        """Item → (its own sensor, its bearing) for the watched items with a bearing geometry: the monitored
        item on the equipment sensor (the floor is too far from a bearing's kHz impacts)."""
        out = {}
        for w in self.watched:
            e = next((q for q in self.vehicle.equipment if q.name == w.name), None)
            if e is not None and e.bearing is not None and w.name == self.monitored:
                out[w.name] = (EQUIPMENT, e.bearing)
        return out

    def mount(self, p: AnalysisParams, f: Array, welch: WelchParams) -> MountTracker | None:
        mon = self.vehicle.monitored_item
        if mon.rigid or FLOOR not in p.channels or EQUIPMENT not in p.channels:
            return None
        tol = self.vehicle.tolerances
        return MountTracker(
            f, p.mount_averages, welch.hop, welch.span_samples, mon.mount_frequency, mon.xi_mount,
            0.5 * math.hypot(tol.mount_stiffness_rel, tol.equipment_mass_rel), p.mount_baseline_s,
            p.mount_change, p.mount_broken, MOUNT_REFIT_SEGMENTS,
        )

    def item_watch(self, w: Watched, p: AnalysisParams) -> ItemWatch:
        return ItemWatch(w.name, w.f_nominal, ItemJudge(p, self.sensors_of(w.name, ITEM_SENSORS)))

    def update_mount(self, mount: MountTracker, epoch: int, t_s: float, measured_hz: float) -> None:
        """Identify the monitored item's mount at data time ``t_s`` (away from the rotor lines, nominal and the
        ``measured_hz`` 1x); a confident identification replaces the configured mount in the estimate."""
        mon = self.vehicle.monitored_item
        lines = [h * w.f_nominal for w in self.watched for h in (1, 2, 3)]
        if math.isfinite(measured_hz):
            lines += [h * measured_hz for h in (1, 2, 3)]
        fit = mount.update(epoch, t_s, lines)
        if fit is not None and fit.frequency_rel_std < 0.05 and self.estimator is not None:
            k = mon.mass_kg * (2 * math.pi * fit.frequency_hz) ** 2
            self.estimator.use_mount(mon.name, k, 2 * fit.frequency_rel_std)


class MachineSubject:
    """Machines of a machine file (see the module doc)."""

    kind = "machine"
    normalise_growth = True
    monitored = ""
    estimator: UnbalanceEstimator | None = None

    def __init__(self, machine: MachineConfig, p: AnalysisParams) -> None:
        self.machine = machine
        self.name = machine.machine
        res = p.resolution_hz
        self.order_tolerance_hz = max(2 * res, 0.5)

        def tolerance(it: MachineItem) -> float:
            """A nominal speed: its drift band; only a search band: none of its own (peaks are labelled once the
            order track or a reference placed the 1x, never for being somewhere in a wide band)."""
            lo, hi = it.band(p.drift_fraction, res)
            return 0.5 * (hi - lo) if it.nominal_hz is not None else self.order_tolerance_hz

        self.watched = tuple(Watched(n, it.centre_hz, tolerance(it), it.harmonics) for n, it in machine.items.items())

    def modes(self, resolution_hz: float, f_max_hz: float) -> list[Mode]:
        return []

    def sensors_of(self, item: str, channels: Any) -> tuple[str, ...]:
        s = self.machine.items[item].sensor
        return (s,) if s in set(channels) else ()

    def own_sensor(self, item: str) -> str | None:
        return self.machine.items[item].sensor

    def channels(self, p: AnalysisParams) -> tuple[str, ...]:
        return self.machine.sensors

    def bearings(self) -> dict[str, tuple[str, BearingSpec]]:
        return {n: (it.sensor, it.bearing) for n, it in self.machine.items.items() if it.bearing is not None}

    def mount(self, p: AnalysisParams, f: Array, welch: WelchParams) -> MountTracker | None:
        return None

    def item_watch(self, w: Watched, p: AnalysisParams) -> ItemWatch:
        from carbody_monitor.analysis.machine_items import MachineItemWatch

        it = self.machine.items[w.name]
        return MachineItemWatch(w.name, w.f_nominal, ItemJudge(p, (it.sensor,), binned=()), item=it)
