"""The bearing envelope channel's cost on one 12 kHz block stream, against scipy's envelope baseline.

Ours: :class:`carbody_monitor.analysis.bearing_watch.BearingWatch` fed 10 minutes of a 12 kHz equipment channel
in 2048-sample blocks (the kurtogram, the band's envelope, the SES, the defect naming at every window).
Baseline, on the same data in the same run: per window, one ``scipy.signal.hilbert`` of the whole window and
one ``scipy.fft.rfft`` of its squared envelope (the envelope spectrum of a fixed band, nothing chosen).
Prints the ratio (target <= 3x) and the share of one core at real time (target <= 10 %).

    python bench/bench_bearing.py [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
import scipy.fft as sfft
from scipy.signal import hilbert

from carbody_monitor.analysis.bearing_watch import BearingWatch
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.model.bearing import BearingSpec
from carbody_monitor.sim.bearing_fault import BearingFault

FS = 12000.0
SECONDS = 600.0
BLOCK = 2048


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rng = np.random.default_rng(3)
    n = int(FS * SECONDS)
    spec = BearingSpec(elements=9, element_diameter_m=0.00794, pitch_diameter_m=0.03904)
    f_d = spec.defect_orders()["outer_race"] * 29.95
    x = 0.3 * np.sin(2 * np.pi * 29.95 * np.arange(n) / FS) + 0.05 * rng.standard_normal(n)
    x += BearingFault(FS, f_d, 0.0, 4200.0, seed=4).block(n, 0.1)
    p = load_analysis_params()
    w = BearingWatch("fan", "equipment", spec, p, 29.95)
    t0 = time.perf_counter()
    named = 0
    for k in range(n // BLOCK):
        w.feed(x[k * BLOCK : (k + 1) * BLOCK], k * BLOCK, FS, 0.0)
        ev = w.at((k + 1) * BLOCK / FS, 29.95)
        named += ev is not None and ev.defect == "outer_race"
    t_ours = time.perf_counter() - t0
    win = int(FS * p.bearing_window_s)
    t0 = time.perf_counter()
    for k in range(n // win):
        seg = x[k * win : (k + 1) * win]
        env = np.abs(hilbert(seg)) ** 2
        sfft.rfft(env - env.mean())
    t_base = time.perf_counter() - t0
    res = {
        "block_size": BLOCK, "rate_hz": FS, "seconds": SECONDS, "ours_s": t_ours, "baseline_s": t_base,
        "ratio": t_ours / t_base, "core_share_percent": 100 * t_ours / SECONDS, "named_outer_race": named > 0,
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(f"bearing envelope, 12 kHz, {SECONDS:.0f} s in {BLOCK}-sample blocks: ours {t_ours:.2f} s, "
              f"hilbert + rfft {t_base:.2f} s: {res['ratio']:.2f}x (target <= 3x); "
              f"{res['core_share_percent']:.2f} % of one core at real time (target <= 10 %); "
              f"outer race named: {res['named_outer_race']}")
    return 0 if math.isfinite(res["ratio"]) else 1


if __name__ == "__main__":
    sys.exit(main())
