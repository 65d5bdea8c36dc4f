"""End to end: one short demo, and the same answer on every path that reads its data.

sim_node -> analysis_node -> recorder_node live (the demo); the bag analysed offline (``analyze``); the bag
replayed by player_node into a fresh analysis_node; the bag as a fleet row (``fleet analyze``'s unit of work).
All four must agree: the same car, the same peaks and sources, the same item states, first WARN/ERROR within
one analysis interval of data time, estimates within 1 %.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosutil import Probe, start, stop

from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.rosbag2_rules import check_bag
from carbody_monitor.demo.run import format_report, run_demo
from carbody_monitor.fleet.rows import analyze_one
from carbody_monitor.offline.analyze import analyze_bag
from carbody_monitor.wire.report_status import task_of

INTERVAL_S = load_analysis_params().analysis_interval_s
ITEMS = ("ventilator_980", "transformer_fan", "motor_fan", "air_conditioner")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    return run_demo(duration_s=240.0, out=tmp_path_factory.mktemp("demo"), time_scale=25.0, studies=False)


def replay(bag: str, config: str) -> dict[str, dict[str, str]]:
    """The last /diagnostics statuses of a fresh analysis_node fed by player_node (bag time on /clock)."""
    last: dict[str, dict[str, str]] = {}
    with Probe() as probe:

        def on(msg):
            for s in msg.status:
                last[task_of(s.name)] = {kv.key: kv.value for kv in s.values} | {"_message": s.message}

        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on, 100)
        node = start("analysis_node", "use_sim_time:=true", args=(), params_file=config)
        try:
            assert probe.spin_until(lambda: probe.node.count_subscribers("/accel/floor") >= 1, 60.0)
            player = start("player_node", f"bag:={bag}", "clock:=true", "rate:=10.0", "exclude:=[/diagnostics]")
            try:
                probe.spin_until(lambda: player.poll() is not None, 120.0)
                assert player.returncode == 0, stop(player)[2]
            finally:
                stop(player)
            # the node's report of the bag's last analysis (data time, not a wall-clock wait)
            end = analyze_bag(bag, config).report.data_time_s
            probe.spin_until(lambda: float(last.get("vehicle/model", {}).get("data_time_s", "0")) >= end, 30.0)
        finally:
            code, _, err = stop(node)
        assert code == 0, err
    return last


def _peaks_of(status: dict[str, str], n: int = 6) -> list[tuple[float, str]]:
    out = []
    for i in range(n):
        if f"peak{i}_hz" not in status:
            break
        h = int(status[f"peak{i}_harmonic"])
        src = status[f"peak{i}_source"]
        out.append((float(status[f"peak{i}_hz"]), f"{src} {h}x" if h else src))
    return out


def _same_peaks(a: list[tuple[float, str]], b: list[tuple[float, str]]) -> None:
    assert [lab for _, lab in a] == [lab for _, lab in b]
    assert all(abs(fa - fb) < 0.01 for (fa, _), (fb, _) in zip(a, b, strict=True))


def _close_time(a: float | None, b: float | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and abs(a - b) <= INTERVAL_S)


def _num(v: str) -> float | None:
    x = float(v) if v not in ("", "nan") else math.nan
    return x if math.isfinite(x) else None


def test_live_offline_replayed_and_fleet_give_one_answer(demo):
    bag, config = demo["bag"], demo["analysis_config"]
    offline = analyze_bag(bag, config).to_json()
    played = replay(bag, config)
    rows = {r["item"]: r for r in analyze_one(bag, str(Path(bag).parent), None, config)}

    # the same car: what the simulator ran, what the bag says, what the replayed node and the fleet row use
    assert offline["car"] == "in_service" and offline["identity"]["car_id"] == "car01"
    assert played["vehicle/model"]["vehicle_car"] == "in_service"
    assert {r["vehicle_car"] for r in rows.values()} == {"in_service"}
    assert {r["car"] for r in rows.values()} == {"car01"}
    assert set(offline["equipment"]) == set(ITEMS) == set(rows) == set(demo["items"]) - {"ventilator_980/mount"}
    # the same data analysed to the same end
    assert float(played["vehicle/model"]["data_time_s"]) == pytest.approx(offline["data_time_s"])
    assert demo["items"]["ventilator_980"]["state"] == "ERROR"

    # the same peaks and sources on every channel
    for ch in ("floor", "center", "equipment"):
        off = [(p["frequency_hz"], p["source"] + (f" {p['harmonic']}x" if p["harmonic"] else ""))
               for p in offline["channels"][f"/accel/{ch}"]["peaks"][:6]]
        _same_peaks(off, [(p["frequency_hz"], p["source"]) for p in demo["peaks"][ch]])
        assert all(p["amplitude_ms2"] > 0 for p in demo["peaks"][ch])  # the report says how strong
        _same_peaks(off, _peaks_of(played[f"accel/{ch}"]))

    # the same states, alarm times within one analysis interval, estimates within 1 %
    for item in ITEMS:
        live, off, row = demo["items"][item], offline["equipment"][item], rows[item]
        rep = played[f"equipment/{item}"]
        assert live["state"] == off["confirmed_status"] == rep["status"] == row["status"], item
        for key in ("first_warn_s", "first_error_s"):
            assert _close_time(live[key], off[key]) and _close_time(_num(rep[key]), off[key]), (item, key)
            assert _close_time(off[key], None if math.isnan(row[key]) else row[key]), (item, key)
        u = off["unbalance_gm"]
        assert u is not None, item
        assert live["unbalance_gm"] == pytest.approx(u, rel=0.01)
        assert float(rep["unbalance_gm"]) == pytest.approx(u, rel=0.01)
        assert row["unbalance_gm"] == pytest.approx(u, rel=0.01)


def test_the_alarm_fires_after_the_growth_on_data_time(demo):
    r = demo
    growth = r["growth_starts_s"]
    assert growth == pytest.approx(64.0)  # 240 of the 900 s scenario, scaled to 240 s
    assert r["first_warn_s"] is not None and r["first_warn_s"] > growth and not r["alarm_before_growth"]
    assert r["first_error_s"] is not None and r["first_error_s"] >= r["true_crosses_error_level_s"]
    # the truth crosses the error level where the scenario says: 4 -> 14 g*m over 64..240 s, 4.8 g*m at 78.08 s
    assert r["true_crosses_error_level_s"] == pytest.approx(64 + 0.8 * 176 / 10, abs=0.05)
    assert abs(r["estimate_gm"] - r["true_gm"]) < 0.2 * r["true_gm"]
    assert "first WARN" in format_report(r) and "data time" in format_report(r)
    assert Path(r["figures"][0]).is_file() and Path(r["figures"][1]).is_file()


def test_the_demo_bag_is_what_was_simulated(demo):
    bag = open_bag(demo["bag"])
    topics = bag.scan()
    c = bag.custom_data
    assert c["carbody_monitor.vehicle_car"] == "in_service" and c["carbody_monitor.car"] == "car01"
    assert c["carbody_monitor.monitored"] == "ventilator_980"
    assert c["carbody_monitor.items"] == ",".join(ITEMS)
    assert topics["/accel/stream_info"].count == 1  # the latched description, recorded
    assert all(t.qos for t in topics.values()), {n: t.qos for n, t in topics.items() if not t.qos}
    assert "/rotor/ventilator_980" in topics and topics["/accel/floor"].count >= 479  # 240 s of 0.5 s blocks
    assert check_bag(demo["bag"]) == []


def test_ctrl_c_stops_every_process_and_closes_the_bag(tmp_path):
    out = tmp_path / "d"
    p = subprocess.Popen(
        [sys.executable, "-m", "carbody_monitor.cli", "demo", "--out", str(out), "--no-studies"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # interrupt once the demo reports simulated data flowing through the monitor (its first progress line)
    assert p.stderr is not None
    seen = []
    for line in p.stderr:
        seen.append(line)
        if line.startswith("t="):
            break
    assert p.poll() is None, "".join(seen)
    p.send_signal(signal.SIGINT)
    _, rest = p.communicate(timeout=60)
    err = "".join(seen) + rest
    assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err
    assert (out / "demo_bag" / "metadata.yaml").is_file()
    pids = [int(line.split()[1]) for line in (out / "logs" / "pids.txt").read_text().splitlines()]
    assert len(pids) == 3
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        raise AssertionError(f"process {pid} is still running")


@pytest.mark.slow
def test_three_demos_at_once_beside_a_busy_loop_answer_in_data_time(tmp_path):
    """Under CPU load the same scenario gives the same data-time answer: nothing moves with the wall clock."""
    import json

    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        procs = []
        for k in range(3):
            env = dict(os.environ, ROS_DOMAIN_ID=str(180 + k + int(os.environ["ROS_DOMAIN_ID"]) % 20 * 3))
            cmd = [sys.executable, "-m", "carbody_monitor.cli", "demo", "--duration", "240", "--time-scale", "20",
                   "--out", str(tmp_path / f"d{k}"), "--no-studies"]
            procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
        for p in procs:
            _, err = p.communicate(timeout=600)
            assert p.returncode == 0, err[-2000:]
    finally:
        busy.kill()
        busy.wait()
    reports = [json.loads((tmp_path / f"d{k}" / "demo_report.json").read_text()) for k in range(3)]
    for r in reports:
        assert r["simulated_s"] >= 239.5
        assert not r["alarm_before_growth"] and r["first_warn_s"] > r["growth_starts_s"]
        assert r["first_error_s"] is not None and r["first_error_s"] >= r["true_crosses_error_level_s"]
    block_s = 1024 / 2048
    for key in ("true_crosses_warn_level_s", "true_crosses_error_level_s", "growth_starts_s"):
        values = [r[key] for r in reports]
        assert max(values) - min(values) <= block_s, (key, values)
