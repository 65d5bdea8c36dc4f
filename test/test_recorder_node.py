"""recorder_node over real rclpy: closed bags on SIGINT/SIGTERM, recovery after kill -9, no loss at 50x."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from rosutil import start, stop

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.recover import recover
from carbody_monitor.bag.rosbag2_rules import check_bag
from carbody_monitor.contract import CustomKey, channel_of

FAST_SIM = ("track_points:=262144",)


def wait_for_messages(path: Path, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        f = path / f"{path.name}_0.mcap"
        if f.is_file() and f.stat().st_size > 200_000:
            return
        time.sleep(0.2)
    raise AssertionError(f"{path}: recorder wrote nothing")


def block_sequences(bag_path: Path) -> dict[str, list[int]]:
    seqs: dict[str, list[int]] = {}
    for m in open_bag(bag_path).messages():
        if channel_of(m.topic) is not None:
            seqs.setdefault(m.topic, []).append(m.sequence)
    return seqs


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_leaves_a_closed_bag_and_nothing_lost_at_50x(tmp_path, sig):
    out = tmp_path / "rec"
    sim = start("sim_node", *FAST_SIM, "time_scale:=50.0", "block_size:=256")
    rec = start("recorder_node", f"output:={out}")
    try:
        wait_for_messages(out)
        time.sleep(3.0)
    finally:
        rec.send_signal(sig)
        code, _, err = stop(rec)
        stop(sim)
    assert code == 0, err
    assert (out / "metadata.yaml").is_file()
    seqs = block_sequences(out)
    assert set(seqs) == {"/accel/floor", "/accel/center", "/accel/equipment"}
    for topic, s in seqs.items():
        # everything sent from the first block recorded on is in the bag: contiguous publication sequence
        assert s == list(range(s[0], s[0] + len(s))), f"{topic}: lost {s[-1] - s[0] + 1 - len(s)} blocks"
        assert len(s) > 1000  # 50x real time = 400 blocks/s per channel, for a few seconds
    info = open_bag(out)
    assert float(info.custom_data["carbody_monitor.sample_rate_hz"]) == 2048.0
    assert "carbody_monitor.vehicle_config" in info.custom_data
    assert check_bag(out) == []  # what ros2 bag info / play decode (rosbag2 jazzy rules)


def test_kill_9_then_recover_keeps_all_but_the_last_second(tmp_path):
    out = tmp_path / "rec"
    sim = start("sim_node", *FAST_SIM, "time_scale:=1.0", "block_size:=256")
    rec = start("recorder_node", f"output:={out}", "flush_period_s:=1.0")
    try:
        wait_for_messages(out, timeout=60)
        time.sleep(4.0)
        rec.kill()  # SIGKILL: no chance to close anything
        rec.wait()
        t_kill = time.time()
    finally:
        stop(sim)
    assert not (out / "metadata.yaml").exists()
    fixed = tmp_path / "fixed"
    res = recover(out, fixed)
    assert res["messages"] > 0 and (fixed / "metadata.yaml").is_file()
    seqs = block_sequences(fixed)
    last_ns = max(m.log_time_ns for m in open_bag(fixed).messages())
    # chunks are flushed every second: at most about one second (plus discovery jitter) is lost
    assert t_kill - last_ns * 1e-9 < 2.0
    for s in seqs.values():
        assert s == list(range(s[0], s[0] + len(s)))
    assert check_bag(fixed) == []


def test_a_bag_recorded_from_a_1024_hz_simulator_is_labelled_1024_hz(tmp_path):
    out = tmp_path / "rec1024"
    # the recorder's own parameter says 2048 Hz: the label must come from the stream
    rec = start("recorder_node", f"output:={out}", "sample_rate_hz:=2048.0")
    time.sleep(1.0)
    sim = start("sim_node", *FAST_SIM, "time_scale:=20.0", "sample_rate_hz:=1024.0", "block_size:=128")
    try:
        wait_for_messages(out)
    finally:
        stop(rec)
        stop(sim)
    bag = open_bag(out)
    assert float(bag.custom_data[CustomKey.SAMPLE_RATE_HZ]) == 1024.0
    assert bag.custom_data[CustomKey.RATE_SOURCE] == "stream_info"
    assert bag.scan()["/accel/stream_info"].count >= 1
