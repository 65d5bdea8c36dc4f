"""The car's event archive: exact pre/post windows, snapshots, a quota that is never exceeded and keeps alarm
bags over routine snapshots, and a consistent archive after kill -9 (bag/events.py, no ROS)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from testpaths import ROOT

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.rosbag2_rules import check_bag
from carbody_monitor.contract import CustomKey
from carbody_monitor.onboard.archive_disk import size_of
from carbody_monitor.onboard.events import ALARM, SNAPSHOT, EventArchive, EventSettings
from carbody_monitor.wire.messages import block_cdr, float64_cdr

NS = 1_000_000_000


def _archive(root, **kw):
    s = EventSettings(**{"snapshot_period_s": 0.0, "compression": "none", **kw})
    a = EventArchive(root, s, {CustomKey.CAR: "car05", CustomKey.TRAIN: "T17", CustomKey.ITEMS: "ventilator_980"})
    a.add_topic("/car05/accel/floor", "std_msgs/msg/Float32MultiArray")
    a.add_topic("/car05/accel/stream_info", "diagnostic_msgs/msg/DiagnosticArray", latched=True)
    a.add_topic("/car05/vehicle/speed", "std_msgs/msg/Float64")
    return a


def _feed(a, t0_s, t1_s, rate_hz=8.0, samples=256, events=(), speed_kmh=300.0, rng=None):
    """Blocks at ``rate_hz`` from t0 to t1 (s), a speed message per block, state changes at ``events``."""
    rng = rng or np.random.default_rng(0)
    pending = sorted(events)
    n0, n1 = round(t0_s * rate_hz), round(t1_s * rate_hz)
    for k in range(n0, n1):
        t = k * NS // int(rate_hz)
        while pending and pending[0][0] * NS <= t:
            ts, name, level = pending.pop(0)
            a.state(name, level, int(ts * NS))
        a.write("/car05/accel/floor", t, block_cdr(rng.standard_normal(samples).astype(np.float32)), k)
        a.write("/car05/vehicle/speed", t, float64_cdr(speed_kmh / 3.6), k)
        a.speed(speed_kmh / 3.6, t)
    a.tick(n1 * NS // int(rate_hz))


def _times(bag, topic):
    b = open_bag(bag)
    return [m.log_time_ns for m in b.messages([topic])]


def test_an_alarm_bag_holds_exactly_the_pre_and_post_window(tmp_path):
    a = _archive(tmp_path / "arch", pre_trigger_s=30.0, post_trigger_s=20.0)
    a.write("/car05/accel/stream_info", 0, b"\x00\x01\x00\x00" + bytes(12), 0)
    _feed(a, 0.0, 300.0, events=[(150.0, "/car05/analysis_node: ventilator_980", "WARN")])
    a.close()
    (bag,) = a.bags(ALARM)
    t = _times(bag, "/car05/accel/floor")
    expected = [k * NS // 8 for k in range(120 * 8, 170 * 8 + 1)]  # every block in [150-30, 150+20] s
    assert t == expected
    # the latched description is in the bag, stamped with the window's start
    assert _times(bag, "/car05/accel/stream_info") == [120 * NS]
    custom = open_bag(bag).custom_data
    assert custom[CustomKey.EVENT_KIND] == ALARM and "OK -> WARN" in custom[CustomKey.EVENT_TRIGGERS]
    assert custom[CustomKey.CAR] == "car05" and custom[CustomKey.TRAIN] == "T17"
    assert custom[CustomKey.ITEMS] == "ventilator_980"
    assert float(custom[CustomKey.OPERATING_HOURS]) == pytest.approx(150.0 / 3600, abs=1e-3)
    assert check_bag(bag) == []


def test_a_second_change_extends_the_bag_and_a_status_not_watched_does_nothing(tmp_path):
    a = _archive(tmp_path / "arch", pre_trigger_s=10.0, post_trigger_s=10.0)
    events = [(50.0, "/car05/analysis_node: ventilator_980", "WARN"), (55.0, "/car05/analysis_node: ventilator_980",
              "ERROR"), (80.0, "/car05/recorder_node: bag", "ERROR")]
    _feed(a, 0.0, 120.0, events=events)
    a.close()
    (bag,) = a.bags()
    t = _times(bag, "/car05/accel/floor")
    assert (t[0], t[-1]) == (40 * NS, 65 * NS)
    assert "WARN -> ERROR" in open_bag(bag).custom_data[CustomKey.EVENT_TRIGGERS]


def test_the_stale_statuses_of_a_monitor_starting_up_are_no_event_but_a_sensor_going_stale_is(tmp_path):
    a = _archive(tmp_path / "arch", pre_trigger_s=5.0, post_trigger_s=5.0)
    name = "/car05/analysis_node: accel/floor"
    _feed(a, 0.0, 60.0, events=[(0.5, name, "STALE"), (1.0, name, "STALE"), (3.0, name, "OK")])
    assert a.bags() == []  # STALE until the data came, then OK: the start-up
    _feed(a, 60.0, 120.0, events=[(90.0, name, "STALE")])  # the sensor stops reporting
    a.close()
    (bag,) = a.bags(ALARM)
    assert "OK -> STALE" in open_bag(bag).custom_data[CustomKey.EVENT_TRIGGERS]


def test_snapshots_are_taken_in_the_speed_band_once_per_period(tmp_path):
    a = _archive(tmp_path / "arch", snapshot_period_s=100.0, snapshot_duration_s=5.0, snapshot_speed_kmh=(250.0, 320.0))
    _feed(a, 0.0, 40.0, speed_kmh=200.0)  # out of the band: nothing
    assert a.bags() == []
    _feed(a, 40.0, 260.0, speed_kmh=300.0)  # due at 40 s, again at 140 s and 240 s
    a.close()
    snaps = a.bags(SNAPSHOT)
    assert len(snaps) == 3
    starts = [_times(b, "/car05/accel/floor")[0] for b in snaps]
    assert starts == [40 * NS, 140 * NS, 240 * NS]
    assert all(len(_times(b, "/car05/accel/floor")) == 5 * 8 + 1 for b in snaps)


def test_the_quota_is_never_exceeded_and_alarm_bags_outlive_snapshots(tmp_path):
    root = tmp_path / "arch"
    quota_mb = 2.5  # room for the 6 alarm bags (0.26 MB each) but not for the 12 snapshots (0.33 MB each) as well
    a = _archive(root, pre_trigger_s=4.0, post_trigger_s=4.0, snapshot_period_s=30.0, snapshot_duration_s=10.0,
                 quota_mb=quota_mb)
    worst = 0
    rng = np.random.default_rng(7)
    alarms = 0
    for cycle in range(12):  # each cycle: a snapshot (10 s) and, every other cycle, an alarm
        t0 = cycle * 40.0
        ev = [(t0 + 25.0, "/car05/analysis_node: x", "WARN" if cycle % 4 == 0 else "OK")] if cycle % 2 == 0 else []
        alarms += len(ev)
        for k in range(int(t0 * 8), int((t0 + 40.0) * 8)):
            t = k * NS // 8
            for ts, name, level in ev:
                if ts * NS <= t < ts * NS + NS // 8:
                    a.state(name, level, t)
            a.write("/car05/accel/floor", t, block_cdr(rng.standard_normal(1024).astype(np.float32)), k)
            a.speed(300 / 3.6, t)
            if k % 16 == 0:
                worst = max(worst, size_of(root))
    a.close()
    worst = max(worst, size_of(root))
    assert worst <= quota_mb * 1e6
    rep = a.report()
    assert rep["deleted_snapshot"] > 0 and rep["deleted_alarm"] == 0
    assert rep["alarm_bags"] == alarms and rep["quota_stops"] == 0
    for b in a.bags():
        assert check_bag(b) == []


def test_alarm_bags_go_oldest_first_when_only_alarms_are_left(tmp_path):
    root = tmp_path / "arch"
    a = _archive(root, pre_trigger_s=5.0, post_trigger_s=5.0, quota_mb=1.5)
    rng = np.random.default_rng(3)
    names = []
    for i in range(8):
        t0 = i * 30.0
        ev = [(t0 + 15.0, "/car05/analysis_node: x", "WARN" if i % 2 == 0 else "OK")]
        _feed(a, t0, t0 + 30.0, samples=2048, events=ev, rng=rng)
        names.extend(b.name for b in a.bags() if b.name not in names)
    a.close()
    kept = [b.name for b in a.bags()]
    assert a.deleted[ALARM] > 0 and kept == sorted(kept) and kept[-1] == max(names)
    assert set(kept) < set(names) and kept == names[-len(kept):]  # the newest survive
    assert size_of(root) <= 1.5e6


FEEDER = textwrap.dedent(
    """
    import sys, time, numpy as np
    sys.path.insert(0, {root!r})
    from carbody_monitor.onboard.events import EventArchive, EventSettings
    from carbody_monitor.wire.messages import block_cdr
    a = EventArchive({arch!r}, EventSettings(pre_trigger_s=2.0, post_trigger_s=1000.0, snapshot_period_s=0,
                                             compression="none", flush_period_s=0.25))
    a.add_topic("/accel/floor", "std_msgs/msg/Float32MultiArray")
    rng = np.random.default_rng(1)
    k = 0
    while True:
        t = k * 125_000_000
        if k == 40:
            a.state("/analysis_node: x", "WARN", t)
            print("event", flush=True)
        a.write("/accel/floor", t, block_cdr(rng.standard_normal(256).astype(np.float32)), k)
        k += 1
        time.sleep(0.005)
    """
)


def test_kill_9_during_an_event_leaves_a_consistent_archive_on_restart(tmp_path):
    arch = tmp_path / "arch"
    # a first, complete alarm bag from an earlier run
    a = _archive(arch, pre_trigger_s=1.0, post_trigger_s=1.0)
    _feed(a, 0.0, 10.0, events=[(5.0, "/car05/analysis_node: x", "WARN")])
    a.close()
    script = tmp_path / "feeder.py"
    script.write_text(FEEDER.format(root=str(ROOT), arch=str(arch)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "event"
    time.sleep(1.5)  # writing the open alarm bag, flushed every 0.25 s of message time
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    broken = [p for p in arch.iterdir() if p.is_dir() and not (p / "metadata.yaml").exists()]
    assert len(broken) == 1
    again = _archive(arch)
    assert again.disk.recovered == 1 and again.disk.unrecoverable == 0
    bags = again.bags()
    assert len(bags) == 2 and all(check_bag(b) == [] for b in bags)
    assert all(p.is_dir() and (p / "metadata.yaml").exists() for p in arch.iterdir() if p.is_dir())
    n = len(_times(broken[0], "/accel/floor"))
    assert n > 16  # the two seconds before the change and what was flushed after it
    assert again.closed_bytes == sum(size_of(b) for b in bags)


@pytest.mark.parametrize("quota_mb", [50.0, 0.9])
def test_batches_of_a_take_store_what_the_messages_one_by_one_store(tmp_path, quota_mb):
    """The recorder's takes (a topic's messages at once, write_batch) against write per message: the same bags, each
    with the same messages, the same operating hours and report — an alarm, a snapshot, and (0.9 MB) the quota
    reached inside a batch, with nothing left to delete."""
    rng = np.random.default_rng(3)
    blocks = [block_cdr(rng.standard_normal(2048).astype(np.float32)) for _ in range(8 * 60)]  # 8 kB each
    kw = {"pre_trigger_s": 5.0, "post_trigger_s": 10.0, "snapshot_period_s": 30.0, "snapshot_duration_s": 5.0,
          "quota_mb": quota_mb}
    archives = {"one": _archive(tmp_path / "one", **kw), "batch": _archive(tmp_path / "batch", **kw)}
    for name, a in archives.items():
        a.write("/car05/accel/stream_info", 0, b"\x00\x01\x00\x00" + bytes(12), 0)
        for take in range(60):  # 60 s in 1 s takes; 8 blocks/s and a speed per block
            ks = list(range(8 * take, 8 * take + 8))
            if take == 20:
                a.state("/car05/analysis_node: ventilator_980", "WARN", take * NS)
            for topic, datas in (("/car05/accel/floor", [blocks[k] for k in ks]),
                                 ("/car05/vehicle/speed", [float64_cdr(300 / 3.6)] * len(ks))):
                ts = [k * NS // 8 for k in ks]
                if name == "batch":
                    a.write_batch(topic, ts, datas, ks)
                else:
                    for t, d, q in zip(ts, datas, ks, strict=True):
                        a.write(topic, t, d, q)
            a.speed(300 / 3.6, take * NS)
        a.close()
    one, batch = archives["one"], archives["batch"]
    names = [b.name for b in one.bags()]
    assert [b.name for b in batch.bags()] == names and len(names) >= (1 if quota_mb < 1 else 2)
    for b1, b2 in zip(one.bags(), batch.bags(), strict=True):
        def key(bag):
            return [(m.topic, m.log_time_ns, m.sequence, m.data) for m in open_bag(bag).messages()]
        assert key(b2) == key(b1) and len(key(b1)) > 80
        assert check_bag(b2) == []
    assert batch.report() == one.report() and (one.report()["quota_stops"] > 0) == (quota_mb < 1)
