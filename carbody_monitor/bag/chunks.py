"""Reading an MCAP file chunk by chunk into numpy arrays: no Python object per message.

A recorded hour of per-sample ``sensor_msgs/Imu`` is 22 million messages; one Python object each is what
limits a reader to ~10^5 messages a second. Here each chunk (the summary's chunk index) is decompressed once
(zstd/lz4, the CRC of its records checked against the chunk's ``uncompressed_crc``: the general reader's
:func:`~carbody_monitor.bag.mcap_records.chunk_records`; the summary the one the bag's other readers use,
:meth:`~carbody_monitor.bag.reader.Bag.summary_of`), each
wanted channel's ``MessageIndex`` record (after the chunk: ``(log_time, offset)`` pairs) is read as one numpy
array, and the messages of a channel whose records all have one length — a driver's Imu, our blocks — are
gathered into a 2-D ``uint8`` array (one row per message) by fancy indexing; records of other lengths come as
:class:`~carbody_monitor.bag.reader.RawMessage` objects. Why our own code: the ``mcap`` reader yields one
Python message per record. The MCAP layout used (specification, "Records"):

    record      opcode u8, length u64, body
    Chunk 0x06  message_start_time u64, message_end_time u64, uncompressed_size u64, uncompressed_crc u32,
                compression (u32 length + text), records length u64, records
    Message 0x05 channel_id u16, sequence u32, log_time u64, publish_time u64, data
    MessageIndex 0x07 channel_id u16, records (u32 byte length, then (log_time u64, offset u64) pairs)

:func:`chunk_batches` returns None when the file is not eligible (no summary or chunk index, a compression it
does not know, message indexes that do not account for every message the summary counts); the caller then
reads the general way. A chunk whose CRC or decompression fails raises :class:`ChunkError` — the caller
starts again on the general reader, which counts what was lost.
"""

from __future__ import annotations

import dataclasses
import mmap
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Chunk
from numpy.typing import NDArray

from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.mcap_records import MESSAGE_HEADER, OP_CHUNK, chunk_records, stream, u64
from carbody_monitor.bag.mcap_summary import SummaryOf, read_summary
from carbody_monitor.bag.reader import RawMessage


class ChunkError(BagError):
    """A chunk that does not decompress or whose CRC does not match: read the file the general way."""


@dataclasses.dataclass
class Fixed:
    """A channel's messages of one chunk, all of one length: times and sequence numbers as arrays, the data
    where they start in the chunk's records (gather the bytes a decoder needs: :meth:`column`, :meth:`rows`)."""

    log_time_ns: NDArray[np.uint64]
    sequence: NDArray[np.uint32]
    records: NDArray[np.uint8]  # the chunk's decompressed records
    starts: NDArray[np.int64]  # where each message's data starts in them
    size: int  # bytes of each message's data

    def column(self, at: int, width: int) -> NDArray[np.uint8]:
        """Bytes ``at`` to ``at + width`` of every message's data: (messages, width), gathered as rows of the
        records seen as overlapping ``width``-byte rows (one copy a message, not an index array a byte)."""
        rec = self.records
        if rec.size < width:  # no message can hold them: only an empty set of messages
            return rec[self.starts[:, None] + np.arange(at, at + width)]  # type: ignore[no-any-return]
        every = np.ndarray((rec.size - width + 1, width), np.uint8, rec, 0, (1, 1))
        return every[self.starts + at]  # type: ignore[no-any-return]  # out of range: IndexError, as a gather's

    def scalar(self, at: int, dtype: str) -> NDArray[Any]:
        """The ``dtype`` value at byte ``at`` of every message's data: one gather of one element a message."""
        return scalars(self.records, self.starts + at, dtype)

    def rows(self) -> NDArray[np.uint8]:
        """Every message's data: (messages, size)."""
        return self.column(0, self.size)

    def part(self, run: slice) -> Fixed:
        """The messages ``run`` of these (views of the arrays, the same records)."""
        return Fixed(self.log_time_ns[run], self.sequence[run], self.records, self.starts[run], self.size)


@dataclasses.dataclass
class ChunkBatch:
    fixed: dict[str, Fixed]  # topic -> its messages
    other: list[RawMessage]  # messages of other lengths and small topics, in log-time order
    first_ns: int  # log time of the chunk's first stored message of the wanted topics (the reader's first)


COMPRESSIONS = ("", "zstd", "lz4")  #: what :func:`~carbody_monitor.bag.mcap_records.chunk_records` opens


def chunk_batches(path: str | Path, topics: Iterable[str], min_fixed: int = 64,
                  summary_of: SummaryOf = read_summary) -> Iterator[ChunkBatch] | None:
    """The chunks of ``path`` as :class:`ChunkBatch` es of the wanted ``topics``, in file order (see the module
    doc); None when the file is not eligible. A topic with fewer than ``min_fixed`` messages in a chunk comes
    as RawMessages; ``summary_of`` reads the file's summary (a bag's keeps the one it read)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            summary = summary_of(mm)  # the footer and the summary CRC checked, as the general reader does
    except (OSError, ValueError):  # unreadable, or empty (mmap of 0 bytes)
        return None
    if summary is None or not summary.chunk_indexes or summary.statistics is None:
        return None
    wanted = set(topics)
    chans = {cid: ch for cid, ch in summary.channels.items() if ch.topic in wanted}
    schema = {cid: summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else ""
              for cid, ch in chans.items()}
    if any(ci.compression not in COMPRESSIONS for ci in summary.chunk_indexes):
        return None
    indexed = {cid for ci in summary.chunk_indexes for cid in ci.message_index_offsets}
    if any(n and cid not in indexed for cid, n in summary.statistics.channel_message_counts.items()):
        return None  # messages the chunk indexes do not point to (not in a chunk)
    return _batches(path, summary, chans, schema, min_fixed)


def _batches(path: Path, summary: Any, chans: dict[int, Any], schema: dict[int, str],
             min_fixed: int) -> Iterator[ChunkBatch]:
    with open(path, "rb") as fh:
        for ci in summary.chunk_indexes:  # in file order (read_summary sorts them)
            ids = [cid for cid in ci.message_index_offsets if cid in chans]
            if not ids:
                continue
            fh.seek(ci.chunk_start_offset)
            raw = fh.read(ci.chunk_length + ci.message_index_length)
            yield _batch(path, raw, _records(raw, ci, path), ci, ids, chans, schema, min_fixed)


def _indexes(path: Path, raw: bytes, ci: Any, ids: list[int]) -> list[NDArray[Any]]:
    """The ``MessageIndex`` entries of each of the channels ``ids``, as read (not sorted): (entries, 2) uint64,
    log time then offset (plain columns: a structured array's fields cost a call each to reach)."""
    out = []
    for cid in ids:
        at = ci.message_index_offsets[cid] - ci.chunk_start_offset
        if raw[at] != 0x07:
            raise ChunkError(f"{path}: message index of channel {cid} at {at + ci.chunk_start_offset}")
        n_bytes = int.from_bytes(raw[at + 11:at + 15], "little")
        out.append(np.frombuffer(raw, "<u8", n_bytes // 16 * 2, at + 15).reshape(-1, 2))
    return out


def _batch(path: Path, raw: bytes, records: memoryview, ci: Any, ids: list[int], chans: dict[int, Any],
           schema: dict[int, str], min_fixed: int) -> ChunkBatch:
    """One chunk's messages of the channels ``ids``. The index entries of all of them are checked and their
    records' lengths gathered in one pass, then cut per channel: a chunk of a second holds a few messages a
    channel, where numpy's cost is its calls, not their size."""
    rec = np.frombuffer(records, np.uint8)
    idxs = _indexes(path, raw, ci, ids)
    every = np.concatenate(idxs) if len(idxs) > 1 else idxs[0]
    if not every.size:
        return ChunkBatch({}, [], 0)
    offsets = every[:, 1]
    first_ns = int(every[int(offsets.argmin()), 0])  # the first stored wanted message's
    # the offsets are uint64: one past the records (2**63 and above too) is caught by the largest
    if int(offsets.max()) + MESSAGE_HEADER > rec.size:
        bad = next(cid for cid, i in zip(ids, idxs, strict=True)
                   if i.size and int(i[:, 1].max()) + MESSAGE_HEADER > rec.size)
        raise ChunkError(f"{path}: a message index of channel {bad} points outside its chunk")
    off_all = offsets.astype(np.int64)
    lengths_all = scalars(rec, off_all + 1, "<u8")
    fixed: dict[str, Fixed] = {}
    other: list[RawMessage] = []
    lo = 0
    for cid, idx in zip(ids, idxs, strict=True):
        hi = lo + idx.shape[0]
        off, lengths, t = off_all[lo:hi], lengths_all[lo:hi], idx[:, 0]
        lo = hi
        if t.size > 1 and bool((t[1:] < t[:-1]).any()):  # in log-time order (stored order, almost always)
            order = np.argsort(t, kind="stable")
            off, lengths = off[order], lengths[order]
        topic, kind = chans[cid].topic, schema[cid]
        if off.size >= min_fixed and lengths.min() == lengths.max():
            n = int(lengths[0]) - (MESSAGE_HEADER - 9)
            if n < 0 or int(off.max()) + MESSAGE_HEADER + n > rec.size:
                raise ChunkError(f"{path}: a message of channel {cid} reaches past its chunk")
            fixed[topic] = Fixed(scalars(rec, off + 15, "<u8"), scalars(rec, off + 11, "<u4"), rec,
                                 off + MESSAGE_HEADER, n)
        else:
            for o, ln in zip(off.tolist(), lengths.tolist(), strict=True):
                r = records[o + 9:o + 9 + ln]
                other.append(RawMessage(topic, kind, u64(r, 6), u64(r, 14),
                                        int.from_bytes(r[2:6], "little"), bytes(r[22:])))
    other.sort(key=lambda m: m.log_time_ns)
    return ChunkBatch(fixed, other, first_ns)


def _records(raw: bytes, ci: Any, path: Path) -> memoryview:
    """The chunk's records, decompressed and checked against its CRC (the general reader's own function)."""
    if raw[0] != OP_CHUNK:
        raise ChunkError(f"{path}: no chunk at {ci.chunk_start_offset}")
    try:
        chunk = Chunk.read(stream(raw[9:9 + u64(raw, 1)]))
    except Exception:
        raise ChunkError(f"{path}: chunk at {ci.chunk_start_offset} does not decode") from None
    data, why = chunk_records(chunk)
    if data is None:
        raise ChunkError(f"{path}: chunk at {ci.chunk_start_offset}: {why}")
    return memoryview(data)


def scalars(rec: NDArray[np.uint8], starts: NDArray[np.int64], dtype: str) -> NDArray[Any]:
    """The ``dtype`` values at byte offsets ``starts`` of ``rec`` (any alignment): ``rec`` seen as overlapping
    values, one at every byte (stride 1), and gathered — not ``itemsize`` bytes gathered per value."""
    dt = np.dtype(dtype)
    if rec.size < dt.itemsize:
        return np.empty(0, dt)
    every = np.ndarray((rec.size - dt.itemsize + 1,), dt, rec, 0, (1,))
    return every[starts]  # type: ignore[no-any-return]  # out of range: IndexError (offsets checked by the caller)
