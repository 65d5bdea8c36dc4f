"""End to end: sim_node -> analysis_node -> recorder_node; the alarm fires after the growth and not before."""

from __future__ import annotations

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.demo.run import format_report, run_demo


def test_short_demo_alarms_after_the_growth(tmp_path):
    r = run_demo(duration_s=240.0, out=tmp_path, time_scale=25.0, studies=False)
    assert r["simulated_s"] >= 235
    growth = r["growth_starts_s"]
    assert growth is not None and 50 < growth < 80
    assert r["first_warn_s"] is not None and r["first_warn_s"] > growth
    assert not r["alarm_before_growth"]
    assert r["first_error_s"] is not None and r["first_error_s"] >= r["true_crosses_error_level_s"]
    assert abs(r["estimate_gm"] - r["true_gm"]) < 0.2 * r["true_gm"]
    sources = {s for _, s in r["peaks"]["floor"]}
    assert {"ventilator_980 1x", "transformer_fan 1x", "motor_fan 1x"} <= sources
    bag = open_bag(r["bag"])
    topics = bag.scan()
    assert topics["/accel/floor"].count > 100 and "/diagnostics" in topics and "/sim/truth" in topics
    assert "first WARN" in format_report(r)
    assert (tmp_path / "demo_trend.png").is_file() and (tmp_path / "demo_floor_psd.png").is_file()


def test_ctrl_c_stops_every_process_and_closes_the_bag(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "d"
    p = subprocess.Popen(
        [sys.executable, "-m", "carbody_monitor.cli", "demo", "--out", str(out), "--no-studies"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    end = time.monotonic() + 60
    while time.monotonic() < end and not (out / "demo_bag" / "demo_bag_0.mcap").is_file():
        time.sleep(0.5)
    time.sleep(4.0)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err
    assert (out / "demo_bag" / "metadata.yaml").is_file()
    import os

    pids = [int(line.split()[1]) for line in (out / "logs" / "pids.txt").read_text().splitlines()]
    assert len(pids) == 3
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        raise AssertionError(f"process {pid} is still running")
