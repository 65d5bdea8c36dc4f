"""Equipment catalogue and the attribution of spectral peaks to rotating items.

The catalogue names the items of the vehicle configuration to watch, with a search tolerance and
the harmonics to look for; an item's rotating frequency is defined once, in the vehicle
configuration (:meth:`Catalogue.watch` binds the two).
1× peaks are matched first (nearest nominal frequency within tolerance); the harmonics of an
item whose 1× was found are then looked for at ``h × measured 1×`` within ``order_tolerance_hz``
(order tracking), otherwise at ``h × nominal`` within ``h × tolerance``. Peaks matching nothing
are reported as ``unknown`` (car-body modes, other machines).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

from carbody_monitor.analysis.peaks import Peak
from carbody_monitor.errors import ConfigError
from carbody_monitor.kept import built_once
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.paths import config_path
from carbody_monitor.schema import build, load_yaml, param

UNKNOWN = "unknown"


@dataclasses.dataclass(frozen=True)
class CatalogueItem:
    """A rotating item the monitor watches, by the name it has in the vehicle configuration."""

    name: str = param(doc="item of the vehicle configuration (its rotor frequency, mass and mount are there)")
    tolerance_hz: float = param(1.0, unit="Hz", gt=0, le=50, doc="1x search half-width")
    harmonics: tuple[int, ...] = param(default_factory=lambda: (1, 2), ge=1, le=20, doc="orders to watch")
    description: str = param("", doc="free text")

    def __post_init__(self) -> None:
        if 1 not in self.harmonics:
            raise ValueError(f"{self.name}: harmonics must include 1")


@dataclasses.dataclass(frozen=True)
class Watched:
    """A catalogue item bound to the fitted car: its rotor frequency comes from the vehicle configuration."""

    name: str
    f_nominal: float  # Hz
    tolerance_hz: float
    harmonics: tuple[int, ...]


@dataclasses.dataclass(frozen=True)
class Catalogue:
    """The catalogue file: items and the harmonic (order-tracking) tolerance."""

    items: tuple[CatalogueItem, ...] = param(default_factory=tuple)
    order_tolerance_hz: float = param(0.5, unit="Hz", gt=0, le=10, doc="harmonic search half-width around h x 1x")
    source: str = param("<catalogue>", doc="file the catalogue came from")

    def __post_init__(self) -> None:
        names = [i.name for i in self.items]
        if len(set(names)) != len(names):
            raise ValueError("catalogue item names must be unique")

    def item(self, name: str) -> CatalogueItem | None:
        return next((i for i in self.items if i.name == name), None)

    def watch(self, vehicle: VehicleConfig) -> tuple[Watched, ...]:
        """The catalogue items fitted to the vehicle's car, with their rotor frequencies.

        Raises
        ------
        ConfigError
            For a catalogue name that no car of the vehicle configuration has, or an item that
            does not rotate.
        """
        known = {e.name: e for items in vehicle.cars.values() for e in items}
        fitted = {e.name: e for e in vehicle.equipment}
        out = []
        for k, it in enumerate(self.items):
            if it.name not in known:
                raise ConfigError(
                    f"{self.source}: items[{k}].name = {it.name!r} is not an item of {vehicle.source} "
                    f"(items: {', '.join(sorted(known)) or 'none'})"
                )
            e = fitted.get(it.name)
            if e is None:
                continue  # defined, but not fitted to this car
            f = e.rotor_frequency
            if f is None:
                raise ConfigError(
                    f"{self.source}: items[{k}].name = {it.name!r} does not rotate in {vehicle.source} "
                    "(give it rotor_hz or rotor_rpm)"
                )
            out.append(Watched(it.name, f, it.tolerance_hz, it.harmonics))
        return tuple(out)


def load_catalogue(path: str | Path | None = None) -> Catalogue:
    """Load ``config/catalogue.yaml`` (or ``path``), validated."""
    p = Path(path) if path is not None else config_path("catalogue.yaml")

    def make() -> Catalogue:
        data = dict(load_yaml(p))
        data["source"] = str(p)
        return build(Catalogue, data, source=str(p))

    return built_once((Catalogue, str(p)), p, make)  # the one built before while the file is unchanged


@dataclasses.dataclass(frozen=True)
class Attributed:
    """A peak with its source: an item name and harmonic order, or ``unknown`` with order 0."""

    peak: Peak
    source: str
    harmonic: int


def attribute(
    peaks: Sequence[Peak],
    items: Sequence[Watched],
    order_tolerance_hz: float = 0.5,
    reference_hz: dict[str, float] | None = None,
) -> list[Attributed]:
    """Attribute each peak to an item's harmonic, or to ``unknown``; order of ``peaks`` kept.

    ``reference_hz`` holds the rotor frequency of items it is known for from better evidence (the item's own
    sensor, a rotor-speed topic): their 1× is then the peak within ``order_tolerance_hz`` of it, not the
    strongest bump of the nominal window (which on the floor is often the track response beside it).
    """
    taken: dict[int, Attributed] = {}
    first: dict[str, float] = {}
    ref = reference_hz or {}
    # 1×: each item takes the strongest peak within tolerance (the nearest on a tie)
    for item in items:
        centre, tol = (ref[item.name], order_tolerance_hz) if item.name in ref else (item.f_nominal, item.tolerance_hz)
        cands = [(i, p) for i, p in enumerate(peaks) if i not in taken and abs(p.frequency_hz - centre) <= tol]
        if cands:
            i, p = max(cands, key=lambda ip: (ip[1].amplitude, -abs(ip[1].frequency_hz - centre)))
            taken[i] = Attributed(p, item.name, 1)
            first[item.name] = p.frequency_hz
    # harmonics: order tracking on the measured 1×, else nominal
    for item in items:
        for h in item.harmonics:
            if h == 1:
                continue
            if item.name in first:
                centre, tol = h * first[item.name], order_tolerance_hz
            else:
                centre, tol = h * item.f_nominal, h * item.tolerance_hz
            cands = [(i, p) for i, p in enumerate(peaks) if i not in taken and abs(p.frequency_hz - centre) <= tol]
            if cands:
                i, p = min(cands, key=lambda ip: abs(ip[1].frequency_hz - centre))
                taken[i] = Attributed(p, item.name, h)
    return [taken.get(i, Attributed(p, UNKNOWN, 0)) for i, p in enumerate(peaks)]
