"""``carbody-monitor calibrate``'s policy: from recorded runs to an item's influence coefficients.

The mathematics is :mod:`carbody_monitor.analysis.calibration`; this module decides which runs and sensors
it is fed with: every sensor that detects the item's 1× in every run, a sensor whose runs do not differ
beyond their noise left out (and said why), the equipment sensor's result preferred for the balancing
correction. The runs come from the offline analysis (:func:`~carbody_monitor.offline.analyze.analyze_bag`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from carbody_monitor.analysis import calibration as cal
from carbody_monitor.analysis.unbalance import Influence
from carbody_monitor.contract import EQUIPMENT
from carbody_monitor.errors import CarbodyMonitorError, ConfigError
from carbody_monitor.offline.analyze import analyze_bag


@dataclasses.dataclass(frozen=True)
class Calibration:
    """What a calibration learned: per sensor the coefficient, and the balancing summary of its method."""

    car: str
    item: str
    method: str  # commissioning, four_run or with_phase
    by_sensor: dict[str, Influence]
    extra: dict[str, Any]  # the method's inputs and results (stated unbalance, trial, correction)
    unusable: dict[str, str] = dataclasses.field(default_factory=dict)  # sensor -> why it was left out

    def save(self, path: str | Path) -> None:
        cal.save(path, self.car, self.item, self.method, self.by_sensor, self.extra)

    def to_json(self, path: str | Path) -> dict[str, Any]:
        return {
            "file": str(path), "car": self.car, "item": self.item, "method": self.method, **self.extra,
            "sensors": {
                s: {"gain_ms2_per_n": i.gain, "rel_std": i.rel_std, "frequency_hz": i.frequency_hz}
                for s, i in self.by_sensor.items()
            },
        }


def runs(bag: str | Path, item: str, vehicle: str | None) -> tuple[str, dict[str, cal.Run]]:
    """(car, sensor → Run) of an item at the end of a bag: the sensors that detect its 1×."""
    ba = analyze_bag(str(bag), None, vehicle)
    it = ba.report.items.get(item)
    if it is None:
        raise CarbodyMonitorError(f"{bag}: item {item!r} is not watched (items: {', '.join(ba.report.items)})")
    found = {s: cal.Run(t.amplitude, t.amplitude_rel_std, t.frequency_hz) for s, t in it.detection.items()
             if t.detected}
    if not found:
        raise CarbodyMonitorError(f"{bag}: the 1x of {item} is detectable on no sensor; cannot calibrate from it")
    return ba.car, found


def commissioning(bag: Path, item: str, unbalance_gm: float, unbalance_std_gm: float,
                  vehicle: str | None = None) -> Calibration:
    """A run of known residual unbalance (e.g. from the balancing machine)."""
    car, got = runs(bag, item, vehicle)
    by = {s: cal.commissioning(r, unbalance_gm, unbalance_std_gm) for s, r in got.items()}
    extra = {"unbalance_gm": unbalance_gm, "unbalance_std_gm": unbalance_std_gm}
    return Calibration(car, item, "commissioning", by, extra)


def trial_runs(bags: list[Path], item: str, trial_gm: float, radius_m: float | None,
               trial_angle_deg: float | None, vehicle: str | None = None) -> Calibration:
    """Balancing runs: with phase (two runs and the recorded rotor reference) or four amplitude-only runs."""
    got = [runs(b, item, vehicle) for b in bags]
    car = got[0][0]
    sensors = set.intersection(*(set(r) for _, r in got))
    if not sensors:
        raise CarbodyMonitorError(f"calibrate: no sensor detects the 1x in all {len(bags)} runs")
    with_phase = len(bags) == 2
    results: dict[str, cal.Balancing] = {}
    unusable: dict[str, str] = {}  # a sensor whose runs do not differ beyond their noise calibrates nothing
    for s in sorted(sensors):
        try:
            if with_phase:
                from carbody_monitor.offline.synchronous import synchronous_vector

                v0, v1 = (synchronous_vector(str(b), item, s) for b in bags)
                results[s] = cal.with_phase(v0.value, v1.value, v0.rel_std, v1.rel_std, v0.frequency_hz, trial_gm,
                                            trial_angle_deg or 0.0)
            else:
                seq = [r[s] for _, r in got]
                results[s] = cal.four_run(seq[0], (seq[1], seq[2], seq[3]), trial_gm)
        except ConfigError as exc:
            unusable[s] = str(exc)
    if not results:
        s, why = next(iter(unusable.items()))
        raise ConfigError(f"{why} (on every sensor: {', '.join(unusable)})")
    best = results[EQUIPMENT] if EQUIPMENT in results else next(iter(results.values()))
    extra = {"trial_gm": trial_gm, **best.summary(radius_m)}
    if with_phase:
        extra["trial_angle_deg"] = trial_angle_deg or 0.0
    by = {s: r.influence for s, r in results.items()}
    return Calibration(car, item, "with_phase" if with_phase else "four_run", by, extra, unusable)
