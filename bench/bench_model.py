"""Benchmark: time synthesis of the vertical model against scipy.signal.lsim.

Synthesises 1 h of three outputs (car-body centre, floor above the monitored item, the item)
at 2048 Hz and 300 km/h, then, on a shorter span, the same outputs with ``scipy.signal.lsim``
on the same state space and the same input samples, in the same process.
Prints the real-time factor, the speed ratio to lsim and the largest relative difference.
Targets: >= 1000x real time on one core, >= 20x faster than lsim, agreement to 1e-6.
"""

from __future__ import annotations

import os

# one core, as the target says: pin BLAS threads before numpy loads
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import time

import numpy as np
from scipy import signal

from carbody_monitor.model.assembly import assemble, carbody, equipment
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.synthesis import Synthesizer
from carbody_monitor.model.track import realise


def main() -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--lsim-seconds", type=float, default=30.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = load_vehicle_config()
    item = cfg.monitored_item
    model = assemble(cfg.vehicle, cfg.equipment)
    outs = [carbody(0.0), carbody(item.x_m), equipment(item.name)]
    fs, v = 2048.0, 300 / 3.6
    profile = realise(cfg.track, seed=1)

    syn = Synthesizer(model, outs, fs, profile, speed_mps=v)
    n_total = int(args.hours * 3600 * fs)
    block = 65536
    t0 = time.perf_counter()
    t_respond = 0.0
    done = 0
    while done < n_total:
        n = min(block, n_total - done)
        u = syn.next_inputs(n)
        t1 = time.perf_counter()
        syn.respond(u)
        t_respond += time.perf_counter() - t1
        done += n
    t_total = time.perf_counter() - t0
    rt_factor = args.hours * 3600 / t_total

    # Same state space, same inputs, shorter span: ours and lsim.
    syn = Synthesizer(model, outs, fs, profile, speed_mps=v)
    n = int(args.lsim_seconds * fs)
    u = syn.next_inputs(n)
    x0 = syn._responder.x0
    t1 = time.perf_counter()
    y = syn.respond(u)
    t_ours = time.perf_counter() - t1
    ss = syn.ss
    t1 = time.perf_counter()
    _, yl, _ = signal.lsim((ss.A, ss.B, ss.C, ss.D), u.T, np.arange(n) / fs, X0=x0)
    t_lsim = time.perf_counter() - t1
    rel = float(np.max(np.abs(yl.T - y)) / np.max(np.abs(yl)))
    res = {
        "realtime_factor": rt_factor,
        "seconds_per_hour": t_total / args.hours,
        "respond_seconds_per_hour": t_respond / args.hours,
        "lsim_ratio": t_lsim / t_ours,
        "max_rel_difference": rel,
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(
            f"synthesis of {args.hours:g} h x 3 outputs at 2048 Hz, 300 km/h: {t_total:.2f} s "
            f"-> {rt_factor:.0f}x real time (target >= 1000x)"
        )
        print(
            f"same inputs over {args.lsim_seconds:g} s: ours {t_ours * 1e3:.1f} ms, lsim {t_lsim * 1e3:.1f} ms "
            f"-> ratio {t_lsim / t_ours:.1f}x (target >= 20x)"
        )
        print(f"largest relative difference to lsim: {rel:.2e} (target <= 1e-6)")
    return res


if __name__ == "__main__":
    main()
