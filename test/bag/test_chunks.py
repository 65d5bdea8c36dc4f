"""The chunk reader: the same messages as the general reader, as arrays; a damaged chunk is found; and analyze
through it gives the answer the message reader gives, on blocks and on per-sample Imu, however the bag is chunked."""

from __future__ import annotations

import json
import mmap
import shutil
import subprocess
import sys

import numpy as np
import pytest
from testpaths import ROOT

from carbody_monitor.bag.chunks import ChunkError, chunk_batches
from carbody_monitor.bag.mcap_summary import read_summary
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.offline import analyze as offline_analyze
from carbody_monitor.offline.dataset import write_dataset


@pytest.fixture(scope="module")
def imu_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("chunks") / "imu"
    res = subprocess.run([sys.executable, "-m", "carbody_monitor.cli", "dataset", "unbalance-growth", "--format",
                          "imu", "--duration", "40", "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return out


def _topics(bag):
    return sorted(open_bag(bag).declared_counts())  # every topic metadata.yaml lists


@pytest.mark.parametrize("name", ["imu", "block"])
def test_the_chunks_hold_every_message_the_reader_reads_with_its_bytes_times_and_sequence(imu_bag, name):
    bag = imu_bag if name == "imu" else ROOT / "bags" / "unbalance-growth"
    topics = _topics(bag)
    mcap = next(bag.glob("*.mcap"))
    got = {}
    for b in chunk_batches(mcap, topics, min_fixed=1):
        for topic, f in b.fixed.items():
            rows = f.rows()
            got.setdefault(topic, []).extend(
                (int(t), int(s), bytes(r)) for t, s, r in zip(f.log_time_ns, f.sequence, rows, strict=True))
        for m in b.other:
            got.setdefault(m.topic, []).append((m.log_time_ns, m.sequence, m.data))
    want = {}
    for m in open_bag(bag).messages(topics):
        want.setdefault(m.topic, []).append((m.log_time_ns, m.sequence, m.data))
    assert set(got) == set(want)
    for topic in want:  # each topic in log-time order (the reader's order within a topic here)
        assert sorted(got[topic]) == sorted(want[topic]), topic
        assert len(got[topic]) == len(want[topic])


def _analyze(path, fast, window=None):
    orig = offline_analyze.feed_chunks
    if not fast:
        offline_analyze.feed_chunks = lambda *a, **k: None
    try:
        return offline_analyze.analyze_bag(str(path), window=window)
    finally:
        offline_analyze.feed_chunks = orig


@pytest.mark.parametrize("name", ["imu", "block", "parked", "imu-window", "block-window"])
def test_analyze_through_the_chunks_is_the_message_readers_answer(imu_bag, name):
    bag = {"imu": imu_bag, "block": ROOT / "bags" / "unbalance-growth",
           "parked": ROOT / "bags" / "parked-before-cleaning"}[name.split("-")[0]]
    window = (7.3, 33.1) if name.endswith("window") else None
    a, b = _analyze(bag, True, window), _analyze(bag, False, window)
    ja = json.dumps(a.to_json(trends=True), sort_keys=True, default=str)
    jb = json.dumps(b.to_json(trends=True), sort_keys=True, default=str)
    assert ja == jb


def test_a_damaged_chunk_is_found_and_the_bag_is_read_the_general_way_with_its_loss(tmp_path):
    bag = tmp_path / "bag"
    shutil.copytree(ROOT / "bags" / "unbalance-growth", bag)
    mcap = next(bag.glob("*.mcap"))
    from mcap.reader import make_reader

    with open(mcap, "rb") as fh:
        ci = make_reader(fh).get_summary().chunk_indexes[3]
    data = bytearray(mcap.read_bytes())
    data[ci.chunk_start_offset + ci.chunk_length // 2] ^= 0xFF  # inside the compressed records
    mcap.write_bytes(bytes(data))
    with pytest.raises(ChunkError):
        for _ in chunk_batches(mcap, _topics(bag)):
            pass
    r = offline_analyze.analyze_bag(str(bag))
    assert any("read message by message" in w for w in r.warnings)
    assert r.losses.to_json() and "nothing" not in r.losses.line()  # the general reader counted what was lost
    np.testing.assert_array_less(0, [len(r.report.items)])


def _small_mcap(path, times_a):
    """An uncompressed MCAP of two channels in one chunk: ``a`` at ``times_a`` (as given), ``b`` in order."""
    from carbody_monitor.bag.mcap_writer import McapFileWriter

    with open(path, "wb") as fh:
        w = McapFileWriter(fh, compression="")
        w.start("ros2", "test")
        sid = w.add_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
        a = w.add_channel("/a", "cdr", sid, {})
        b = w.add_channel("/b", "cdr", sid, {})
        for i, t in enumerate(times_a):
            w.add_message(a, t, bytes(12) + bytes([i]), sequence=i)
            w.add_message(b, 1000 + i, bytes(12), sequence=i)
        w.finish()
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        return make_reader(fh).get_summary().chunk_indexes[0]


def test_an_index_out_of_log_time_order_is_read_in_log_time_order(tmp_path):
    mcap = tmp_path / "x.mcap"
    _small_mcap(mcap, [50, 10, 30, 20])  # stored in this order; the reader gives log-time order
    (batch,) = list(chunk_batches(mcap, ["/a", "/b"], min_fixed=1))
    a = batch.fixed["/a"]
    assert a.log_time_ns.tolist() == [10, 20, 30, 50]
    assert a.rows()[:, -1].tolist() == [1, 3, 2, 0]  # each time with its own message
    assert a.sequence.tolist() == [1, 3, 2, 0]
    assert batch.fixed["/b"].log_time_ns.tolist() == [1000, 1001, 1002, 1003]
    assert batch.first_ns == 50  # the first message stored, as the message reader's first


@pytest.mark.parametrize("offset", [1 << 40, 1 << 63, (1 << 64) - 1])  # the last two: negative as int64
def test_an_index_pointing_outside_its_chunk_names_its_channel(tmp_path, offset):
    mcap = tmp_path / "x.mcap"
    ci = _small_mcap(mcap, [10, 20, 30])
    data = bytearray(mcap.read_bytes())
    at = ci.message_index_offsets[2] + 15 + 8  # channel /b's first entry's offset
    data[at : at + 8] = offset.to_bytes(8, "little")
    mcap.write_bytes(bytes(data))
    with pytest.raises(ChunkError, match="message index of channel 2 points outside its chunk"):
        list(chunk_batches(mcap, ["/a", "/b"], min_fixed=1))


def test_reports_skipped_between_epochs_change_nothing(monkeypatch):
    """The offline feed makes a report only after a new epoch (and the final one), and the chunk reader passes
    over the reports that would analyse nothing; making one every second as well, as the node does (here through
    the message reader, which steps through every report), gives the same analysis (a report changes nothing
    it reports on)."""
    bag = str(ROOT / "bags" / "unbalance-growth")
    skipped = offline_analyze.analyze_bag(bag).to_json()
    made = []
    orig = offline_analyze._Feed.report

    def every(self, now, final=False):
        r = orig(self, now, final)
        made.append(self.monitor.report(now) if r is None else r)
        return r

    monkeypatch.setattr(offline_analyze._Feed, "report", every)
    assert _analyze(bag, False).to_json() == skipped
    assert len(made) >= 39  # a report each second of the 40 s bag
    assert len({r.data_time_s for r in made}) < len(made) / 2  # most of them on an epoch already reported


def test_the_analysis_does_not_depend_on_how_the_bag_is_chunked(tmp_path):
    """The same dataset written as ``ros2 bag record`` chunks it (768 KiB, the default) and as the recorder does
    (a chunk a second) gives the same analysis, through the chunk reader as through the message reader."""
    def chunks(bag):
        with open(next(bag.glob("*.mcap")), "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            s = read_summary(mm)
            assert s is not None
            return len(s.chunk_indexes)

    big = write_dataset("unbalance-growth", tmp_path / "big", 30.0, seed=7, progress=False)
    small = write_dataset("unbalance-growth", tmp_path / "small", 30.0, seed=7, progress=False, flush_period_s=1.0)
    assert chunks(big) <= 3 and chunks(small) >= 30
    docs = [json.dumps(_analyze(b, fast).to_json(trends=True), sort_keys=True, default=str).replace(str(b), "BAG")
            for b in (big, small) for fast in (True, False)]
    assert docs[0] == docs[1] == docs[2] == docs[3]


def _altered_copy(src, dst, alter=None, late=None):
    """``src`` rewritten with chunks of ~5 s of its messages, each message's bytes through ``alter`` (with its
    index and its log time after the first message's, s); ``late``: (topic, s), that topic's messages received so
    much later, stored in the order received."""
    from carbody_monitor.bag.writer import BagWriter

    bag = open_bag(src)
    msgs = list(bag.messages())
    t0, (topic, delay_s) = msgs[0].log_time_ns, late or ("", 0.0)
    rows = [(m.log_time_ns + (round(delay_s * 1e9) if m.topic == topic else 0), k, m) for k, m in enumerate(msgs)]
    with BagWriter(dst, compression="zstd", flush_period_s=5.0, custom_data=bag.custom_data) as w:
        for t_ns, k, m in sorted(rows, key=lambda r: r[0]) if late else rows:
            if m.topic not in w.topics:
                t = bag.topics[m.topic]
                w.add_topic(m.topic, m.msgtype, t.qos, (t.schema_data.decode("utf-8", "replace"), ""))
            data = alter(m.topic, k, (m.log_time_ns - t0) * 1e-9, m.data) if alter else m.data
            w.write(m.topic, t_ns, data, m.sequence)
    return dst


def test_chunks_of_mixed_layouts_and_bad_values_give_the_message_readers_answer(tmp_path):
    """A chunk is decoded at once only when every message of a topic has one layout. Here some chunks hold
    messages of the same size in another layout (Float64MultiArrays of two values, not a rotor reference; blocks
    with another label), blocks that do not decode or declare another size, and refused values (a rotor frequency
    and a speed not finite): the chunk reader's answer is still the message reader's."""
    from carbody_monitor.contract import FLOAT64_ARRAY
    from carbody_monitor.wire.types import serialize, typestore

    types = typestore().types

    def two_values(x):
        dim = types["std_msgs/msg/MultiArrayDimension"](label="t_f_angle_but_two", size=2, stride=2)
        layout = types["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        return serialize(types[FLOAT64_ARRAY](layout=layout, data=np.array(x)), FLOAT64_ARRAY)

    refused: dict[str, int] = {}
    limits: dict[str, tuple[float, float]] = {}

    def alter(topic, k, t, data):
        late = t > 12.0  # the first chunks are left as recorded
        if topic.startswith("/rotor/") and late and k % 5 == 0:  # [t, f] with a longer label: the same size
            refused[topic] = refused.get(topic, 0) + 1
            return two_values(np.frombuffer(data, "<f8", 2, len(data) - 24))
        if topic.startswith("/rotor/") and k % 37 == 0:
            refused[topic] = refused.get(topic, 0) + 1
            return data[:-16] + np.array([np.nan], "<f8").tobytes() + data[-8:]
        if topic == "/vehicle/speed" and k % 41 == 0:
            return data[:4] + np.array([np.inf], "<f8").tobytes()
        if topic == "/accel/floor" and (3.0 < t < 4.5 or k % 23 == 0):  # clipped: runs at both extremes (a chunk's
            # grid of groups judges the first ones)
            n = int.from_bytes(data[-4 * 256 - 4 : -4 * 256], "little")
            x = np.frombuffer(data, "<f4", n, len(data) - 4 * n)
            lim = limits.setdefault(topic, tuple(np.quantile(x, [0.2, 0.8])))  # the sensor's range: one for all
            return data[: len(data) - 4 * n] + np.clip(x, *lim).astype("<f4").tobytes()
        if topic == "/accel/equipment" and k % 29 == 0:  # a sample not finite: the block dropped, the PSD restarted
            return data[:-8] + np.array([np.nan], "<f4").tobytes() + data[-4:]
        if topic == "/accel/floor" and late and k % 11 == 0:
            return data.replace(b"samples", b"sampleS", 1)
        if topic == "/accel/center" and late and k % 13 == 0:
            refused[topic] = refused.get(topic, 0) + 1
            return data[:4] + bytes([9]) + data[5:]  # nine dimensions: the bytes do not hold them
        if topic == "/accel/equipment" and late and k % 17 == 0:
            return data.replace((256).to_bytes(4, "little") * 2, (255).to_bytes(4, "little") * 2, 1)
        return data

    bag = _altered_copy(ROOT / "bags" / "unbalance-growth", tmp_path / "mixed", alter)
    fast, slow = (_analyze(bag, f) for f in (True, False))
    doc = json.dumps(fast.to_json(trends=True), sort_keys=True, default=str)
    assert doc == json.dumps(slow.to_json(trends=True), sort_keys=True, default=str)
    assert fast.losses.undecodable == refused and min(refused.values()) > 5
    channels = fast.to_json()["channels"]
    assert "malformed" in json.dumps(channels["/accel/equipment"])
    assert "nonfinite" in json.dumps(channels["/accel/equipment"]) and "clipped" in json.dumps(channels["/accel/floor"])


@pytest.mark.parametrize("case", ["chunks of many reports", "a chunk a second", "a channel restarting",
                                  "a channel received late"])
def test_the_chunk_reader_analyses_each_epoch_at_the_message_readers_report(tmp_path, monkeypatch, case):
    """The chunk reader holds blocks and speeds back and passes over the reports that would analyse nothing (in
    chunks of many reports, as ``ros2 bag record`` writes them, and of one; with a channel whose spectrum restarts
    after a block with a sample not finite, also received late, the others' epochs waiting for it): every epoch
    is still analysed at the report the message reader analyses it at, with the channels and the speed in the
    same state."""
    bag = write_dataset("unbalance-growth", tmp_path / "bag", 30.0, seed=7, progress=False,
                        **({"flush_period_s": 1.0} if case == "a chunk a second" else {}))
    if case in ("a channel restarting", "a channel received late"):
        def nan_block(topic, k, t, data):
            bad = topic == "/accel/equipment" and k % 97 == 0
            return data[:-8] + np.array([np.nan], "<f4").tobytes() + data[-4:] if bad else data

        # received late too: epochs queued for it that it passes on another grid (1 s: less than the epochs' step)
        late = ("/accel/equipment", 1.0) if case == "a channel received late" else None
        bag = _altered_copy(bag, tmp_path / "altered", nan_block, late)
    orig = offline_analyze._Feed.report
    made: list = []

    def record(self, now, final=False):
        r = orig(self, now, final)
        if r is not None:
            made.append((now, r.data_time_s, {c: (ch.data_time_s, ch.status) for c, ch in r.channels.items()},
                         r.speed_mps))
        return r

    monkeypatch.setattr(offline_analyze._Feed, "report", record)
    runs = []
    for fast in (True, False):
        made.clear()
        _analyze(bag, fast)
        runs.append(list(made))
    assert len(runs[0]) >= 4 and runs[0] == runs[1]
