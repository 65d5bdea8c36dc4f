"""The summary section of an MCAP file: read when the footer is intact and the summary's CRC holds, once per file.

Its schemas, channels, chunk indexes (parsed with ``struct``: :func:`chunk_index`), statistics and metadata
indexes. The readers of a file take a :data:`SummaryOf`: :func:`read_summary` itself, or a bag's, which reads
each file's once for its topics, its stream description and its chunks
(:meth:`carbody_monitor.bag.reader.Bag.summary_of`).
"""

from __future__ import annotations

import dataclasses
import mmap
import struct
import zlib
from collections.abc import Callable

from mcap.records import Channel, ChunkIndex, Footer, Metadata, MetadataIndex, Schema, Statistics

from carbody_monitor.bag.mcap_records import (
    FOOTER_SIZE,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    stream,
    u64,
)


@dataclasses.dataclass
class Summary:
    """The summary section, when the footer and the summary CRC are intact."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    chunk_indexes: list[ChunkIndex]
    statistics: Statistics | None
    start: int
    metadata_indexes: list[MetadataIndex] = dataclasses.field(default_factory=list)


_CHUNK_INDEX_HEAD = struct.Struct("<QQQQI")  # message start and end times, chunk offset and length, map bytes
_U64, _U32 = struct.Struct("<Q"), struct.Struct("<I")


def chunk_index(body: bytes | memoryview) -> ChunkIndex:
    """A ChunkIndex record's body, as ``mcap.records.ChunkIndex.read`` reads it (MCAP specification, "Chunk
    Index"), in a few ``struct`` calls where the library's reader makes one Python call per field and map
    entry (an hour's bag has 3600 chunk indexes). Raises ``struct.error`` or ValueError on a body too short or
    a map whose length is not a whole number of entries."""
    start, end, offset, length, n_map = _CHUNK_INDEX_HEAD.unpack_from(body, 0)
    if n_map % 10:
        raise ValueError(f"chunk index map of {n_map} bytes (entries are 10: a uint16 channel, a uint64 offset)")
    pos = _CHUNK_INDEX_HEAD.size
    flat = struct.unpack_from("<" + "HQ" * (n_map // 10), body, pos)
    pos += n_map
    (index_length,), (n_name,) = _U64.unpack_from(body, pos), _U32.unpack_from(body, pos + 8)
    pos += 12
    if pos + n_name > len(body):
        raise ValueError("chunk index compression name past the record's end")
    compression = bytes(body[pos : pos + n_name]).decode()
    compressed, uncompressed = struct.unpack_from("<QQ", body, pos + n_name)
    return ChunkIndex(
        message_start_time=start, message_end_time=end, chunk_start_offset=offset, chunk_length=length,
        message_index_offsets=dict(zip(flat[0::2], flat[1::2], strict=True)), message_index_length=index_length,
        compression=compression, compressed_size=compressed, uncompressed_size=uncompressed,
    )


SummaryOf = Callable[[mmap.mmap], "Summary | None"]  #: a file's summary from its map (read_summary, or kept)


def metadata_records(mm: mmap.mmap, summary: Summary) -> list[Metadata]:
    """The Metadata records the summary's metadata indexes point to (one that is not a Metadata record is
    a ValueError)."""
    out = []
    for mi in summary.metadata_indexes:
        if mm[mi.offset] != OP_METADATA:
            raise ValueError(f"metadata index points at opcode {mm[mi.offset]:#x} at {mi.offset}")
        n = u64(mm, mi.offset + 1)
        out.append(Metadata.read(stream(mm[mi.offset + 9 : mi.offset + 9 + n])))
    return out


def read_summary(mm: mmap.mmap) -> Summary | None:
    """The summary section if the footer is intact and its CRC matches, else None."""
    size = len(mm)
    if size < len(MAGIC) * 2 + FOOTER_SIZE or mm[size - len(MAGIC) :] != MAGIC:
        return None
    fpos = size - len(MAGIC) - FOOTER_SIZE
    if mm[fpos] != OP_FOOTER or u64(mm, fpos + 1) != FOOTER_SIZE - 9:
        return None
    footer = Footer.read(stream(mm[fpos + 9 : fpos + FOOTER_SIZE]))
    if footer.summary_start == 0 or not len(MAGIC) <= footer.summary_start < fpos:
        return None
    if footer.summary_crc != 0:
        # the CRC covers the summary section and the footer up to (not including) the summary_crc field
        crc = zlib.crc32(mm[footer.summary_start : fpos + FOOTER_SIZE - 4])
        if crc != footer.summary_crc:
            return None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunks: list[ChunkIndex] = []
    metas: list[MetadataIndex] = []
    stats: Statistics | None = None
    pos = footer.summary_start
    try:
        while pos + 9 <= fpos:
            op, length = mm[pos], u64(mm, pos + 1)
            body = mm[pos + 9 : pos + 9 + length]
            if op == OP_SCHEMA:
                s = Schema.read(stream(body))
                schemas[s.id] = s
            elif op == OP_CHANNEL:
                c = Channel.read(stream(body))
                channels[c.id] = c
            elif op == OP_CHUNK_INDEX:
                chunks.append(chunk_index(body))
            elif op == OP_STATISTICS:
                stats = Statistics.read(stream(body))
            elif op == OP_METADATA_INDEX:
                metas.append(MetadataIndex.read(stream(body)))
            pos += 9 + length
    except Exception:  # a summary that passed its CRC but does not parse: not usable
        return None
    return Summary(schemas, channels, sorted(chunks, key=lambda c: c.chunk_start_offset), stats, footer.summary_start,
                   metas)
