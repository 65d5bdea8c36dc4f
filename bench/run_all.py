"""Run every benchmark in bench/ and print one table: figure, ours, baseline, ratio, target.

Each benchmark runs the project and its named baseline side by side in one process and prints
JSON with --json; this script collects them. Takes about 16 minutes on 2 cores.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROBUST_CASES = ("matched", "mismatched", "floor_only", "speed_varying")


def run(script: str, *args: str) -> dict[str, Any]:
    print(f"running {script} ...", file=sys.stderr, flush=True)
    res = subprocess.run([sys.executable, str(HERE / script), "--json", *args], capture_output=True, text=True)
    if res.returncode != 0:
        print(res.stderr[-2000:], file=sys.stderr)
        return {}
    return dict(json.loads(res.stdout.strip().splitlines()[-1]))


def main() -> int:
    rows: list[tuple[str, str, str, str, str]] = []
    m = run("bench_model.py")
    if m:
        rows += [
            ("model: synthesis of 1 h x 3 outputs", f"{m['realtime_factor']:.0f}x RT", "real time", "", ">= 1000x"),
            ("model: synthesis vs lsim, same inputs", "", "scipy lsim", f"{m['lsim_ratio']:.1f}x", ">= 20x faster"),
            ("model: max relative difference to lsim", f"{m['max_rel_difference']:.1e}", "scipy lsim", "", "<= 1e-6"),
        ]
    a = run("bench_analysis.py")
    if a:
        rows += [
            (
                "analysis: monitor over 1 h x 3 channels",
                f"{a['ours_s']:.2f} s",
                f"welch {a['welch_s']:.2f} s",
                f"{a['cost_ratio']:.2f}",
                "<= 1.0x welch",
            ),
            ("analysis: the monitor's spectral path alone", f"{a['spectral_s']:.2f} s", f"welch {a['welch_s']:.2f} s",
             f"{a['spectral_ratio']:.2f}", "(reported)"),
            ("analysis: real-time factor", f"{a['realtime_factor']:.0f}x RT", "real time", "", ">= 1000x"),
        ]
    d = run("bench_detection.py")
    if d:
        rows.append(("detection: false alarms, 1 h healthy", str(d["healthy"]["false_alarms"]), "", "", "0"))
        for g in d["growth"]:
            rows.append(
                (f"detection: delay to WARN, 4->8 g*m {g['kind']}", f"{g['delay_s']:.0f} s", "", "", "<= 120 s")
            )
        worst = max(abs(e["error_percent"]) for e in d["estimate"])
        rows.append(("detection: worst estimate error (4/8/15 g*m)", f"{worst:.1f} %", "truth", "", "+-20 %"))
        found = sum(1 for s in d["peaks"]["sources"] if s["error_bins"] is not None)
        worst_bin = max(s["error_bins"] for s in d["peaks"]["sources"] if s["error_bins"] is not None)
        rows.append(("detection: field test 1 sources found", f"{found}/5", "", "", "5/5"))
        rows.append(("detection: worst peak frequency error", f"{worst_bin:.3f} bin", "", "", "< 0.1 bin"))
    s = run("bench_sim_node.py")
    if s:
        rows.append(
            ("sim_node: max time_scale, block, no loss", f"{s['max_time_scale']['block']:g}x", "1x", "", ">= 50x")
        )
        rows.append(("sim_node: CPU at 1x, block", f"{100 * s['cpu_at_1x']['block']:.1f} %", "one core", "", "< 5 %"))
        rows.append(("sim_node: max time_scale, imu 1 kHz", f"{s['max_time_scale']['imu']:g}x", "1x", "", "(report)"))
        rows.append(
            ("sim_node: CPU at 1x, imu 1 kHz", f"{100 * s['cpu_at_1x']['imu']:.1f} %", "one core", "", "(report)")
        )
    b = run("bench_bags.py")
    if b:
        rows += [
            (
                "bags: write",
                f"{b['write_ours_mb_s']:.0f} MB/s",
                f"mcap {b['write_raw_mb_s']:.0f} MB/s",
                f"{b['write_ratio']:.2f}",
                "<= 2x",
            ),
            (
                "bags: read",
                f"{b['read_ours_mb_s']:.0f} MB/s",
                f"mcap {b['read_raw_mb_s']:.0f} MB/s",
                f"{b['read_ratio']:.2f}",
                "<= 2x",
            ),
            ("bags: read with CRCs checked", "", "CRCs off", f"{b['read_crc_ratio']:.2f}", "<= 1.3x"),
            ("bags: analyze per hour of data", f"{b['analyze_s_per_hour']:.1f} s", "", "", "(report)"),
        ]
    r = run("bench_robustness.py")
    if r:
        rows += [
            (
                "robustness: false WARN/ERROR per hour",
                "/".join(f"{r['false_per_hour_' + c]:.0f}" for c in ROBUST_CASES),
                "matched/mism./floor/speed", "", "0",
            ),
            ("robustness: WARN after a 4 -> 10 g*m step", f"{r['warn_delay_s']:.0f} s", "", "", "<= 120 s"),
            ("robustness: coverage of +-2 sigma", f"{100 * r['coverage_ramps']:.0f} %", "", "", ">= 90 %"),
            ("robustness: error after calibration", f"{100 * r['error_after_calibration']:.1f} %", "", "", "<= 5 %"),
            ("robustness: mount alarm after +20 % stiffness", f"{r['mount_delay_s']:.0f} s", "", "", "<= 600 s"),
            ("robustness: false mount alarms per hour", f"{r['mount_false_per_hour']:.0f}", "", "", "0"),
            (
                "robustness: analysis cost", f"{r['cost_s_per_hour']:.1f} s/h", "scipy welch", f"{r['cost_ratio']:.2f}",
                "<= 2x",
            ),
        ]
    i = run("bench_imu.py")
    if i:
        rows.append(
            ("imu ingest: 3 x 2048 Hz per-sample Imu", f"{100 * i['ours_core']:.0f} % core",
             f"prev. {100 * i['baseline_core']:.0f} %", f"{i['ratio']:.1f}x", "< 60 % of one core")
        )
    f = run("bench_fleet.py")
    if f:
        rows += [
            ("fleet: bags/s serial", f"{f['serial_bags_per_s']:.2f}", "", "", ""),
            ("fleet: Dask 1 worker vs serial", f"{f['dask1_bags_per_s']:.2f}", "serial", f"{f['dask1_vs_serial']:.2f}",
             ">= 0.85"),
            ("fleet: Dask 2 workers vs 1", f"{f['dask2_bags_per_s']:.2f}", "Dask 1 worker", f"{f['scaling']:.2f}",
             ">= 1.8x"),
            ("fleet, running cluster: 1 worker vs serial", f"{f['warm1_bags_per_s']:.2f}", "serial",
             f"{f['warm1_vs_serial']:.2f}", "(reported)"),
            ("fleet, running cluster: 2 workers vs 1", f"{f['warm2_bags_per_s']:.2f}", "1 worker",
             f"{f['warm_scaling']:.2f}", "(reported)"),
            ("fleet, running cluster: workers' CPU a bag, 2 vs 1", f"{f['warm2_worker_cpu_ms_per_bag']:.1f} ms",
             f"1 worker {f['warm1_worker_cpu_ms_per_bag']:.1f} ms",
             f"{f['warm2_worker_cpu_ms_per_bag'] / f['warm1_worker_cpu_ms_per_bag']:.2f}", "(reported)"),
            ("fleet: serial time per bag", f"{f['serial_ms_per_bag']:.1f} ms",
             f"mcap+welch {f['baseline_ms_per_bag']:.1f} ms", f"{f['serial_vs_baseline']:.2f}", "<= 1.0x"),
        ]
    fl = run("bench_floor.py")
    if fl:
        rows += [
            ("floor: analyze 600 s per-sample Imu", f"{fl['imu_ours_s']:.1f} s CPU",
             f"mcap+welch {fl['imu_baseline_s']:.1f} s", f"{fl['imu_ratio']:.2f}", "<= 0.1x"),
            ("floor: analyze 1 h of 256-sample blocks", f"{fl['block_ours_s']:.1f} s CPU",
             f"mcap+welch {fl['block_baseline_s']:.1f} s", f"{fl['block_ratio']:.2f}", "<= 0.5x"),
            ("floor: analyze 1 h of 2048-sample blocks", f"{fl['block2048_ours_s']:.1f} s CPU",
             f"mcap+welch {fl['block2048_baseline_s']:.1f} s", f"{fl['block2048_ratio']:.2f}", ""),
        ]
    ob = run("bench_onboard.py")
    if ob:
        for name in ("onboard", "two processes", "with live view"):
            d = ob[name]
            parts = (f"analysis {d['analysis_node']:.0f} + rec. {d['recorder_node']:.0f}; " if "analysis_node" in d
                     else "one process; ")
            rows.append((f"onboard: {name}, 3 x 2048 Hz Imu", f"{d['total']:.0f} % core",
                         f"{parts}2 idle subscribers {ob['baseline']['total']:.0f}", f"{d['vs_baseline']:.2f}",
                         "<= 20 % of one core"))
        rows.append(("onboard: the take floor (3 Imu topics taken, nothing done)",
                     f"{ob['take floor']['total']:.0f} % core",
                     f"onboard set above it {ob['onboard']['above_take_floor']:.0f}", "", "(reported)"))
        alarms = [b for b in ob["onboard"].get("bags", []) if b.startswith("alarm bag")]
        rows.append(("onboard: alarm bags opened in the run", f"{len(alarms)}",
                     alarms[0].split("opened: ", 1)[-1][:48] if alarms else "", "", "1 (the dataset's, ~27 s)"))
    pl = run("bench_player.py")
    if pl:
        rows.append(("player: publish-time error, median", f"{pl['median_error_ms']:.3f} ms", "recorded timing", "",
                     "< 1 ms"))
    be = run("bench_bearing.py")
    if be:
        rows += [
            ("bearing: envelope channel, 12 kHz", f"{be['ours_s']:.2f} s", f"hilbert+rfft {be['baseline_s']:.2f} s",
             f"{be['ratio']:.2f}", "<= 3x"),
            ("bearing: share of one core at real time", f"{be['core_share_percent']:.2f} %", "", "", "<= 10 %"),
        ]
    rl = run("bench_real.py")
    if rl and "skipped" not in rl:
        ph = rl["tram_phone"]
        rows.append(("real: tram phone rate from stamps", f"{ph['rate_hz']:.4f} Hz",
                     f"median {ph['median_interval_rate_hz']:.2f} Hz", f"{ph['rate_error_percent']:+.3f} %",
                     "within 0.5 %"))
        rows.append(("real: tram rides, worst state", f"{ph['worst']}/{rl['tram_esp32']['worst']}", "", "", "OK"))
        for c in rl["cwru"]:
            rows.append((f"real: CWRU {c['file']} 1x", f"{c['one_x_hz']:.3f} Hz", "29.950 Hz",
                         f"{c['one_x_error_hz']:+.3f}", "within 0.2 Hz"))
            rows.append((f"real: CWRU {c['file']} bearing", str(c["bearing_defect"]), "", "", "named as seeded"))
        for q in rl["washer"]["plateaus"]:
            rows.append((f"real: washer {q['hz']} Hz plateau tracked", f"{q['within_0.3_hz_percent']:.0f} %", "",
                         "", ">= 90 % within 0.3 Hz"))
    k = run("soak.py")
    if k:
        rows.append(
            ("soak: 1 h sim -> analysis -> recorder", f"{k['blocks_lost']} lost", f"x{k['time_scale']:g}", "", "0 lost")
        )
        for n, g in k["rss_growth_mb"].items():
            rows.append((f"soak: RSS growth {n}", f"{g:+.1f} MB", "start of run", "", "< 10 MB"))
    w = max(len(r[0]) for r in rows) if rows else 10
    print(f"{'figure':<{w}} | {'ours':>12} | {'baseline':>16} | {'ratio':>6} | target")
    print("-" * (w + 60))
    for r in rows:
        print(f"{r[0]:<{w}} | {r[1]:>12} | {r[2]:>16} | {r[3]:>6} | {r[4]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
