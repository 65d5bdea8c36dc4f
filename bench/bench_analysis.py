"""Throughput benchmark: the analysis core over 1 h of three channels at 2048 Hz vs scipy.signal.welch.

Both run in this process on the same samples: ours streams 1 s blocks through the Monitor
(sliding Welch, peaks, attribution, trends, estimates, comfort), updating after every block;
the baseline is one ``scipy.signal.welch`` call per channel with the same segment, overlap and
window. Each side runs ``--repeat`` times, alternating, and its best time counts (the machine's speed
drifts between runs; welch's first call was the slowest of three). Targets: at most 1.0x the cost of
welch (issue 27), at least 1000x real time.

Also measured, alternating with them (no target): the monitor's spectral path alone — the same Monitor fed the
same blocks (every channel check, the streaming Welch, the mount's segment pairs), its snapshots taken and
dropped instead of analysed, no report — which is what welch computes; the rest of the monitor's time is the
analysis welch does not do (peaks, attribution, line tests, the mount's fit, judgement, reports).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import sys
import time

import numpy as np
from scipy.signal import welch

from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.sim.car import CarSimulation


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each side, alternating; the best of each")
    args = ap.parse_args()
    fs, block = 2048.0, 2048
    cfg = load_vehicle_config()
    params = load_analysis_params()
    n = int(args.hours * 3600 * fs)
    print(f"synthesising {args.hours:g} h of 3 channels ...", file=sys.stderr)
    sim = CarSimulation(cfg, fs, seed=5, speed_kmh=300.0)
    data = {c: np.empty(n) for c in sim.outputs}
    for lo in range(0, n, 1 << 16):
        chunk = sim.step(min(1 << 16, n - lo))
        for c, x in chunk.items():
            data[c][lo : lo + x.size] = x

    ours, base, spectral = [], [], []
    for _ in range(args.repeat):  # alternating, each side's best: this machine's speed drifts by tens of %
        mon = Monitor(params, cfg, load_catalogue())
        t0 = time.perf_counter()
        for k in range(n // block):
            now = (k + 1) * block / fs
            for c, x in data.items():
                mon.feed_block(c, x[k * block : (k + 1) * block], now, seq=k)
            mon.set_speed(300 / 3.6, now)
            mon.update(now)
        ours.append(time.perf_counter() - t0)

        mon = Monitor(params, cfg, load_catalogue())  # the spectral path alone: snapshots dropped, not analysed
        t0 = time.perf_counter()
        for k in range(n // block):
            for c, x in data.items():
                mon.feed_block(c, x[k * block : (k + 1) * block], (k + 1) * block / fs, seq=k)
            for ch in mon.inputs.values():
                ch.take_pending()
        spectral.append(time.perf_counter() - t0)

        t0 = time.perf_counter()
        for x in data.values():
            welch(x, fs=fs, window=params.window, nperseg=mon.welch_params.nperseg,
                  noverlap=mon.welch_params.noverlap)
        base.append(time.perf_counter() - t0)
    t_ours, t_welch, t_spectral = min(ours), min(base), min(spectral)
    res = {
        "ours_s": t_ours,
        "welch_s": t_welch,
        "spectral_s": t_spectral,
        "repeats": {"ours_s": ours, "welch_s": base, "spectral_s": spectral},
        "cost_ratio": t_ours / t_welch,
        "spectral_ratio": t_spectral / t_welch,
        "analysis_share": 1 - t_spectral / t_ours,
        "realtime_factor": args.hours * 3600 / t_ours,
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(
            f"monitor over {args.hours:g} h x 3 channels: {t_ours:.2f} s -> {res['realtime_factor']:.0f}x real time "
            "(target >= 1000x)"
        )
        print(
            f"scipy.signal.welch on the same data: {t_welch:.2f} s -> cost ratio {t_ours / t_welch:.2f} "
            "(target <= 1.0, issue 27)"
        )
        print(
            f"the monitor's spectral path alone (feed and streaming Welch, no analysis): {t_spectral:.2f} s -> "
            f"{t_spectral / t_welch:.2f} of welch; the analysis is {100 * res['analysis_share']:.0f} % of the monitor"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
