"""Fixtures of the command-line tests: the fuzz tests' 6 s bag with its chunk map."""

from __future__ import annotations

import mmap

import pytest

from carbody_monitor.bag.mcap_summary import read_summary
from carbody_monitor.offline.dataset import write_dataset


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A 6 s bag, uncompressed chunks of ~1.5 s, and the message count of each chunk."""
    bag = write_dataset("validation-initial", tmp_path_factory.mktemp("fz") / "small", duration_s=6.0, seed=5,
                        compression="none", flush_period_s=1.0)
    f = next(bag.glob("*.mcap"))
    with open(f, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        summary = read_summary(mm)
        assert summary is not None and summary.statistics is not None
        chunks = []
        for ci in summary.chunk_indexes:
            n = 0
            for off in ci.message_index_offsets.values():
                length = int.from_bytes(mm[off + 1 : off + 9], "little")
                n += (length - 6) // 16
            chunks.append((ci.chunk_start_offset, ci.chunk_start_offset + 9 + ci.chunk_length - 9, n))
        total = summary.statistics.message_count
    assert sum(c[2] for c in chunks) == total and len(chunks) >= 3
    return bag, f.name, chunks, total


