"""Machines that are not the car: a motor on a test rig, a pump, a fan with a tachometer (``--machine FILE``).

A machine file names the rotating items to watch and where their speed comes from, without a structural
model::

    machine: cwru_rig                # its name in reports (the car's place)
    items:
      motor:
        sensor: equipment            # the channel role the item is read on
        rotor_rpm: 1797              # or rotor_hz; and/or rotor_topic / rotor_column for a reference
        harmonics: [1, 2, 3, 4]
        search_hz: [25.0, 35.0]      # where the 1x may be (default: nominal +/- drift_fraction)
        slew_hz_per_s: 2.0           # how fast the speed may change (order tracking)

Without a model there is no unbalance in g·m: the monitor reports per item the 1× (and harmonics)
frequency and amplitude in m/s², its trend, and growth alarms on the amplitude normalised by ω² to a
reference speed (a rotating unbalance's force grows with ω², so a speed change alone is no growth; the
reference is the nominal speed, else the first one measured).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from carbody_monitor import contract
from carbody_monitor.errors import ConfigError
from carbody_monitor.model.bearing import BearingSpec
from carbody_monitor.schema import build, load_yaml, param


@dataclasses.dataclass(frozen=True)
class MachineItem:
    """One rotating item of a machine file."""

    sensor: str = param(choices=contract.CHANNELS, doc="channel role the item is read on")
    rotor_hz: float | None = param(None, unit="Hz", gt=0, le=5000, doc="nominal rotor frequency")
    rotor_rpm: float | None = param(None, unit="r/min", gt=0, le=300000, doc="nominal rotor speed")
    rotor_topic: str = param("", doc="tachometer topic: rotor reference [t, f_hz, angle] or Float64 in Hz")
    rotor_column: str = param("", doc="logger column imported as the reference (read from rotor/<column>)")
    harmonics: tuple[int, ...] = param(default_factory=lambda: (1, 2, 3), ge=1, le=20, doc="orders to watch")
    search_hz: tuple[float, ...] = param(
        default_factory=tuple, gt=0, le=5000, min_items=0, max_items=2,
        doc="[low, high] band the 1x is searched in (default: nominal +/- drift_fraction)",
    )
    slew_hz_per_s: float = param(2.0, unit="Hz/s", gt=0, le=1000, doc="fastest change of the 1x (order tracking)")
    bearing: BearingSpec | None = param(None, doc="its rolling bearing: geometry or defect orders (envelope analysis)")
    description: str = param("", doc="free text")

    def __post_init__(self) -> None:
        if self.rotor_hz is not None and self.rotor_rpm is not None:
            raise ValueError(f"rotor_hz = {self.rotor_hz:g} and rotor_rpm = {self.rotor_rpm:g}: give one of them")
        if 1 not in self.harmonics:
            raise ValueError(f"harmonics = {list(self.harmonics)} must include 1")
        if self.search_hz and (len(self.search_hz) != 2 or self.search_hz[0] >= self.search_hz[1]):
            raise ValueError(f"search_hz = {list(self.search_hz)} must be [low, high] with low < high")
        if self.nominal_hz is None and not self.search_hz:
            raise ValueError("without rotor_hz or rotor_rpm, give search_hz: [low, high] where the 1x may be")
        if self.rotor_topic and self.rotor_column:
            raise ValueError("give rotor_topic or rotor_column, not both")

    @property
    def nominal_hz(self) -> float | None:
        """The nominal rotor frequency (Hz), None when only a band is given."""
        if self.rotor_hz is not None:
            return self.rotor_hz
        return self.rotor_rpm / 60.0 if self.rotor_rpm is not None else None

    @property
    def reference_topic(self) -> str:
        """The topic of the item's speed reference ('' when none): ``rotor_topic``, or the imported column's."""
        if self.rotor_topic:
            return self.rotor_topic
        return contract.rotor_topic(self.rotor_column) if self.rotor_column else ""

    def band(self, drift_fraction: float, resolution_hz: float) -> tuple[float, float]:
        """Where the 1× is searched (Hz)."""
        if self.search_hz:
            return self.search_hz[0], self.search_hz[1]
        f = self.nominal_hz
        assert f is not None
        half = max(drift_fraction * f, 2 * resolution_hz)
        return max(f - half, resolution_hz), f + half

    @property
    def centre_hz(self) -> float:
        """The nominal frequency, else the middle of the search band (what a message quotes)."""
        f = self.nominal_hz
        return f if f is not None else 0.5 * (self.search_hz[0] + self.search_hz[1])


@dataclasses.dataclass(frozen=True)
class MachineConfig:
    """A machine file: its name and its items."""

    machine: str = param("machine", doc="the machine's name in reports")
    items: dict[str, MachineItem] = param(default_factory=dict, doc="item name -> item")
    description: str = param("", doc="free text")
    source: str = param("<machine>", doc="file the machine came from")

    def __post_init__(self) -> None:
        if not self.items:
            raise ValueError("items: at least one item is needed")
        for name in self.items:
            if not name or "/" in name or any(c.isspace() for c in name):
                raise ValueError(f"items: {name!r} is not an item name (no spaces or '/')")

    @property
    def sensors(self) -> tuple[str, ...]:
        """The channel roles the items are read on, in contract order."""
        used = {i.sensor for i in self.items.values()}
        return tuple(c for c in contract.CHANNELS if c in used)


def load_machine(path: str | Path) -> MachineConfig:
    """Load a machine file, validated (a one-line :class:`ConfigError` naming the key, value and range)."""
    p = Path(path)
    data = dict(load_yaml(p))
    data["source"] = str(p)
    cfg = build(MachineConfig, data, source=str(p))
    if not all(math.isfinite(i.centre_hz) for i in cfg.items.values()):
        raise ConfigError(f"{p}: an item's frequency is not finite")
    return cfg
