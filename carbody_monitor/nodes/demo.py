"""The main job: a train runs, an underframe fan's unbalance grows, the monitor notices, the evidence is recorded.

``carbody-monitor demo`` starts ``sim_node``, ``analysis_node`` and ``recorder_node`` as separate
processes (as a launch file would) in an isolated DDS domain, at an accelerated time scale with
``/clock``, watches ``/diagnostics`` and ``sim/truth`` while it runs, then stops every process
(also on Ctrl-C) and reports: the peaks found and attributed, when WARN and ERROR fired against
when the true unbalance crossed the thresholds, the estimate against the truth, the floor's
weighted RMS, and where the bag and the figures are.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.model.scenarios import scenario

MONITORED = "ventilator_980"


class Proc:
    """A node process with its log file."""

    def __init__(self, name: str, module: str, params: dict[str, Any], log_dir: Path) -> None:
        self.name = name
        cmd = [sys.executable, "-m", module, "--ros-args"]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={v}"]
        self.log = open(log_dir / f"{name}.log", "w")  # noqa: SIM115 - closed in stop()
        self.p = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    def stop(self, timeout: float = 15.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.log.close()
        return int(self.p.returncode or 0)


def _f(values: dict[str, str], key: str) -> float:
    try:
        return float(values.get(key, "nan"))
    except ValueError:
        return math.nan


class Watcher:
    """A probe node collecting the diagnostics, the truth, the clock and the floor PSD."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float32MultiArray, Float64

        self.context = Context()
        # keep Python's own SIGINT handling: Ctrl-C must reach run_demo's clean-up as KeyboardInterrupt
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("demo_watcher", context=self.context)
        self.exec = SingleThreadedExecutor(context=self.context)
        self.exec.add_node(self.node)
        self.t0: float | None = None
        self.t = 0.0
        self.speed = math.nan
        self.diag: dict[str, tuple[int, str, dict[str, str]]] = {}
        self.series: list[dict[str, Any]] = []
        self.truth: list[tuple[float, float]] = []
        self.psd_first: np.ndarray | None = None
        self.psd_last: np.ndarray | None = None
        self.peaks_first: list[tuple[float, str]] = []
        n = self.node
        n.create_subscription(Clock, "/clock", self._on_clock, 10)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        n.create_subscription(DiagnosticArray, "sim/truth", self._on_truth, 10)
        n.create_subscription(Float64, "vehicle/speed", self._on_speed, 10)
        n.create_subscription(Float32MultiArray, "psd/floor", self._on_psd, 10)

    def _on_speed(self, m: Any) -> None:
        self.speed = m.data * 3.6

    def _on_clock(self, m: Any) -> None:
        t = m.clock.sec + m.clock.nanosec * 1e-9
        if self.t0 is None:
            self.t0 = t
        self.t = t - self.t0

    def _on_diag(self, msg: Any) -> None:
        for s in msg.status:
            level = s.level[0] if isinstance(s.level, bytes) else int(s.level)
            self.diag[s.name] = (level, s.message, {kv.key: kv.value for kv in s.values})
        item = self.diag.get(f"equipment/{MONITORED}")
        if item is not None:
            v = item[2]
            self.series.append(
                {
                    "t": self.t,
                    "status": v.get("state", "OK"),
                    "amplitude": _f(v, "amplitude_equipment_ms2"),
                    "estimate": _f(v, "unbalance_gm"),
                }
            )

    def _on_truth(self, msg: Any) -> None:
        for s in msg.status:
            if s.hardware_id == MONITORED:
                self.truth.append((self.t, _f({kv.key: kv.value for kv in s.values}, "unbalance_gm")))

    def _on_psd(self, msg: Any) -> None:
        arr = np.asarray(msg.data, dtype=float)
        if self.psd_first is None and self.t > 30:
            self.psd_first = arr
            self.peaks_first = self.peaks("accel/floor")
        self.psd_last = arr

    def peaks(self, channel: str, n: int = 6) -> list[tuple[float, str]]:
        v = self.diag.get(channel, (0, "", {}))[2]
        out = []
        for i in range(n):
            if f"peak{i}_hz" in v:
                src, h = v[f"peak{i}_source"], int(v.get(f"peak{i}_harmonic", "0") or 0)
                out.append((_f(v, f"peak{i}_hz"), src if not h else f"{src} {h}x"))
        return out

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.exec.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy

        self.exec.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _first(series: list[dict[str, Any]], states: tuple[str, ...]) -> float | None:
    return next((r["t"] for r in series if r["status"] in states), None)


def _crossing(truth: list[tuple[float, float]], level: float) -> float | None:
    return next((t for t, u in truth if u > level), None)


def run_demo(
    duration_s: float = 900.0,
    out: str | Path = "out",
    time_scale: float = 20.0,
    studies: bool = True,
    scenario_name: str = "demo-growth",
) -> dict[str, Any]:
    """Run the pipeline for ``duration_s`` simulated seconds; returns the report (also out/demo_report.json)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    bag = out / "demo_bag"
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    os.environ.setdefault("ROS_DOMAIN_ID", str(30 + os.getpid() % 60))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    sc = scenario(scenario_name).scaled(duration_s)
    ap = load_analysis_params()
    baseline_s = min(ap.baseline_s, 0.6 * sc.unbalance_points[1][0]) if sc.unbalance_points else ap.baseline_s
    watcher = Watcher()
    procs: list[Proc] = []
    report: dict[str, Any] = {}
    try:
        procs.append(
            Proc(
                "analysis_node",
                "carbody_monitor.nodes.analysis_node",
                {"use_sim_time": "true", "car": sc.car, "monitored": sc.monitored, "baseline_s": baseline_s},
                logs,
            )
        )
        procs.append(
            Proc(
                "recorder_node",
                "carbody_monitor.nodes.recorder_node",
                {"use_sim_time": "true", "output": str(bag), "compression": "zstd"},
                logs,
            )
        )
        time.sleep(2.0)  # let the monitor and the recorder subscribe before data flows
        procs.append(
            Proc(
                "sim_node",
                "sim_node.node",
                {
                    "scenario": scenario_name,
                    "scenario_duration_s": duration_s,
                    "time_scale": time_scale,
                    "block_size": 1024,
                    "track_points": 1 << 20,
                },
                logs,
            )
        )
        (logs / "pids.txt").write_text("".join(f"{p.name} {p.p.pid}\n" for p in procs))
        last_print = 0.0
        wall_limit = time.monotonic() + duration_s / time_scale * 3 + 60
        while watcher.t < duration_s and time.monotonic() < wall_limit:
            watcher.spin(0.5)
            for p in procs:
                if p.p.poll() is not None:
                    raise RuntimeError(f"{p.name} exited early (code {p.p.returncode}); see {logs / (p.name + '.log')}")
            if time.monotonic() - last_print >= 3.0 and watcher.t0 is not None:
                last_print = time.monotonic()
                print(_progress_line(watcher), file=sys.stderr, flush=True)
        report = _report(watcher, sc, baseline_s, ap, out, bag)
    finally:
        for p in reversed(procs):  # the simulator first, then the monitor and the recorder
            p.stop()
        watcher.close()
    if studies:
        from carbody_monitor.figures import study_figure
        from carbody_monitor.model.parameters import load_vehicle_config
        from carbody_monitor.model.studies import STUDIES, run_study, validation_time_history

        cfg = load_vehicle_config()
        for name in STUDIES:
            r = run_study(name, cfg)
            study_figure(r, out / f"study_{name}.png", validation_time_history(cfg) if name == "validation" else None)
        report["figures"] += [str(out / f"study_{n}.png") for n in STUDIES]
    (out / "demo_report.json").write_text(json.dumps(report, indent=2, default=str))
    return report


def _progress_line(w: Watcher) -> str:
    item = w.diag.get(f"equipment/{MONITORED}", (0, "", {}))
    truth = w.truth[-1][1] if w.truth else math.nan
    peaks = ", ".join(f"{f:.1f} Hz {s}" for f, s in w.peaks("accel/floor", 4))
    states = " ".join(
        f"{name.split('/', 1)[1]}={v[2].get('state', '?')}"
        for name, v in sorted(w.diag.items())
        if name.startswith("equipment/") and v[2].get("frequency_hz", "nan") != "nan"
    )
    return (
        f"t={w.t:6.0f} s  v={w.speed:5.0f} km/h  {MONITORED}: est {_f(item[2], 'unbalance_gm'):5.2f} g*m "
        f"(true {truth:5.2f})  [{states}]  floor: {peaks}"
    )


def _report(w: Watcher, sc: Any, baseline_s: float, ap: Any, out: Path, bag: Path) -> dict[str, Any]:
    from carbody_monitor.figures import psd_figure, trend_figure

    warn_level = 4.0 * ap.growth_ratio
    error_level = ap.limit_gm * (1 + ap.error_margin)
    first_warn = _first(w.series, ("WARN", "ERROR"))
    first_error = _first(w.series, ("ERROR",))
    growth_start = sc.unbalance_points[1][0] if len(sc.unbalance_points) > 1 else None
    item = w.diag.get(f"equipment/{MONITORED}", (0, "", {}))[2]
    truth_end = w.truth[-1][1] if w.truth else math.nan
    floor = w.diag.get("accel/floor", (0, "", {}))[2]
    figures = []
    if w.psd_last is not None:
        n = w.psd_last.size
        f = np.arange(n) * (ap.sample_rate_hz / (2 * (n - 1)))
        sel = f <= 120
        psd = {"floor, early": w.psd_first[sel]} if w.psd_first is not None else {}
        psd["floor, late"] = w.psd_last[sel]
        peaks = {"floor, early": w.peaks_first, "floor, late": w.peaks("accel/floor")}
        figures.append(str(psd_figure(f[sel], psd, peaks, out / "demo_floor_psd.png", "floor PSD early and late")))
    if w.series:
        trends = {
            MONITORED: {
                "t": [r["t"] for r in w.series],
                "amplitude": [r["amplitude"] for r in w.series],
                "status": [r["status"] for r in w.series],
                "estimate": [r["estimate"] for r in w.series],
            }
        }
        figures.append(str(trend_figure(trends, out / "demo_trend.png", f"{MONITORED}: 1x trend and alarm states")))
    attributed = {ch: w.peaks(f"accel/{ch}") for ch in ("floor", "center", "equipment")}
    return {
        "scenario": sc.name,
        "simulated_s": w.t,
        "baseline_s": baseline_s,
        "growth_starts_s": growth_start,
        "true_crosses_warn_level_s": _crossing(w.truth, warn_level),
        "true_crosses_error_level_s": _crossing(w.truth, error_level),
        "warn_level_gm": warn_level,
        "error_level_gm": error_level,
        "first_warn_s": first_warn,
        "first_error_s": first_error,
        "alarm_before_growth": first_warn is not None and growth_start is not None and first_warn < growth_start,
        "estimate_gm": _f(item, "unbalance_gm"),
        "true_gm": truth_end,
        "floor_weighted_rms_ms2": _f(floor, "weighted_rms_ms2"),
        "peaks": attributed,
        "bag": str(bag),
        "figures": figures,
    }


def format_report(r: dict[str, Any]) -> str:
    def s(v: Any) -> str:
        return "never" if v is None else f"{v:.0f} s"

    lines = [
        f"demo {r['scenario']}: {r['simulated_s']:.0f} s simulated at 300 km/h",
        "peaks found and attributed:",
    ]
    for ch, peaks in r["peaks"].items():
        lines.append(f"  {ch:<9} " + ", ".join(f"{f:.2f} Hz {src}" for f, src in peaks))
    lines += [
        f"unbalance of {MONITORED}: grows from {s(r['growth_starts_s'])}; true value crosses "
        f"{r['warn_level_gm']:.1f} g*m at {s(r['true_crosses_warn_level_s'])} and "
        f"{r['error_level_gm']:.1f} g*m at {s(r['true_crosses_error_level_s'])}",
        f"monitor: first WARN at {s(r['first_warn_s'])}, first ERROR at {s(r['first_error_s'])}"
        + ("  (ALARM BEFORE THE GROWTH)" if r["alarm_before_growth"] else ""),
        f"estimate at the end: {r['estimate_gm']:.2f} g*m, truth {r['true_gm']:.2f} g*m",
        f"floor ISO 2631-1 Wk-weighted RMS: {r['floor_weighted_rms_ms2']:.4f} m/s2",
        f"bag: {r['bag']}",
        "figures: " + ", ".join(r["figures"]),
    ]
    return "\n".join(lines)
