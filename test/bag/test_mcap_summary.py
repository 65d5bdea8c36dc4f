"""The summary section as our reader reads it: what the mcap library reads, from fewer calls, once per bag file."""

from __future__ import annotations

import mmap
import struct
from io import BytesIO

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import ChunkIndex
from testpaths import ROOT

from carbody_monitor.bag import mcap_summary
from carbody_monitor.bag.mcap_summary import chunk_index, metadata_records, read_summary
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.offline import analyze as offline_analyze

BAG = ROOT / "bags" / "unbalance-growth"


@pytest.fixture()
def shipped():
    with open(next(BAG.glob("*.mcap")), "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        yield fh, mm


def test_the_summary_is_the_mcap_librarys(shipped):
    fh, mm = shipped
    ours = read_summary(mm)
    fh.seek(0)
    reader = make_reader(fh)
    lib = reader.get_summary()
    assert ours is not None and lib is not None
    assert sorted(ours.chunk_indexes, key=lambda c: c.chunk_start_offset) == ours.chunk_indexes
    assert ours.chunk_indexes == sorted(lib.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(ours.chunk_indexes) > 10 and len(ours.chunk_indexes[0].message_index_offsets) >= 2
    assert ours.channels == lib.channels and ours.schemas == lib.schemas and ours.statistics == lib.statistics
    assert ours.metadata_indexes == lib.metadata_indexes
    assert metadata_records(mm, ours) == list(reader.iter_metadata())


def _body(offsets: dict[int, int], compression: bytes) -> bytes:
    pairs = b"".join(struct.pack("<HQ", c, o) for c, o in offsets.items())
    return (struct.pack("<QQQQI", 10, 20, 30, 40, len(pairs)) + pairs + struct.pack("<QI", 50, len(compression))
            + compression + struct.pack("<QQ", 60, 70))


@pytest.mark.parametrize(("offsets", "compression"), [({}, b""), ({1: 99, 65535: 2**64 - 1}, b"zstd")])
def test_a_chunk_index_reads_as_the_library_reads_it(offsets, compression):
    body = _body(offsets, compression)
    assert chunk_index(body) == ChunkIndex.read(ReadDataStream(BytesIO(body)))


@pytest.mark.parametrize("cut", [1, 9, 12, 20])
def test_a_cut_chunk_index_is_refused(cut):
    with pytest.raises((struct.error, ValueError)):
        chunk_index(_body({1: 99}, b"zstd")[:-cut])


def test_a_map_that_is_not_whole_entries_is_refused():
    body = bytearray(_body({1: 99}, b""))
    body[32:36] = struct.pack("<I", 9)
    with pytest.raises(ValueError, match="entries are 10"):
        chunk_index(bytes(body))


def test_a_bags_analysis_reads_each_files_summary_once(monkeypatch):
    calls = []
    real = mcap_summary.read_summary

    def counted(mm):
        calls.append(len(mm))
        return real(mm)

    import carbody_monitor.bag.reader as reader_module

    monkeypatch.setattr(reader_module, "read_summary", counted)
    bag = open_bag(BAG)
    bag.scan()
    assert len(calls) == len(bag.files) == 1
    r = offline_analyze.analyze_bag(str(BAG))  # its topics, its stream description, its chunks
    assert r.report.items and len(calls) == 2  # one more: this analysis's own bag
