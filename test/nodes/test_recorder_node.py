"""recorder_node over real rclpy: closed bags on SIGINT/SIGTERM, recovery after kill -9, no loss at 50x,
a full disk and a vanished folder stop it cleanly with an ERROR on /diagnostics."""

from __future__ import annotations

import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosutil import BIN, Probe, change_state, lifecycle_state, start, stop

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.recover import recover
from carbody_monitor.bag.rosbag2_rules import check_bag
from carbody_monitor.contract import CustomKey, channel_of

FAST_SIM = ("track_points:=262144",)


CHANNELS = ("/accel/floor", "/accel/center", "/accel/equipment")


def flushed_blocks(path: Path, topics: tuple[str, ...] = ("/accel/floor",)) -> int:
    """Blocks of the topic with fewest in the chunks the recorder has flushed so far (the file read as it is
    being written)."""
    f = path / f"{path.name}_0.mcap"
    if not f.is_file():
        return 0
    try:
        counts = dict.fromkeys(topics, 0)
        for m in open_bag(f).messages(list(topics)):
            counts[m.topic] += 1
        return min(counts.values())
    except Exception:  # the file's first bytes not written yet
        return 0


def wait_for_messages(path: Path, blocks: int = 20, timeout: float = 120.0,
                      topics: tuple[str, ...] = ("/accel/floor",)) -> None:
    """Until ``blocks`` blocks of every one of ``topics`` are flushed (a guard against a hang only: the condition
    is the data)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if flushed_blocks(path, topics) >= blocks:
            return
        time.sleep(0.2)
    raise AssertionError(f"{path}: recorder wrote {flushed_blocks(path, topics)} blocks, waited for {blocks}")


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
        # 50x real time: 400 blocks/s per channel; each channel's subscription may match at its own moment (one
        # matched 0.8 s after the others on a loaded machine), so every channel is waited for
        wait_for_messages(out, blocks=1000, topics=CHANNELS)
    finally:
        rec.send_signal(sig)
        code, _, err = stop(rec)
        stop(sim)
    assert code == 0, err
    assert (out / "metadata.yaml").is_file()
    seqs = block_sequences(out)
    assert set(seqs) == set(CHANNELS)
    for topic, s in seqs.items():
        # everything sent from the first block recorded on is in the bag: contiguous publication sequence
        assert s == list(range(s[0], s[0] + len(s))), f"{topic}: lost {s[-1] - s[0] + 1 - len(s)} blocks"
        assert len(s) > 1000  # 50x real time = 400 blocks/s per channel, for a few seconds
    info = open_bag(out)
    assert float(info.custom_data["carbody_monitor.sample_rate_hz"]) == 2048.0
    assert "carbody_monitor.vehicle_config" in info.custom_data
    assert check_bag(out) == []  # what ros2 bag info / play decode (rosbag2 jazzy rules)


def test_kill_9_then_recover_keeps_every_flushed_message(tmp_path):
    """After SIGKILL the flushed chunks hold a gap-free run of the stream, and recover makes a bag of it whole.
    (How much a kill loses in message time is the writer's own rule: test/bag/test_bag_io.py.)"""
    out = tmp_path / "rec"
    sim = start("sim_node", *FAST_SIM, "time_scale:=1.0", "block_size:=256")
    rec = start("recorder_node", f"output:={out}", "flush_period_s:=1.0")
    try:
        wait_for_messages(out, blocks=24)  # 3 s of data
        rec.kill()  # SIGKILL: no chance to close anything
        rec.wait()
    finally:
        stop(sim)
    assert not (out / "metadata.yaml").exists()
    in_file = sum(1 for _ in open_bag(out).messages())
    fixed = tmp_path / "fixed"
    res = recover(out, fixed)
    assert res["messages"] == in_file > 0 and (fixed / "metadata.yaml").is_file()
    for s in block_sequences(fixed).values():
        assert s == list(range(s[0], s[0] + len(s)))
    assert check_bag(fixed) == []


def test_a_bag_recorded_from_a_1024_hz_simulator_is_labelled_1024_hz(tmp_path):
    out = tmp_path / "rec1024"
    # the recorder's own parameter says 2048 Hz: the label must come from the stream
    rec = start("recorder_node", f"output:={out}", "sample_rate_hz:=2048.0")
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


def _start_limited(*params: str, file_size_limit: int) -> subprocess.Popen[str]:
    """recorder_node whose files may not grow beyond ``file_size_limit`` bytes: writes then fail as on a
    full disk (RLIMIT_FSIZE with SIGXFSZ ignored makes write() fail with EFBIG, an OSError like ENOSPC)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit, file_size_limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    cmd = [str(BIN / "recorder_node"), "--ros-args", *[a for p in params for a in ("-p", p)]]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=limit)


def _recorder_status(probe: Probe) -> dict[str, tuple[int, str]]:
    seen: dict[str, tuple[int, str]] = {}

    def cb(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.endswith("recorder_node: bag"):
                seen["bag"] = (s.level[0] if isinstance(s.level, bytes) else s.level, s.message)

    probe.node.create_subscription(DiagnosticArray, "/diagnostics", cb, 10)
    return seen


def test_a_full_disk_stops_the_recording_cleanly_with_an_error_and_a_readable_bag(tmp_path):
    out = tmp_path / "rec"
    sim = start("sim_node", *FAST_SIM, "time_scale:=20.0", "block_size:=256")
    # 3 MB: ~6 s of the 20x stream; room for chunks of up to the writer's 1 MiB (a recorder starved on a loaded
    # machine writes its backlog into one chunk: with 400 kB the first chunk did not fit, and the bag held 1 message)
    rec = _start_limited(f"output:={out}", "flush_period_s:=0.5", file_size_limit=3_000_000)
    try:
        with Probe() as probe:
            seen = _recorder_status(probe)
            assert probe.spin_until(lambda: seen.get("bag", (0, ""))[0] == 2, 60.0), seen
            assert "recording stopped" in seen["bag"][1] and "bag recover" in seen["bag"][1]
            probe.spin_for(1.5)
            assert rec.poll() is None, "the node keeps running after the failure"
            assert seen["bag"][0] == 2  # and keeps saying so
    finally:
        code, _, err = stop(rec)
        stop(sim)
    assert code == 0 and "Traceback" not in err, err
    got = sum(1 for _ in open_bag(out).messages())
    assert got > 100
    res = recover(out, tmp_path / "fixed")
    assert res["messages"] == got and check_bag(tmp_path / "fixed") == []


def test_a_vanished_output_folder_is_an_error_not_silent_loss(tmp_path):
    out = tmp_path / "rec"
    sim = start("sim_node", *FAST_SIM, "time_scale:=20.0", "block_size:=256")
    rec = start("recorder_node", f"output:={out}", "flush_period_s:=0.5")
    try:
        with Probe() as probe:
            seen = _recorder_status(probe)
            assert probe.spin_until(lambda: (out / "rec_0.mcap").is_file() and seen.get("bag", (9,))[0] == 0, 60.0)
            shutil.rmtree(out)
            assert probe.spin_until(lambda: seen["bag"][0] == 2, 10.0), seen
            assert "vanished" in seen["bag"][1]
            assert rec.poll() is None
    finally:
        code, _, err = stop(rec)
        stop(sim)
    assert code == 0 and "Traceback" not in err, err


@pytest.mark.parametrize("rounds", [4, pytest.param(10, marks=pytest.mark.slow)])
def test_kill_9_at_random_moments_always_leaves_a_recoverable_gap_free_bag(tmp_path, rounds):
    """Recorders killed at random moments, two at a time, each after its own number of flushed blocks (8 in CI,
    20 with the slow marker)."""
    rng = random.Random(913)
    sim = start("sim_node", *FAST_SIM, "time_scale:=4.0", "block_size:=256")
    recovered = []
    try:
        for rnd in range(rounds):
            outs = [tmp_path / f"k{rnd}_{i}" for i in range(2)]
            recs = [start("recorder_node", f"output:={o}", "flush_period_s:=0.5") for o in outs]
            after = [rng.randint(8, 60) for _ in recs]  # floor blocks flushed before the kill
            for i in sorted(range(len(recs)), key=lambda i: after[i]):
                wait_for_messages(outs[i], blocks=after[i])
                recs[i].kill()
            for o, rec in zip(outs, recs, strict=True):
                rec.communicate()
                in_file = sum(1 for _ in open_bag(o).messages())
                fixed = o.with_name(o.name + "_fixed")
                res = recover(o, fixed)
                assert res["messages"] == in_file and check_bag(fixed) == []
                for s in block_sequences(fixed).values():
                    assert s == list(range(s[0], s[0] + len(s)))
                recovered.append(res["messages"])
    finally:
        stop(sim)
    assert len(recovered) == 2 * rounds and min(recovered) > 0


def _diag(node, name: str, level: int):
    from diagnostic_msgs.msg import DiagnosticStatus

    msg = DiagnosticArray()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.status = [DiagnosticStatus(level=bytes([level]), name=name, message="test", hardware_id="x")]
    return msg


def test_event_mode_keeps_the_window_around_a_state_change_and_survives_kill_9(tmp_path):
    from carbody_monitor.onboard.events import ALARM

    arch = tmp_path / "archive"
    params = (f"archive:={arch}", "mode:=event", "pre_trigger_s:=2.0", "post_trigger_s:=2.0",
              "snapshot_period_s:=0.0", "flush_period_s:=0.5", "car_id:=car05", "train_id:=T17",
              "operating_hours:=1234.5")
    sim = start("sim_node", *FAST_SIM, "time_scale:=1.0", "block_size:=256")
    rec = start("recorder_node", *params)
    try:
        with Probe("event_probe") as probe:
            pub = probe.node.create_publisher(DiagnosticArray, "/diagnostics", 10)
            assert probe.spin_until(lambda: probe.node.count_subscribers("/diagnostics") >= 1, 30.0)
            probe.spin_for(4.0)  # the ring filling: the pre-trigger window
            pub.publish(_diag(probe.node, "analysis_node: ventilator_980", 0))
            probe.spin_for(0.5)
            pub.publish(_diag(probe.node, "analysis_node: ventilator_980", 1))  # OK -> WARN
            assert probe.spin_until(lambda: any(p.name.startswith(ALARM) and (p / "metadata.yaml").exists()
                                                for p in arch.iterdir()), 20.0)
            pub.publish(_diag(probe.node, "analysis_node: ventilator_980", 2))  # WARN -> ERROR: a second bag
            probe.spin_for(1.5)
            rec.kill()  # inside the second window
            rec.wait()
    finally:
        stop(sim)
    broken = [p for p in arch.iterdir() if p.is_dir() and not (p / "metadata.yaml").exists()]
    assert len(broken) == 1
    first = sorted(p for p in arch.iterdir() if (p / "metadata.yaml").exists())[0]
    bag = open_bag(first)
    custom = bag.custom_data
    assert custom[CustomKey.CAR] == "car05" and custom[CustomKey.TRAIN] == "T17"
    assert float(custom[CustomKey.OPERATING_HOURS]) >= 1234.5
    t_change = float(custom[CustomKey.EVENT_TRIGGERS].rsplit(" at ", 1)[1].split()[0])
    floor = [(m.log_time_ns * 1e-9, m.sequence) for m in bag.messages(["/accel/floor"])]
    # nothing outside [t-2 s, t+2 s] of message time; inside it a gap-free run of the stream, seconds of data
    assert t_change - 2.0 <= floor[0][0] and floor[-1][0] <= t_change + 2.0
    seqs = [q for _, q in floor]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert len(seqs) * 256 / 2048 >= 2.0  # 8 blocks/s of the stream in a 4 s window
    assert check_bag(first) == []
    # restart on the same archive: the killed bag is rebuilt, everything readable
    rec = start("recorder_node", *params)
    try:
        end = time.monotonic() + 20
        while time.monotonic() < end and not all((p / "metadata.yaml").exists() for p in arch.iterdir()
                                                 if p.is_dir()):
            time.sleep(0.2)
    finally:
        code, _, err = stop(rec)
    assert code == 0, err
    bags = [p for p in arch.iterdir() if p.is_dir()]
    assert len(bags) == 2 and all(check_bag(p) == [] for p in bags), err  # the killed bag rebuilt at start


@pytest.mark.parametrize("executor", ["batched", "single", "events"])
def test_the_lifecycle_recorder_records_only_while_active(tmp_path, executor):
    """autostart:=false: nothing until configure (the bag is opened then) and activate; deactivate stops the
    recording, and the bag holds exactly the messages published while active — with the queues taken in batches
    (the default: the messages queued at a transition are taken in the state they came in), one callback per
    message, and on rclpy's events executor (which passes no message info: services, timers and raw subscriptions
    all served from C++)."""
    from lifecycle_msgs.msg import Transition
    from std_msgs.msg import Float64

    out = tmp_path / "rec"
    rec = start("recorder_node", f"output:={out}", "autostart:=false", "topics:=['/vehicle/speed']",
                "discovery_period_s:=0.2", f"executor:={executor}")
    try:
        with Probe("lifecycle_probe") as probe:
            pub = probe.node.create_publisher(Float64, "/vehicle/speed", 100)
            assert lifecycle_state(probe, "recorder_node") == "unconfigured" and not out.exists()

            def send(values: list[float]) -> None:
                for v in values:
                    pub.publish(Float64(data=v))
                    probe.spin_for(0.02)

            probe.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
            send([1.0, 2.0])  # unconfigured: not recorded
            assert change_state(probe, "recorder_node", Transition.TRANSITION_CONFIGURE)
            assert out.is_dir() and lifecycle_state(probe, "recorder_node") == "inactive"
            send([3.0])  # inactive: not recorded
            assert change_state(probe, "recorder_node", Transition.TRANSITION_ACTIVATE)
            probe.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
            probe.spin_for(1.0)
            send([10.0, 11.0, 12.0])
            probe.spin_for(1.0)
            assert change_state(probe, "recorder_node", Transition.TRANSITION_DEACTIVATE)
            send([4.0, 5.0])  # deactivated: not recorded
            assert lifecycle_state(probe, "recorder_node") == "inactive"
            assert change_state(probe, "recorder_node", Transition.TRANSITION_CLEANUP)  # closes the bag
    finally:
        code, _, err = stop(rec)
    assert code == 0, err
    from carbody_monitor.wire.messages import decode_float64

    msgs = list(open_bag(out).messages(["/vehicle/speed"]))
    assert [decode_float64(m.data) for m in msgs] == [10.0, 11.0, 12.0]
    # the publication sequence numbers come with the message info, which the events executor does not pass
    assert [m.sequence > 0 for m in msgs] == [executor != "events"] * 3
    assert check_bag(out) == []


def test_on_the_events_executor_a_topic_seen_before_its_best_effort_publisher_is_recorded(tmp_path):
    """The events executor passes no message info, so a subscription cannot switch its QoS later: a topic the
    recorder subscribes before any publisher exists must match a best-effort one (a GNSS speed driver)."""
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Float64

    from carbody_monitor.wire.messages import decode_float64

    out = tmp_path / "rec"
    with Probe("early_probe") as probe:  # the topic exists (a subscription) before any publisher
        probe.node.create_subscription(Float64, "/vehicle/speed", lambda m: None, qos_profile_sensor_data)
        rec = start("recorder_node", f"output:={out}", "topics:=['/vehicle/speed']", "discovery_period_s:=0.2",
                    "executor:=events")
        try:
            assert probe.spin_until(lambda: probe.node.count_subscribers("/vehicle/speed") >= 2, 30.0)
            probe.spin_for(1.0)  # the recorder has subscribed, seeing no publisher
            pub = probe.node.create_publisher(Float64, "/vehicle/speed", qos_profile_sensor_data)
            assert probe.spin_until(lambda: pub.get_subscription_count() >= 2, 20.0)
            for v in (1.0, 2.0, 3.0):
                pub.publish(Float64(data=v))
                probe.spin_for(0.1)
            probe.spin_for(1.0)
        finally:
            code, _, err = stop(rec)
    assert code == 0, err
    assert [decode_float64(m.data) for m in open_bag(out).messages(["/vehicle/speed"])] == [1.0, 2.0, 3.0]
