"""The batched MCAP file writer writes what the mcap library's writer writes, and batches what it writes one by one."""

from __future__ import annotations

import io

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from carbody_monitor.bag.mcap_writer import McapFileWriter
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.writer import BagWriter


def _messages(n: int) -> list[tuple[int, int, bytes, int]]:
    """(channel 1 or 2, log time ns, data, sequence): lengths vary, channel 2 every third message."""
    return [(2 if k % 3 == 0 else 1, 1000 + 7 * k, bytes([k % 251]) * (10 + k % 17), k) for k in range(n)]


def _library(buf: io.BytesIO, compression: str, msgs: list[tuple[int, int, bytes, int]]) -> None:
    w = Writer(buf, chunk_size=20000, compression=CompressionType.ZSTD if compression else CompressionType.NONE)
    w.start(profile="ros2", library="test")
    s = w.register_schema("a/msg/B", "ros2msg", b"float64 x")
    w.add_metadata("m", {"k": "v"})
    w.register_channel(topic="/a", message_encoding="cdr", schema_id=s, metadata={"q": "1"})
    w.register_channel(topic="/b", message_encoding="cdr", schema_id=s, metadata={})
    for k, (c, t, d, q) in enumerate(msgs):
        w.add_message(channel_id=c, log_time=t, data=d, publish_time=t, sequence=q)
        if k == len(msgs) // 2:
            w.add_metadata("m2", {"k": "w"})
            w.flush()
    w.finish()


def _ours(buf: io.BytesIO, compression: str, msgs: list[tuple[int, int, bytes, int]], batch: int = 1) -> None:
    w = McapFileWriter(buf, chunk_size=20000, compression=compression)
    w.start(profile="ros2", library="test")
    s = w.add_schema("a/msg/B", "ros2msg", b"float64 x")
    w.add_metadata("m", {"k": "v"})
    w.add_channel("/a", "cdr", s, {"q": "1"})
    w.add_channel("/b", "cdr", s, {})
    k = 0
    while k < len(msgs):
        run = [msgs[k]]
        while batch > 1 and len(run) < batch and k + len(run) <= len(msgs) // 2 and msgs[k + len(run)][0] == run[0][0]:
            run.append(msgs[k + len(run)])  # a batch is one channel's consecutive messages, up to the mid-file flush
        if len(run) == 1:
            w.add_message(run[0][0], run[0][1], run[0][2], run[0][3])
        else:
            w.add_messages(run[0][0], [m[1] for m in run], [m[2] for m in run], [m[3] for m in run])
        k += len(run)
        if k - 1 == len(msgs) // 2:
            w.add_metadata("m2", {"k": "w"})
            w.flush()
    w.finish()


@pytest.mark.parametrize("compression", ["", "zstd"])
def test_the_file_is_byte_for_byte_what_the_mcap_library_writes(compression):
    """Same calls, same bytes: schemas and channels in the chunk, metadata between chunks, a chunk closed by size
    and by flush, message indexes, the summary with its offsets, statistics and CRC."""
    msgs = [*_messages(5000), (1, 2**64 - 1, b"late", 0)]  # MCAP times are uint64: the last one there is
    a, b = io.BytesIO(), io.BytesIO()
    _library(a, compression, msgs)
    _ours(b, compression, msgs)
    assert len(b.getvalue()) > 100_000 and b.getvalue() == a.getvalue()


def test_batches_are_read_back_by_the_mcap_reader_with_their_crcs_and_indexes():
    msgs = [m for m in _messages(3000) if m[0] == 1] + [m for m in _messages(3000) if m[0] == 2]  # 2 runs
    buf = io.BytesIO()
    _ours(buf, "zstd", msgs, batch=300)
    buf.seek(0)
    reader = make_reader(buf, validate_crcs=True)
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 3000 and summary.statistics.channel_message_counts == {1: 2000, 2: 1000}
    assert len(summary.chunk_indexes) >= 3  # by size and by the flush
    got = [(c.id, m.log_time, m.data, m.sequence) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert got == [(c, t, d, q) for c, t, d, q in msgs]  # stored in the order written
    buf.seek(0)
    by_time = [m.log_time for _, _, m in make_reader(buf, validate_crcs=True).iter_messages()]  # through the indexes
    assert by_time == sorted(t for _, t, _, _ in msgs)


def test_a_batch_of_mismatched_lengths_is_refused():
    w = McapFileWriter(io.BytesIO(), compression="")
    with pytest.raises(ValueError, match="2 log times, 1 messages"):
        w.add_messages(1, [1, 2], [b"x"], [0, 1])


@pytest.mark.parametrize("split", [0.0, 0.05])
def test_a_bags_batches_store_what_its_messages_one_by_one_store(tmp_path, split):
    """BagWriter.write_batch against write: the same messages, counts and times in the bag (with a split
    duration, file by file as one by one)."""
    topics = ["/accel/floor", "/accel/center"]
    rows = [(topics[k % 2], 10**9 + k * 500_000, bytes([k % 200]) * 40, k + 1) for k in range(600)]

    def write(path, batched):
        with BagWriter(path, compression="zstd", flush_period_s=0.1, split_duration_s=split) as w:
            for t in topics:
                w.add_topic(t, "std_msgs/msg/Float32MultiArray")
            for start in range(0, len(rows), 50):
                chunk = rows[start:start + 50]
                for t in topics:
                    mine = [r for r in chunk if r[0] == t]
                    if batched:
                        w.write_batch(t, [r[1] for r in mine], [r[2] for r in mine], [r[3] for r in mine])
                    else:
                        for r in mine:
                            w.write(t, r[1], r[2], r[3])
        return open_bag(path)

    one, batch = write(tmp_path / "one", False), write(tmp_path / "batch", True)
    assert len(batch.files) == len(one.files) == (1 if split == 0 else 6)
    key = sorted((m.topic, m.log_time_ns, m.sequence, m.data) for m in batch.messages())
    assert key == sorted((m.topic, m.log_time_ns, m.sequence, m.data) for m in one.messages()) and len(key) == 600
    assert {t: m.count for t, m in batch.topics.items()} == {t: m.count for t, m in one.topics.items()}
