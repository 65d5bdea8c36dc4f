"""Robustness benchmark: the monitor on cars it does not know exactly, one table of the issue's figures.

Every run is the mismatch harness (``carbody_monitor.sim.mismatch``): data from the true car, the monitor
configured with the nominal one (the in-service demo car, its 980 kg ventilator at the 4 g·m limit, 300 km/h).
The analysis cost is timed against the named baseline, one ``scipy.signal.welch`` per channel over the same
hour of samples. Takes about a minute and a half.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from scipy.signal import welch

from carbody_monitor.analysis import calibration as cal
from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.sim.mismatch import Mismatch, Profile, coverage, run_monitor, synthesise

HOUR = 3600.0


def false_alarms(points: list, key: str = "status") -> int:
    """Transitions into WARN or ERROR."""
    n, prev = 0, "OK"
    for p in points:
        s = getattr(p, key)
        if s in ("WARN", "ERROR") and prev not in ("WARN", "ERROR"):
            n += 1
        prev = s
    return n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="duration of each healthy run (h)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    car = load_vehicle_config().with_car("in_service", "ventilator_980")
    params = load_analysis_params()
    catalogue = load_catalogue()
    dur = args.hours * HOUR

    def run(m, profile, duration, seed=3, calibration=None):
        return run_monitor(car, params, catalogue, synthesise(car, m, profile, duration, seed=seed), calibration)

    res: dict[str, float] = {}
    mism = Mismatch.issue_case()
    cases = {
        "matched": (Mismatch(), Profile()),
        "mismatched": (mism, Profile()),
        "floor_only": (Mismatch().floor_only(), Profile()),
        "speed_varying": (mism, Profile(speed_kmh=lambda t: 300 + 50 * math.sin(2 * math.pi * t / 600))),
    }
    mount_false = 0
    for name, (m, profile) in cases.items():
        print(f"healthy {name} ...", file=sys.stderr, flush=True)
        pts = run(m, profile, dur, seed=7)
        res[f"false_per_hour_{name}"] = false_alarms(pts) / args.hours
        mount_false += false_alarms(pts, "mount_status")
        if name == "mismatched":
            res["coverage_healthy"] = coverage(pts)
    res["mount_false_per_hour"] = mount_false / (args.hours * len(cases))

    print("step 4 -> 10 g*m ...", file=sys.stderr, flush=True)
    pts = run(mism, Profile(unbalance_gm=lambda t: 4.0 if t < 600 else 10.0), 1200.0, seed=8)
    first = next((p.t for p in pts if p.t >= 600 and p.status in ("WARN", "ERROR")), math.inf)
    res["warn_delay_s"] = first - 600

    print("ramps, coverage ...", file=sys.stderr, flush=True)
    shares = []
    rng = np.random.default_rng(2026)
    for k in range(8):
        m = mism if k == 0 else Mismatch.draw(car, rng)
        pts = run(m, Profile(unbalance_gm=lambda t: 2.0 + 8.0 * t / 1200), 1200.0, seed=20 + k)
        shares.append(coverage(pts))
    res["coverage_ramps"] = float(np.mean(shares))

    print("calibration ...", file=sys.stderr, flush=True)
    mon = Monitor(params, car, catalogue)
    rep = None
    for seq, b in enumerate(synthesise(car, mism, Profile(unbalance_gm=lambda t: 4.0), 120.0, seed=30)):
        for c, x in b.samples.items():
            mon.feed_block(c, x, b.t_end, seq=seq)
        mon.set_speed(b.speed_mps, b.t_end)
        rep = mon.update(b.t_end)
    assert rep is not None
    d = rep.items[car.monitored].detection["equipment"]
    inf = cal.commissioning(cal.Run(d.amplitude, d.amplitude_rel_std, d.frequency_hz), 4.0, 0.1)
    before = run(mism, Profile(unbalance_gm=lambda t: 8.0), 300.0, seed=31)
    calibration = {(car.monitored, "equipment"): inf}
    after = run(mism, Profile(unbalance_gm=lambda t: 8.0), 300.0, seed=31, calibration=calibration)
    res["error_before_calibration"] = abs(float(before[-1].estimate_gm or math.nan) / 8.0 - 1)
    res["error_after_calibration"] = abs(float(after[-1].estimate_gm or math.nan) / 8.0 - 1)

    print("mount change ...", file=sys.stderr, flush=True)
    pts = run(mism, Profile(mount_change_at_s=900.0, mount_change_rel=0.2), 1800.0, seed=9)
    first = next((p.t for p in pts if p.t >= 900 and p.mount_status in ("WARN", "ERROR")), math.inf)
    res["mount_delay_s"] = first - 900

    print("analysis cost ...", file=sys.stderr, flush=True)
    blocks = list(synthesise(car, Mismatch(), Profile(), HOUR / 4, seed=40))
    t0 = time.perf_counter()
    mon = Monitor(params, car, catalogue)
    for seq, b in enumerate(blocks):
        for c, x in b.samples.items():
            mon.feed_block(c, x, b.t_end, seq=seq)
        mon.set_speed(b.speed_mps, b.t_end)
        mon.update(b.t_end)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    for c in blocks[0].samples:
        welch(np.concatenate([b.samples[c] for b in blocks]), params.sample_rate_hz, nperseg=params.nperseg,
              noverlap=params.noverlap)
    t_welch = time.perf_counter() - t0
    res["cost_ratio"] = t_ours / t_welch
    res["cost_s_per_hour"] = t_ours * 4

    if args.json:
        print(json.dumps(res))
        return 0
    rows = [
        ("false WARN/ERROR per hour: healthy matched", f"{res['false_per_hour_matched']:.0f}", "0"),
        ("  mismatched", f"{res['false_per_hour_mismatched']:.0f}", "0"),
        ("  floor-only (no equipment sensor)", f"{res['false_per_hour_floor_only']:.0f}", "0"),
        ("  speed varying 250-350 km/h", f"{res['false_per_hour_speed_varying']:.0f}", "0"),
        ("delay to WARN after a 4 -> 10 g*m step (mismatched)", f"{res['warn_delay_s']:.0f} s", "<= 120 s"),
        ("coverage of the truth by +-2 sigma (mismatched, healthy)", f"{100 * res['coverage_healthy']:.0f} %",
         ">= 90 %"),
        ("coverage, ramps 2 -> 10 g*m on 8 cars", f"{100 * res['coverage_ramps']:.0f} %", ">= 90 %"),
        ("estimate error before / after calibration (mismatched)",
         f"{100 * res['error_before_calibration']:.1f} / {100 * res['error_after_calibration']:.1f} %", "<= 5 % after"),
        ("20 % mount stiffness change: delay to mount alarm", f"{res['mount_delay_s']:.0f} s", "<= 600 s"),
        ("false mount alarms per hour, healthy", f"{res['mount_false_per_hour']:.0f}", "0"),
        ("analysis cost / one scipy.signal.welch per channel", f"{res['cost_ratio']:.2f}x", "<= 2x"),
    ]
    w = max(len(r[0]) for r in rows)
    print(f"{'figure':<{w}} | {'measured':>16} | target")
    for name, value, target in rows:
        print(f"{name:<{w}} | {value:>16} | {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
