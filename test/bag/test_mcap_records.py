"""A chunk's records: decompressed and CRC-checked once when two readers of a bag ask for the same chunk, and only
ever for the same bytes."""

from __future__ import annotations

import zlib

import pytest
import zstandard
from mcap.records import Chunk

from carbody_monitor.bag import mcap_records
from carbody_monitor.bag.mcap_records import chunk_records
from carbody_monitor.offline import analyze as offline_analyze
from carbody_monitor.offline.dataset import write_dataset

RECORDS = bytes(range(256)) * 40


def _chunk(records: bytes = RECORDS, crc: int | None = None, data: bytes | None = None) -> Chunk:
    return Chunk(message_start_time=0, message_end_time=1, uncompressed_size=len(records),
                 uncompressed_crc=zlib.crc32(records) if crc is None else crc, compression="zstd",
                 data=zstandard.ZstdCompressor().compress(records) if data is None else data)


@pytest.fixture()
def decompressions(monkeypatch):
    calls: list[int] = []
    real = mcap_records._decompressed

    def counted(chunk, check_crc):
        calls.append(chunk.uncompressed_size)
        return real(chunk, check_crc)

    monkeypatch.setattr(mcap_records, "_decompressed", counted)
    monkeypatch.setattr(mcap_records, "_LAST", [])
    return calls


def test_a_one_chunk_bag_is_decompressed_once_by_its_analysis(tmp_path, decompressions):
    """The stream description (the first message, general reader) and the chunk reader read the same chunk."""
    bag = write_dataset("unbalance-growth", tmp_path / "b", 6.0, seed=3, progress=False)
    r = offline_analyze.analyze_bag(str(bag))
    assert r.report.items and len(decompressions) == 1


def test_the_same_chunk_twice_is_the_same_records_from_one_decompression(decompressions):
    a, b = chunk_records(_chunk()), chunk_records(_chunk())
    assert a == b == (RECORDS, "") and len(decompressions) == 1


def test_other_bytes_under_the_same_header_are_decompressed_and_judged_again(decompressions):
    good = _chunk()
    assert chunk_records(good) == (RECORDS, "")
    other = bytearray(good.data)
    other[len(other) // 2] ^= 0xFF
    data, why = chunk_records(_chunk(data=bytes(other)))
    assert data is None and why, "a damaged copy was given the sound chunk's records"
    assert len(decompressions) == 2


def test_records_read_without_their_crc_are_not_given_to_a_reader_that_checks_it(decompressions):
    wrong = _chunk(crc=zlib.crc32(RECORDS) ^ 1)
    assert chunk_records(wrong, check_crc=False) == (RECORDS, "")
    assert chunk_records(wrong) == (None, "chunk CRC mismatch")
    assert len(decompressions) == 2
