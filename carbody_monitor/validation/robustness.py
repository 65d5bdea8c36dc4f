"""Robustness figures: the monitor on cars it does not know exactly (the mismatch harness).

Every run streams the true car's sensors (:mod:`carbody_monitor.sim.mismatch`) into a monitor configured with
the *nominal* car (:func:`run_monitor`), and returns the monitored item's timeline against the truth.
:func:`figures` computes every figure of ``bench/bench_robustness.py`` that does not depend on timing;
``test/test_figures.py`` asserts each at its target.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np

from carbody_monitor.analysis import calibration as cal
from carbody_monitor.analysis.catalogue import Catalogue, load_catalogue
from carbody_monitor.analysis.factory import setup_monitor
from carbody_monitor.analysis.params import AnalysisParams, load_analysis_params
from carbody_monitor.analysis.unbalance import Influence
from carbody_monitor.contract import CHANNELS
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.sim.mismatch import Block, Mismatch, Profile, synthesise

HOUR = 3600.0
CASES = ("matched", "mismatched", "floor_only", "speed_varying")
TARGETS = {"false_per_hour": 0.0, "warn_delay_s": 120.0, "coverage": 0.9, "error_after_calibration": 0.05,
           "mount_delay_s": 600.0, "mount_false_per_hour": 0.0}


@dataclasses.dataclass(frozen=True)
class Point:
    """The monitored item at one report, with the truth."""

    t: float
    status: str
    estimate_gm: float | None
    std_gm: float | None
    bound_gm: float | None
    truth_gm: float
    frequency_hz: float
    rotor_hz: float
    evidence: str
    mount_status: str
    mount_hz: float | None


def run_monitor(
    cfg: VehicleConfig,
    params: AnalysisParams,
    catalogue: Catalogue,
    blocks: Iterator[Block],
    calibration: dict[tuple[str, str], Influence] | None = None,
    every_s: float = 8.0,
) -> list[Point]:
    """Feed ``blocks`` to a monitor configured with ``cfg`` and return the monitored item's timeline."""
    p = dataclasses.replace(params, channels=CHANNELS)
    mon = setup_monitor(p, cfg, catalogue=catalogue, calibration=calibration).monitor()
    out: list[Point] = []
    next_t = every_s
    for seq, b in enumerate(blocks):
        for c, x in b.samples.items():
            mon.feed_block(c, x, b.t_end, seq=seq)
        mon.set_speed(b.speed_mps, b.t_end)
        rep = mon.update(b.t_end)
        if b.t_end + 1e-9 >= next_t:
            next_t += every_s
            it = rep.items[cfg.monitored]
            est = it.estimate
            out.append(
                Point(
                    b.t_end,
                    it.status,
                    est.unbalance_gm if est else None,
                    est.std_gm if est else None,
                    it.bound_gm,
                    b.unbalance_gm,
                    it.frequency_hz,
                    b.rotor_hz,
                    it.evidence,
                    str(it.mount.get("status", "")),
                    it.mount.get("frequency_hz") if it.mount else None,
                )
            )
    return out


def coverage(points: list[Point], k: float = 2.0) -> float:
    """Share of the points with an estimate whose ``±k·u`` interval holds the truth."""
    with_est = [p for p in points if p.estimate_gm is not None and p.std_gm is not None]
    if not with_est:
        return math.nan
    inside = sum(1 for p in with_est if abs(float(p.estimate_gm or 0) - p.truth_gm) <= k * float(p.std_gm or 0))
    return inside / len(with_est)


def false_alarms(points: list[Point], key: str = "status") -> int:
    """Transitions into WARN or ERROR."""
    n, prev = 0, "OK"
    for p in points:
        s = getattr(p, key)
        if s in ("WARN", "ERROR") and prev not in ("WARN", "ERROR"):
            n += 1
        prev = s
    return n


class Harness:
    """The in-service demo car (its 980 kg ventilator at the 4 g*m limit, 300 km/h) and the packaged monitor."""

    def __init__(self) -> None:
        self.car = load_vehicle_config().with_car("in_service", "ventilator_980")
        self.params = load_analysis_params()
        self.catalogue = load_catalogue()

    def run(self, m: Mismatch, profile: Profile, duration: float, seed: int = 3,
            calibration: dict[tuple[str, str], Influence] | None = None) -> list[Point]:
        blocks = synthesise(self.car, m, profile, duration, seed=seed)
        return run_monitor(self.car, self.params, self.catalogue, blocks, calibration)

    def commissioning(self, m: Mismatch, unbalance_gm: float, seconds: float, seed: int) -> Influence:
        """Influence coefficient of the equipment sensor from a run of known unbalance (``calibrate``'s way)."""
        mon = setup_monitor(self.params, self.car, catalogue=self.catalogue).monitor()
        rep = None
        for seq, b in enumerate(synthesise(self.car, m, Profile(unbalance_gm=lambda t: unbalance_gm), seconds,
                                           seed=seed)):
            for c, x in b.samples.items():
                mon.feed_block(c, x, b.t_end, seq=seq)
            mon.set_speed(b.speed_mps, b.t_end)
            rep = mon.update(b.t_end)
        assert rep is not None
        d = rep.items[self.car.monitored].detection["equipment"]
        return cal.commissioning(cal.Run(d.amplitude, d.amplitude_rel_std, d.frequency_hz), unbalance_gm, 0.1)


def healthy_cases() -> dict[str, tuple[Mismatch, Profile]]:
    mism = Mismatch.issue_case()
    return {
        "matched": (Mismatch(), Profile()),
        "mismatched": (mism, Profile()),
        "floor_only": (Mismatch().floor_only(), Profile()),
        "speed_varying": (mism, Profile(speed_kmh=lambda t: 300 + 50 * math.sin(2 * math.pi * t / 600))),
    }


def figures(hours: float = 1.0) -> dict[str, float]:
    """Every robustness figure that does not depend on timing (what ``bench/bench_robustness.py`` prints)."""
    h = Harness()
    res: dict[str, float] = {}
    mism = Mismatch.issue_case()
    mount_false = 0
    for name, (m, profile) in healthy_cases().items():
        pts = h.run(m, profile, hours * HOUR, seed=7)
        res[f"false_per_hour_{name}"] = false_alarms(pts) / hours
        mount_false += false_alarms(pts, "mount_status")
        if name == "mismatched":
            res["coverage_healthy"] = coverage(pts)
    res["mount_false_per_hour"] = mount_false / (hours * len(CASES))
    pts = h.run(mism, Profile(unbalance_gm=lambda t: 4.0 if t < 600 else 10.0), 1200.0, seed=8)
    first = next((p.t for p in pts if p.t >= 600 and p.status in ("WARN", "ERROR")), math.inf)
    res["warn_delay_s"] = first - 600
    shares = []
    rng = np.random.default_rng(2026)
    for k in range(8):
        m = mism if k == 0 else Mismatch.draw(h.car, rng)
        pts = h.run(m, Profile(unbalance_gm=lambda t: 2.0 + 8.0 * t / 1200), 1200.0, seed=20 + k)
        shares.append(coverage(pts))
    res["coverage_ramps"] = float(np.mean(shares))
    calibration = {(h.car.monitored, "equipment"): h.commissioning(mism, 4.0, 120.0, 30)}
    before = h.run(mism, Profile(unbalance_gm=lambda t: 8.0), 300.0, seed=31)
    after = h.run(mism, Profile(unbalance_gm=lambda t: 8.0), 300.0, seed=31, calibration=calibration)
    res["error_before_calibration"] = abs(float(before[-1].estimate_gm or math.nan) / 8.0 - 1)
    res["error_after_calibration"] = abs(float(after[-1].estimate_gm or math.nan) / 8.0 - 1)
    pts = h.run(mism, Profile(mount_change_at_s=900.0, mount_change_rel=0.2), 1800.0, seed=9)
    first = next((p.t for p in pts if p.t >= 900 and p.mount_status in ("WARN", "ERROR")), math.inf)
    res["mount_delay_s"] = first - 900
    return res
