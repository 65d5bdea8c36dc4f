"""The records of an MCAP file as the damage-tolerant scanner (:mod:`carbody_monitor.bag.mcap_scan`) reads them.

A chunk's header and records (decompressed, CRC-checked, its length field checked against its content), the
message indexes that count what a chunk held, and the forward search for the next sound chunk after damage
(zero and sparse regions skipped a mebibyte at a time). The summary section is
:mod:`carbody_monitor.bag.mcap_summary`'s.
"""

from __future__ import annotations

import dataclasses
import mmap
import os
import re
import struct
import zlib
from collections.abc import Collection, Iterator
from io import BytesIO
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    Message,
    MessageIndex,
    Schema,
)

MAGIC = b"\x89MCAP0\r\n"
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8  #: a Message record before its data: opcode, length, channel, sequence, times
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x07, 0x08, 0x0B, 0x0C, 0x0D
OP_DATA_END = 0x0F
KNOWN = set(range(0x01, 0x10))
MAX_CHUNK_UNCOMPRESSED = 1 << 30  # a header claiming more is not believed (bounded memory on garbage)
MAX_CHUNK_RECORD = 1 << 30
COMPRESSIONS = (b"", b"zstd", b"lz4")
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, summary_crc
_ZERO = bytes(1 << 20)
_NONZERO = re.compile(rb"[^\x00]")


def u64(mm: mmap.mmap | bytes | memoryview, pos: int) -> int:
    return int(struct.unpack_from("<Q", mm, pos)[0])


def stream(buf: bytes) -> ReadDataStream:
    return ReadDataStream(BytesIO(buf))


_ZSTD: list[Any] = []


def _zstd() -> Any:
    """One zstd decompressor per process (making one per chunk cost a tenth of a chunk reader's time)."""
    if not _ZSTD:
        import zstandard

        _ZSTD.append(zstandard.ZstdDecompressor())
    return _ZSTD[0]


# The last chunk decompressed and CRC-checked: (compression, sizes and CRC, its compressed bytes, its records).
# The stream description reads a bag's first message and the chunk reader then reads every chunk; with rosbag2's
# 768 KiB chunks a short bag is one chunk, decompressed twice before this. Keyed by the chunk's exact bytes, it
# cannot give one file's records for another's; chunks above _LAST_MAX bytes are not kept.
_LAST_MAX = 8 << 20
_LAST: list[tuple[tuple[str, int, int], bytes, bytes]] = []


def chunk_records(chunk: Chunk, check_crc: bool = True) -> tuple[bytes | None, str]:
    """The uncompressed records of a chunk, or None and why not."""
    if chunk.uncompressed_size > MAX_CHUNK_UNCOMPRESSED:
        return None, f"chunk claims {chunk.uncompressed_size} bytes uncompressed"
    key = (chunk.compression, chunk.uncompressed_size, chunk.uncompressed_crc)
    last = _LAST[0] if _LAST else None  # one entry read once: another thread may replace it
    if last is not None and last[0] == key and last[1] == chunk.data:
        return last[2], ""
    data, why = _decompressed(chunk, check_crc)
    if data is not None and (check_crc or not chunk.uncompressed_crc) and chunk.compression and len(data) <= _LAST_MAX:
        _LAST[:] = [(key, bytes(chunk.data), data)]
    return data, why


def _decompressed(chunk: Chunk, check_crc: bool) -> tuple[bytes | None, str]:
    try:
        if chunk.compression == "zstd":
            data = _zstd().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(chunk.data)
        elif chunk.compression == "":
            data = chunk.data
        else:
            return None, f"unknown chunk compression {chunk.compression!r}"
    except Exception as exc:
        return None, f"chunk does not decompress ({type(exc).__name__})"
    if len(data) != chunk.uncompressed_size:
        return None, f"chunk holds {len(data)} bytes, its header says {chunk.uncompressed_size}"
    if check_crc and chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        return None, "chunk CRC mismatch"
    return data, ""


@dataclasses.dataclass
class ChunkRead:
    chunk: Chunk | None  # None: not even the header decodes
    data: bytes | None  # the uncompressed records when the chunk is sound
    why: str  # why it is not sound
    length: int  # bytes of record body to skip past it (the stated length, or the one its content implies)

    @property
    def sound(self) -> bool:
        return self.chunk is not None and self.data is not None


def parse_chunk(mm: mmap.mmap, pos: int, check_crc: bool = True) -> ChunkRead:
    """Decode the chunk record at ``pos``.

    A damaged length field (the issue's 2^31-1) does not lose an intact chunk: the length its own content
    implies (header + compression name + records length) is tried, and accepted when the CRC then matches.
    """
    size = len(mm)
    stated = u64(mm, pos + 1) if pos + 9 <= size else 0
    if pos + 9 + 32 > size:
        return ChunkRead(None, None, "truncated chunk header", stated)
    clen = struct.unpack_from("<I", mm, pos + 9 + 28)[0]
    if clen > 8 or pos + 9 + 32 + clen + 8 > size:
        return ChunkRead(None, None, "bad chunk header", stated)
    if mm[pos + 9 + 32 : pos + 9 + 32 + clen] not in COMPRESSIONS:
        return ChunkRead(None, None, "bad chunk header (compression name)", stated)
    if u64(mm, pos + 9 + 16) > MAX_CHUNK_UNCOMPRESSED:
        return ChunkRead(None, None, "bad chunk header (uncompressed size)", stated)
    implied = 32 + clen + 8 + u64(mm, pos + 9 + 32 + clen)
    first = None
    for length in dict.fromkeys((stated, implied)):  # the stated length first, then the implied one
        if pos + 9 + length > size or length < 32 + clen + 8 or length > MAX_CHUNK_RECORD:
            read = ChunkRead(None, None, f"record length {length} runs past the end of the file", length)
        else:
            try:
                chunk = Chunk.read(stream(mm[pos + 9 : pos + 9 + length]))
            except Exception as exc:
                read = ChunkRead(None, None, f"bad chunk header ({type(exc).__name__})", length)
            else:
                if 32 + clen + 8 + len(chunk.data) != length:
                    read = ChunkRead(chunk, None, "chunk record length disagrees with its content", length)
                else:
                    data, why = chunk_records(chunk, check_crc)
                    read = ChunkRead(chunk, data, why, length)
        if read.sound:
            return read
        first = first or read
    assert first is not None
    return first


class MalformedRecordError(Exception):
    """A record inside a chunk does not decode although the chunk's CRC matched."""


def inner(data: bytes) -> Iterator[Schema | Channel | Message]:
    """Records inside a sound chunk.

    The CRC only says the chunk is as written: a writer interrupted in the middle of adding a record (a
    signal in a Python writer) leaves a chunk whose CRC matches a half record. That is
    :class:`MalformedRecordError`, for the caller to count what the rest of the chunk held.
    """
    pos, end = 0, len(data)
    while pos < end:
        if end - pos < 9:
            raise MalformedRecordError(f"{end - pos} stray bytes at the end of the chunk")
        op, length = data[pos], u64(data, pos + 1)
        body = data[pos + 9 : pos + 9 + length]
        if len(body) != length:
            raise MalformedRecordError(f"a record at byte {pos} of the chunk runs past its end")
        try:
            if op == OP_MESSAGE:
                yield Message.read(stream(body), length)
            elif op == OP_SCHEMA:
                yield Schema.read(stream(body))
            elif op == OP_CHANNEL:
                yield Channel.read(stream(body))
        except MalformedRecordError:
            raise
        except Exception as exc:
            what = f"record 0x{op:02x} at byte {pos} of the chunk ({type(exc).__name__})"
            raise MalformedRecordError(what) from None
        pos += 9 + length


def skip_zeros(mm: mmap.mmap, pos: int, end: int, fd: int | None) -> int:
    """First non-zero byte at or after ``pos`` (``end`` if none), a mebibyte compared at a time.

    Holes of a sparse file (what a crash on some file systems leaves) are skipped without reading them,
    through ``lseek(SEEK_DATA)`` where the platform has it.
    """
    while pos < end:
        if fd is not None and hasattr(os, "SEEK_DATA"):
            try:
                pos = min(os.lseek(fd, pos, os.SEEK_DATA), end)
            except OSError:  # ENXIO: only a hole from here to the end
                return end
            if pos >= end:
                return end
        n = min(len(_ZERO), end - pos)
        block = mm[pos : pos + n]
        if block != _ZERO[:n]:
            m = _NONZERO.search(block)
            assert m is not None
            return pos + m.start()
        pos += n
    return end


def hole_after(fd: int | None, pos: int, end: int) -> int:
    """Start of the next hole of a sparse file after ``pos`` (``end`` when unknown)."""
    if fd is None or not hasattr(os, "SEEK_HOLE"):
        return end
    try:
        return min(os.lseek(fd, pos, os.SEEK_HOLE), end)
    except OSError:
        return end


def next_chunk(mm: mmap.mmap, start: int, end: int, chunk_starts: Collection[int] | None, fd: int | None) -> int:
    """Offset of the next sound record to read after damage at ``start``; ``end`` if there is none.

    ``chunk_starts``: where the summary's chunk indexes say every chunk starts (None without a summary: searched).
    """
    if chunk_starts is not None:  # exact: the chunk index knows where every chunk starts
        later = [c for c in chunk_starts if c >= start]
        return min(later) if later else end
    pos = start
    while pos < end:
        pos = skip_zeros(mm, pos, end, fd)
        window = min(end, pos + len(_ZERO), hole_after(fd, pos, end))  # search data, a mebibyte at a time
        hit = mm.find(bytes([OP_CHUNK]), pos, window)
        if hit < 0:
            pos = window
            continue
        if parse_chunk(mm, hit).sound:
            return hit
        pos = hit + 1
    return end


def message_indexes(mm: mmap.mmap, pos: int, end: int) -> tuple[dict[int, int], int]:
    """Message counts per channel from the message-index records at ``pos``, and the offset after them."""
    counts: dict[int, int] = {}
    while pos + 9 <= end and mm[pos] == OP_MESSAGE_INDEX:
        length = u64(mm, pos + 1)
        if pos + 9 + length > end:
            break
        try:
            idx = MessageIndex.read(stream(mm[pos + 9 : pos + 9 + length]))
        except Exception:
            break
        counts[idx.channel_id] = counts.get(idx.channel_id, 0) + len(idx.records)
        pos += 9 + length
    return counts, pos


def indexed_counts(mm: mmap.mmap, ci: ChunkIndex) -> dict[int, int] | None:
    """Messages per channel of an indexed chunk, from its message-index records; None if they are damaged."""
    counts: dict[int, int] = {}
    for channel, off in ci.message_index_offsets.items():
        if off + 9 > len(mm) or mm[off] != OP_MESSAGE_INDEX:
            return None
        length = u64(mm, off + 1)
        try:
            idx = MessageIndex.read(stream(mm[off + 9 : off + 9 + length]))
        except Exception:
            return None
        if idx.channel_id != channel:
            return None
        counts[channel] = len(idx.records)
    return counts


def after_is_sound(mm: mmap.mmap, pos: int, end: int) -> bool:
    """Is a chunk's stated length believable: does a sound record start right after it?"""
    if pos == end:
        return True
    if pos + 9 > end:
        return False
    op = mm[pos]
    if op == OP_MESSAGE_INDEX:
        return bool(message_indexes(mm, pos, end)[0]) or u64(mm, pos + 1) == 6
    if op == OP_CHUNK:
        return parse_chunk(mm, pos).sound
    return op in (OP_DATA_END, OP_METADATA, OP_SCHEMA, OP_CHANNEL) and pos + 9 + u64(mm, pos + 1) <= end


