"""Detection figures on data of the monitor's own model (the matched case; the mismatch is in robustness).

- healthy: 1 h at speeds varying between 200 and 350 km/h, unbalance 4 g*m: false WARN/ERROR (target 0);
- growth: unbalance stepping 4 -> 8 g*m, and ramping 4 -> 8 g*m over 10 min: seconds of data from the
  change to the first WARN (target <= 120 s);
- estimate: error of the g*m estimate at 4, 8 and 15 g*m, at 300 km/h and parked (target +-20 %);
- peaks: the five sources of field test 1 found and attributed, frequency error / resolution (target < 0.1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from carbody_monitor.analysis.factory import setup_monitor
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.analysis.report import Report
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.scenarios import scenario
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.sim.car import CarSimulation

FS = 2048.0
BLOCK = 2048  # 1 s blocks
TARGETS = {"false_alarms": 0, "delay_s": 120.0, "estimate_error_percent": 20.0, "sources": 5, "error_bins": 0.1}


def run(
    cfg: VehicleConfig,
    duration_s: float,
    speed_kmh: Callable[[float], float],
    unbalance_gm: Callable[[float], float],
    seed: int,
    on_report: Callable[[float, Report], None],
) -> Report:
    """Feed ``duration_s`` of the model's car to a monitor (built as every path builds it), report by report."""
    sim = CarSimulation(cfg, FS, seed, speed_kmh=speed_kmh(0.0))
    mon = setup_monitor(load_analysis_params(), cfg).monitor()
    rep = None
    for k in range(int(duration_s * FS / BLOCK)):
        t1 = (k + 1) * BLOCK / FS
        sim.set_speed_kmh(speed_kmh(t1))
        sim.set_unbalance_gm(cfg.monitored, unbalance_gm(t1))
        chans = sim.step(BLOCK)
        for name, x in chans.items():
            mon.feed_block(name, x, t1, seq=k)
        mon.set_speed(sim.speed_kmh / 3.6, t1)
        rep = mon.update(t1)
        on_report(t1, rep)
    assert rep is not None
    return rep


def healthy(cfg: VehicleConfig, hours: float) -> dict[str, Any]:
    rng = np.random.default_rng(2024)
    knots_t = np.arange(0, hours * 3600 + 121, 120.0)
    knots_v = rng.uniform(200, 350, knots_t.size)
    alarms: list[float] = []
    prev = ["OK"]

    def on(t: float, rep: Report) -> None:
        st = rep.items[cfg.monitored].status
        if st in ("WARN", "ERROR") and prev[0] not in ("WARN", "ERROR"):
            alarms.append(t)
        prev[0] = st

    run(cfg, hours * 3600, lambda t: float(np.interp(t, knots_t, knots_v)), lambda t: 4.0, 11, on)
    return {"false_alarms": len(alarms), "hours": hours, "alarm_times_s": alarms[:5]}


def growth(cfg: VehicleConfig, kind: str) -> dict[str, Any]:
    t_change = 600.0

    def u(t: float) -> float:
        if t <= t_change:
            return 4.0
        if kind == "step":
            return 8.0
        return 4.0 + 4.0 * min((t - t_change) / 600.0, 1.0)

    first: list[float] = []

    def on(t: float, rep: Report) -> None:
        if not first and rep.items[cfg.monitored].status in ("WARN", "ERROR"):
            first.append(t)

    run(cfg, t_change + 900.0, lambda t: 300.0, u, 12 if kind == "step" else 13, on)
    delay = first[0] - t_change if first else math.inf
    return {"kind": kind, "delay_s": delay, "before_change": bool(first and first[0] <= t_change)}


def estimate(cfg: VehicleConfig, gm: float, speed: float) -> dict[str, Any]:
    rep = run(cfg, 90.0, lambda t: speed, lambda t: gm, int(gm * 10 + speed), lambda t, r: None)
    est = rep.items[cfg.monitored].estimate
    value = est.unbalance_gm if est else math.nan
    return {
        "true_gm": gm,
        "speed_kmh": speed,
        "estimate_gm": value,
        "std_gm": est.std_gm if est else math.nan,
        "error_percent": 100 * (value / gm - 1),
    }


def peaks(base: VehicleConfig) -> dict[str, Any]:
    sc = scenario("parked-before-cleaning")
    cfg = sc.vehicle(base)
    rep = run(cfg, 60.0, lambda t: 0.0, lambda t: cfg.monitored_item.unbalance_gm, 21, lambda t, r: None)
    p = load_analysis_params()
    res = p.resolution_hz
    truth = {e.name: e.rotor_frequency for e in cfg.equipment if e.rotor_frequency}
    found = {}
    for ch in ("floor", "center", "equipment"):
        for a in rep.channels[ch].peaks:
            if a.harmonic == 1 and a.source not in found:
                found[a.source] = (ch, a.peak.frequency_hz)
            if a.source == "unknown":
                for name, f in truth.items():
                    if abs(a.peak.frequency_hz - f) < 0.5 and name not in found:
                        found[name] = (ch, a.peak.frequency_hz)
    rows = []
    for name, f in truth.items():
        attributed = name in found and (name != "unidentified")
        got = found.get(name)
        rows.append(
            {
                "source": name,
                "true_hz": f,
                "found_hz": got[1] if got else None,
                "channel": got[0] if got else None,
                "error_bins": abs(got[1] - f) / res if got else None,
                "attribution": name if attributed else ("unknown" if got else "missed"),
            }
        )
    return {"resolution_hz": res, "sources": rows}


def figures(hours: float = 1.0) -> dict[str, Any]:
    """Every detection figure (what ``bench/bench_detection.py --json`` prints)."""
    base = load_vehicle_config()
    cfg = base.with_car("validation", "ventilator_980")
    return {
        "healthy": healthy(cfg, hours),
        "growth": [growth(cfg, "step"), growth(cfg, "ramp")],
        "estimate": [estimate(cfg, gm, v) for gm in (4.0, 8.0, 15.0) for v in (300.0, 0.0)],
        "peaks": peaks(base),
    }
