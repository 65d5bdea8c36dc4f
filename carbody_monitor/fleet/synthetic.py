"""``carbody-monitor dataset fleet``: a synthetic fleet archive of daily snapshots, with its truth table.

Each car is the packaged in-service car drawn within the vehicle config's tolerances (first bending,
mount stiffness, equipment mass: :meth:`carbody_monitor.sim.mismatch.Mismatch.draw`), while its bags
declare the *nominal* configuration — as a real car whose parameters the depot knows only nominally.
The monitored 980 kg ventilator starts at a random unbalance and grows linearly with operating hours
at a random rate (a third of the cars do not grow). One snapshot a day at 300 km/h, stamped at the
day's start plus the hours run, with car, train, items and operating hours in ``custom_data``.

Layout: ``ARCHIVE/<train>/<car>/snapshot_<day>/`` (rosbag2 folders) and ``ARCHIVE/truth.csv``.
"""

from __future__ import annotations

import csv
import dataclasses
import sys
from pathlib import Path

import numpy as np

from carbody_monitor.contract import CustomKey
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.offline.dataset import START_NS, write_dataset
from carbody_monitor.sim.mismatch import Mismatch, true_car
from carbody_monitor.sim.params import SimParams

ITEM = "ventilator_980"
SCENARIO = "constant-300"
DAY_NS = 86_400 * 1_000_000_000


@dataclasses.dataclass(frozen=True)
class FleetCar:
    """One car of the synthetic fleet and its truth."""

    train: str
    car: str
    u0_gm: float  #: unbalance at operating hour h0
    rate_gm_per_h: float  #: growth per operating hour
    h0: float  #: operating hours on day 0
    hours_per_day: float
    mismatch: Mismatch

    def unbalance_at(self, hours: float) -> float:
        return self.u0_gm + self.rate_gm_per_h * (hours - self.h0)


def draw_fleet(cfg: VehicleConfig, cars: int, seed: int, cars_per_train: int = 8) -> list[FleetCar]:
    """The cars, their growth and their parameter scatter (seeded)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(cars):
        growing = rng.uniform() > 1 / 3
        out.append(
            FleetCar(
                train=f"T{i // cars_per_train + 1:03d}",
                car=f"car{i + 1:03d}",
                u0_gm=float(rng.uniform(1.5, 4.0)),
                rate_gm_per_h=float(rng.uniform(0.005, 0.03)) if growing else 0.0,
                h0=float(rng.uniform(2000.0, 20000.0)),
                hours_per_day=float(rng.uniform(14.0, 18.0)),
                mismatch=Mismatch.draw(cfg, rng),
            )
        )
    return out


def write_fleet(
    out: str | Path, cars: int, days: int, seed: int = 1, snapshot_s: float = 20.0, config: str | None = None
) -> Path:
    """Write the archive ``out`` (must not exist): ``cars × days`` snapshot bags and ``truth.csv``."""
    root = Path(out)
    nominal = load_vehicle_config(config).with_car("validation", ITEM)
    fleet = draw_fleet(nominal, cars, seed)
    root.mkdir(parents=True, exist_ok=False)
    rows = []
    total, done = cars * days, 0
    for k, fc in enumerate(fleet):
        for day in range(days):
            hours = fc.h0 + day * fc.hours_per_day
            u = fc.unbalance_at(hours)
            truth = true_car(nominal, fc.mismatch)
            truth = truth.replace_item(truth.monitored_item.with_(unbalance_gm=u))
            path = root / fc.train / fc.car / f"snapshot_{day:04d}"
            path.parent.mkdir(parents=True, exist_ok=True)
            start = START_NS + day * DAY_NS + int(fc.hours_per_day * 3600e9 / 2)
            extra = {
                CustomKey.CAR: fc.car,
                CustomKey.TRAIN: fc.train,
                CustomKey.ITEMS: ITEM,
                CustomKey.OPERATING_HOURS: f"{hours:.4f}",
                CustomKey.EVENT_KIND: "snapshot",
            }
            write_dataset(
                SCENARIO, path, snapshot_s, SimParams(seed=seed * 100_003 + k * 1009 + day), base=truth,
                start_ns=start, declared=nominal, custom_extra=extra, progress=False,
            )
            done += 1
            print(f"dataset fleet: {done}/{total} bags", file=sys.stderr, flush=True)
        rows.append(
            {
                "train": fc.train, "car": fc.car, "item": ITEM, "u0_gm": fc.u0_gm, "rate_gm_per_h": fc.rate_gm_per_h,
                "h0": fc.h0, "hours_per_day": fc.hours_per_day, "days": days,
                "bending_rel": fc.mismatch.bending_rel, "mount_stiffness_rel": fc.mismatch.mount_stiffness_rel,
                "mass_rel": fc.mismatch.mass_rel,
            }
        )
    with open(root / "truth.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return root
