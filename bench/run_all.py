"""Run every benchmark in bench/ and print one table: figure, ours, baseline, ratio, target."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run(script: str, *args: str) -> dict:
    res = subprocess.run([sys.executable, str(HERE / script), "--json", *args], capture_output=True, text=True)
    if res.returncode != 0:
        print(res.stderr, file=sys.stderr)
        return {}
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> int:
    rows = []
    m = run("bench_model.py")
    if m:
        rows.append(
            ("synthesis real-time factor (1 h, 3 outputs)", f"{m['realtime_factor']:.0f}x", "real time", "", ">= 1000x")
        )
        rows.append(("synthesis vs scipy.signal.lsim, same inputs", "", "lsim", f"{m['lsim_ratio']:.1f}x", ">= 20x"))
        rows.append(("largest relative difference to lsim", f"{m['max_rel_difference']:.1e}", "lsim", "", "<= 1e-6"))
    w = max(len(r[0]) for r in rows) if rows else 10
    print(f"{'figure':<{w}} | {'ours':>10} | {'baseline':>10} | {'ratio':>8} | target")
    print("-" * (w + 50))
    for r in rows:
        print(f"{r[0]:<{w}} | {r[1]:>10} | {r[2]:>10} | {r[3]:>8} | {r[4]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
