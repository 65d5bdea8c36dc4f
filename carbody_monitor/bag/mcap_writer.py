"""An MCAP file writer that takes messages in batches: one file of a rosbag2 bag (no rclpy).

Why our own: ``mcap.writer.Writer.add_message`` builds each Message record with a field-by-field
``RecordBuilder`` and keeps its message index as Python tuples: about 8 µs of Python per message
(``bench``/profile: 3 × 2048 Hz Imu on a car is 6,144 messages a second, 5 % of a core for the recorder's
writes alone). :class:`McapFileWriter` packs a message's 31-byte record header with one ``struct`` call, joins a
batch of records into the open chunk once and keeps the chunk's message index as arrays: about 1 µs a message,
the same bytes otherwise. Every other record (header, schemas, channels, metadata, the chunk record itself,
chunk and metadata indexes, statistics, summary offsets, footer) is the ``mcap`` library's own record class
written by its ``RecordBuilder``, so the layout is the library's, and files are read back by its reader in the
tests (CRCs checked).

What it writes, as ``mcap.writer.Writer`` writes it with its defaults and as rosbag2's MCAP storage plugin reads it
(MCAP spec v0, https://mcap.dev/spec): the magic, a Header; schemas and channels as records of the chunk open when
they are registered (so an interrupted file's chunks are readable on their own) and again in the summary;
Metadata records between chunks; each Chunk (zstd or uncompressed, the CRC of its uncompressed records) followed
by one Message Index per channel (``(log_time, offset)`` pairs in the order written); Data End (no data section
CRC); the summary (schemas, channels, statistics, chunk indexes, metadata indexes, each group listed in a Summary
Offset, the empty attachment group too), the Footer with the summary CRC, the magic. A chunk without messages is
not written. For the same calls the bytes are the library writer's, byte for byte (``test/bag/test_mcap_writer.py``).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from typing import IO, Any

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from carbody_monitor.bag.mcap_records import MAGIC, MESSAGE_HEADER

_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_INDEX_HEAD = struct.Struct("<BQHI")  # Message Index: opcode, record length, channel id, bytes of its pairs
#: The chunk size rosbag2's MCAP storage writes with (``ros2 bag record`` without a storage configuration): the
#: mcap C++ library's ``DefaultChunkSize``, 768 KiB of uncompressed records (the storage plugin's README, option
#: ``chunkSize``). Bags we write are chunked as a recorded bag is, and a reader's cost per chunk is paid as often.
ROSBAG2_CHUNK_SIZE = 768 * 1024


class McapFileWriter:
    """One MCAP file on ``stream``, messages added one by one or in batches (see the module doc).

    Parameters
    ----------
    stream : binary file
        Where the file is written, from its start (offsets are counted from the bytes written; not closed here).
    chunk_size : int
        Close the open chunk once its uncompressed records exceed this many bytes (checked after each add).
    compression : {"zstd", ""}
        Chunk compression.
    """

    def __init__(self, stream: IO[bytes], chunk_size: int = ROSBAG2_CHUNK_SIZE, compression: str = "zstd") -> None:
        if compression not in ("zstd", ""):
            raise ValueError(f"compression = {compression!r} (allowed: zstd, '')")
        self.stream, self.chunk_size, self.compression = stream, chunk_size, compression
        self._zstd: Any = None
        if compression == "zstd":
            import zstandard

            self._zstd = zstandard.ZstdCompressor()  # one per file (the library's default level)
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.counts: dict[int, int] = {}  # messages per channel, in the order first written
        self.message_count = 0
        self.start_ns, self.end_ns = 0, 0
        self.chunk_indexes: list[ChunkIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.position = 0  #: bytes written to ``stream``
        self._open_chunk()

    # ------------------------------------------------------------------ records
    def start(self, profile: str, library: str) -> None:
        """The magic and the Header record."""
        self._out(MAGIC)
        self._write_record(Header(profile, library))

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema (into the open chunk and the summary); its id."""
        schema = Schema(id=len(self.schemas) + 1, name=name, encoding=encoding, data=data)
        self.schemas.append(schema)
        self._chunk_record(schema)
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        """Register a channel (into the open chunk and the summary); its id."""
        channel = Channel(id=len(self.channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=metadata)
        self.channels.append(channel)
        self._chunk_record(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record after the chunks written so far (the open one stays open), and its index."""
        offset = self.position
        length = self._write_record(Metadata(name=name, metadata=data))
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_message(self, channel_id: int, log_time_ns: int, data: bytes, sequence: int = 0) -> None:
        """One message (publish time = log time, as rosbag2 writes its received messages)."""
        self._offsets.append(self._count)  # :meth:`_add` for one message, without its loop
        self._parts.append(_MESSAGE.pack(Opcode.MESSAGE, 22 + len(data), channel_id, sequence & 0xFFFFFFFF,
                                         log_time_ns, log_time_ns))
        self._parts.append(data)
        self._count += MESSAGE_HEADER + len(data)
        self._times.append(log_time_ns)
        self._chans.append(channel_id)
        if self.message_count == 0:
            self.start_ns = self.end_ns = log_time_ns
        elif log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        elif log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        self.message_count += 1
        self.counts[channel_id] = self.counts.get(channel_id, 0) + 1
        if self._count > self.chunk_size:
            self.flush()

    def add_messages(self, channel_id: int, log_times_ns: Sequence[int], datas: Sequence[bytes],
                     sequences: Sequence[int]) -> None:
        """A batch of one channel's messages, in the order given (their log times need not be sorted)."""
        if len(log_times_ns) != len(datas) or len(datas) != len(sequences):
            raise ValueError(f"{len(log_times_ns)} log times, {len(datas)} messages, {len(sequences)} sequences")
        if datas:
            self._add(channel_id, log_times_ns, datas, sequences)

    def flush(self) -> None:
        """Write the open chunk (if it holds messages) and its message indexes."""
        if not self._times:
            return
        records = b"".join(self._parts)
        times = np.asarray(self._times, np.uint64)  # MCAP times are uint64 (up to 2**64 - 1)
        start, end = int(times.min()), int(times.max())
        data = self._zstd.compress(records) if self._zstd is not None else records
        chunk_start = self.position
        chunk_length = self._write_record(Chunk(message_start_time=start, message_end_time=end,
                                                uncompressed_size=len(records),
                                                uncompressed_crc=zlib.crc32(records),
                                                compression=self.compression, data=data))
        offsets, index_at = {}, chunk_start + chunk_length
        chans = np.asarray(self._chans, np.int64)
        offs = np.asarray(self._offsets, np.int64)
        pieces = []
        for cid in dict.fromkeys(chans.tolist()):  # channels in the order first written in this chunk
            sel = chans == cid
            pairs = np.empty((int(sel.sum()), 2), "<u8")
            pairs[:, 0], pairs[:, 1] = times[sel], offs[sel]
            head = _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + pairs.nbytes, cid, pairs.nbytes)
            offsets[cid] = index_at
            index_at += len(head) + pairs.nbytes
            pieces += [head, pairs.tobytes()]
        index_bytes = b"".join(pieces)
        self._out(index_bytes)
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start, chunk_length=chunk_length,
            message_index_offsets=offsets, message_index_length=len(index_bytes), compression=self.compression,
            compressed_size=len(data), uncompressed_size=len(records)))
        self._open_chunk()

    def finish(self) -> None:
        """The last chunk, Data End, the summary, the Footer and the closing magic."""
        self.flush()
        self._write_record(DataEnd(0))
        start = self.position
        b = RecordBuilder()
        groups = []
        for opcode, records in ((Opcode.SCHEMA, self.schemas), (Opcode.CHANNEL, self.channels),
                                (Opcode.STATISTICS, [self._statistics()]), (Opcode.CHUNK_INDEX, self.chunk_indexes),
                                (Opcode.ATTACHMENT_INDEX, []), (Opcode.METADATA_INDEX, self.metadata_indexes)):
            at = b.count
            for r in records:
                r.write(b)
            groups.append(SummaryOffset(group_opcode=opcode, group_start=start + at, group_length=b.count - at))
        offset_start = start + b.count
        for g in groups:
            g.write(b)
        summary = b.end()
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, start, offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))  # spec: the summary section through summary_offset_start
        self._out(summary)
        self._write_record(Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc))
        self._out(MAGIC)

    @property
    def pending_bytes(self) -> int:
        """Uncompressed bytes of the open chunk's records."""
        return self._count

    # ------------------------------------------------------------------ internals
    def _open_chunk(self) -> None:
        self._parts: list[bytes] = []
        self._count = 0
        self._times: list[int] = []  # log time, channel and offset of each message of the open chunk
        self._chans: list[int] = []
        self._offsets: list[int] = []

    @staticmethod
    def _record_bytes(record: Any) -> bytes:
        b = RecordBuilder()
        record.write(b)
        return b.end()

    def _write_record(self, record: Any) -> int:
        data = self._record_bytes(record)
        self._out(data)
        return len(data)

    def _out(self, data: bytes) -> None:
        self.stream.write(data)
        self.position += len(data)

    def _chunk_record(self, record: Any) -> None:
        data = self._record_bytes(record)
        self._parts.append(data)
        self._count += len(data)

    def _add(self, cid: int, times: Sequence[int], datas: Sequence[bytes], seqs: Sequence[int]) -> None:
        parts, offsets, pack, at = self._parts, self._offsets, _MESSAGE.pack, self._count
        for t, d, s in zip(times, datas, seqs, strict=True):
            offsets.append(at)
            parts.append(pack(Opcode.MESSAGE, 22 + len(d), cid, s & 0xFFFFFFFF, t, t))
            parts.append(d)
            at += MESSAGE_HEADER + len(d)
        self._count = at
        n = len(datas)
        self._times.extend(times)
        self._chans.extend([cid] * n)
        lo, hi = min(times), max(times)
        if self.message_count == 0:
            self.start_ns, self.end_ns = lo, hi
        else:
            self.start_ns, self.end_ns = min(self.start_ns, lo), max(self.end_ns, hi)
        self.message_count += n
        self.counts[cid] = self.counts.get(cid, 0) + n
        if self._count > self.chunk_size:
            self.flush()

    def _statistics(self) -> Statistics:
        return Statistics(message_count=self.message_count, schema_count=len(self.schemas),
                          channel_count=len(self.channels), attachment_count=0,
                          metadata_count=len(self.metadata_indexes), chunk_count=len(self.chunk_indexes),
                          message_start_time=self.start_ns, message_end_time=self.end_ns,
                          channel_message_counts=dict(self.counts))
