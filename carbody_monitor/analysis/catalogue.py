"""Equipment catalogue and the attribution of spectral peaks to rotating items.

Each item has a nominal rotating frequency (or r/min), a tolerance and the harmonics to watch.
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
from carbody_monitor.paths import config_path
from carbody_monitor.schema import build, load_yaml, param

UNKNOWN = "unknown"


@dataclasses.dataclass(frozen=True)
class CatalogueItem:
    """A rotating item the monitor knows."""

    name: str = param(doc="identifier; equal to the vehicle config's item name to get an unbalance estimate")
    nominal_hz: float | None = param(None, unit="Hz", gt=0, le=1000, doc="nominal rotating frequency")
    nominal_rpm: float | None = param(None, unit="r/min", gt=0, le=60000, doc="nominal rotating speed")
    tolerance_hz: float = param(1.0, unit="Hz", gt=0, le=50, doc="1x search half-width")
    harmonics: tuple[int, ...] = param(default_factory=lambda: (1, 2), ge=1, le=20, doc="orders to watch")
    description: str = param("", doc="free text")

    def __post_init__(self) -> None:
        if (self.nominal_hz is None) == (self.nominal_rpm is None):
            raise ValueError(f"{self.name}: give exactly one of nominal_hz and nominal_rpm")
        if 1 not in self.harmonics:
            raise ValueError(f"{self.name}: harmonics must include 1")

    @property
    def f_nominal(self) -> float:
        if self.nominal_hz is not None:
            return self.nominal_hz
        assert self.nominal_rpm is not None
        return self.nominal_rpm / 60.0


@dataclasses.dataclass(frozen=True)
class Catalogue:
    """The catalogue file: items and the harmonic (order-tracking) tolerance."""

    items: tuple[CatalogueItem, ...] = param(default_factory=tuple)
    order_tolerance_hz: float = param(0.5, unit="Hz", gt=0, le=10, doc="harmonic search half-width around h x 1x")

    def __post_init__(self) -> None:
        names = [i.name for i in self.items]
        if len(set(names)) != len(names):
            raise ValueError("catalogue item names must be unique")

    def item(self, name: str) -> CatalogueItem | None:
        return next((i for i in self.items if i.name == name), None)


def load_catalogue(path: str | Path | None = None) -> Catalogue:
    """Load ``config/catalogue.yaml`` (or ``path``), validated."""
    p = Path(path) if path is not None else config_path("catalogue.yaml")
    return build(Catalogue, load_yaml(p), source=str(p))


@dataclasses.dataclass(frozen=True)
class Attributed:
    """A peak with its source: an item name and harmonic order, or ``unknown`` with order 0."""

    peak: Peak
    source: str
    harmonic: int


def attribute(peaks: Sequence[Peak], catalogue: Catalogue) -> list[Attributed]:
    """Attribute each peak to an item's harmonic, or to ``unknown``; order of ``peaks`` kept."""
    taken: dict[int, Attributed] = {}
    first: dict[str, float] = {}
    # 1×: each item takes the strongest peak within tolerance (the nearest on a tie)
    for item in catalogue.items:
        cands = [
            (i, p)
            for i, p in enumerate(peaks)
            if i not in taken and abs(p.frequency_hz - item.f_nominal) <= item.tolerance_hz
        ]
        if cands:
            i, p = max(cands, key=lambda ip: (ip[1].amplitude, -abs(ip[1].frequency_hz - item.f_nominal)))
            taken[i] = Attributed(p, item.name, 1)
            first[item.name] = p.frequency_hz
    # harmonics: order tracking on the measured 1×, else nominal
    for item in catalogue.items:
        for h in item.harmonics:
            if h == 1:
                continue
            if item.name in first:
                centre, tol = h * first[item.name], catalogue.order_tolerance_hz
            else:
                centre, tol = h * item.f_nominal, h * item.tolerance_hz
            cands = [(i, p) for i, p in enumerate(peaks) if i not in taken and abs(p.frequency_hz - centre) <= tol]
            if cands:
                i, p = min(cands, key=lambda ip: abs(ip[1].frequency_hz - centre))
                taken[i] = Attributed(p, item.name, h)
    return [taken.get(i, Attributed(p, UNKNOWN, 0)) for i, p in enumerate(peaks)]
