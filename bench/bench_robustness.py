"""Robustness benchmark: the monitor on cars it does not know exactly, one table of the issue's figures.

The figures are computed by :mod:`carbody_monitor.validation.robustness` (``test/validation/test_figures.py``
asserts them); this script adds the analysis cost against its baseline.

Every run is the mismatch harness (``carbody_monitor.sim.mismatch``): data from the true car — an independent
finite-element model (``carbody_monitor.sim.truth_car``), not the estimator's — the monitor configured with the
nominal one (the in-service demo car, its 980 kg ventilator at the 4 g·m limit, 300 km/h).
The analysis cost is timed against the named baseline, one ``scipy.signal.welch`` per channel over the same
hour of samples. Takes about a minute and a half.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from scipy.signal import welch

from carbody_monitor.analysis.factory import setup_monitor
from carbody_monitor.sim.mismatch import Mismatch, Profile, synthesise
from carbody_monitor.validation.robustness import HOUR, Harness, figures


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="duration of each healthy run (h)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    print("healthy cases, step, ramps, calibration, mount change ...", file=sys.stderr, flush=True)
    res = figures(args.hours)
    h = Harness()
    car, params = h.car, h.params

    print("analysis cost ...", file=sys.stderr, flush=True)
    blocks = list(synthesise(car, Mismatch(), Profile(), HOUR / 4, seed=40))
    t0 = time.perf_counter()
    mon = setup_monitor(params, car, catalogue=h.catalogue).monitor()
    for seq, b in enumerate(blocks):
        for c, x in b.samples.items():
            mon.feed_block(c, x, b.t_end, seq=seq)
        mon.set_speed(b.speed_mps, b.t_end)
        mon.update(b.t_end)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    for c in blocks[0].samples:
        welch(np.concatenate([b.samples[c] for b in blocks]), params.sample_rate_hz, nperseg=mon.welch_params.nperseg,
              noverlap=mon.welch_params.noverlap)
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
        ("calibrated on car A: error on car A as commissioned", f"{100 * res['error_car_a_as_commissioned']:.1f} %",
         "<= 5 %"),
        ("  after its mount +30 %", f"{100 * res['error_car_a_mount_plus_30']:.1f} %", "<= 5 %"),
        ("  after its equipment sensor's gain -4 %", f"{100 * res['error_car_a_equipment_gain_minus_4']:.1f} %",
         "<= 5 %"),
        ("  at the fan's other speed (-10 %)", f"{100 * res['error_car_a_rotor_minus_10']:.1f} %", "<= 5 %"),
        ("car A's calibration on 20 cars B: +-2 sigma coverage", f"{100 * res['coverage_car_b']:.0f} %", ">= 90 %"),
        ("  their median error", f"{100 * res['error_car_b_median']:.1f} %", "(reported)"),
        ("out of tolerance, mass -15 %: states / error",
         f"{'/'.join(res['mass_minus_15_states'])} / {100 * res['mass_minus_15_error']:.0f} %", "never ERROR"),
        ("out of tolerance, mount +30 %: states / mount / error",
         f"{'/'.join(res['mount_plus_30_states'])} / {'/'.join(res['mount_plus_30_mount_states'])} / "
         f"{100 * res['mount_plus_30_error']:.0f} %", "never ERROR"),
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
