"""Reading an MCAP file record by record that survives damage: CRCs checked, every loss counted, resynchronised.

Why our own framing loop: :class:`mcap.stream_reader.StreamReader` stops at the first bad record (so one
flipped byte loses every later intact chunk), reads a zero-filled tail as endless 9-byte records of opcode
0, and does not say which messages a bad chunk held. This module keeps the mcap library for what it does
well — decoding each record (``mcap.records.*.read``) and the records inside a chunk — and adds the three
things a field archive needs:

* **CRCs**: every chunk's ``uncompressed_crc``, the data section's ``data_section_crc`` and the summary's
  ``summary_crc`` are checked (MCAP specification, "Chunk", "Data End", "Footer").
* **Losses counted**: a chunk that fails is reported with the number of messages per channel it held,
  from the message-index records that follow it or from the summary's chunk index; messages on a channel
  no readable record defines are counted too. Nothing is dropped silently.
* **Resynchronisation**: after damage the next chunk is found from the summary's chunk index when the
  summary is intact, else by a bounded forward scan for the next chunk whose header and CRC check out;
  zero-filled regions (power loss) are skipped a mebibyte at a time, so an 8 GiB sparse tail costs
  seconds, not forever.

A file that does not start with the MCAP magic is not an MCAP file (:class:`NotMcapError`).
"""

from __future__ import annotations

import dataclasses
import mmap
import os
import re
import struct
import zlib
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Message,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
)

from carbody_monitor.bag.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x07, 0x08, 0x0B, 0x0C, 0x0F
KNOWN = set(range(0x01, 0x10))
MAX_CHUNK_UNCOMPRESSED = 1 << 30  # a header claiming more is not believed (bounded memory on garbage)
MAX_CHUNK_RECORD = 1 << 30
COMPRESSIONS = (b"", b"zstd", b"lz4")
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, summary_crc
_ZERO = bytes(1 << 20)
_NONZERO = re.compile(rb"[^\x00]")


class NotMcapError(BagError):
    """The file does not start with the MCAP magic (a text file, an image, random bytes, zeros)."""


@dataclasses.dataclass
class Loss:
    """A damaged region of a file and what it held.

    ``messages`` maps channel id to the number of messages lost there; ``counted`` is False when no index
    says how many there were (a damaged chunk with no message index and no summary).
    """

    offset: int
    length: int
    reason: str
    messages: dict[int, int] = dataclasses.field(default_factory=dict)
    counted: bool = True
    topics: dict[str, int] = dataclasses.field(default_factory=dict)  #: ``messages`` by topic name

    @property
    def total(self) -> int:
        return sum(self.messages.values())


@dataclasses.dataclass
class Summary:
    """The summary section, when the footer and the summary CRC are intact."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    chunk_indexes: list[ChunkIndex]
    statistics: Statistics | None
    start: int


Event = Schema | Channel | Message | Metadata | Loss


def _u64(mm: mmap.mmap | bytes, pos: int) -> int:
    return int(struct.unpack_from("<Q", mm, pos)[0])


def _stream(buf: bytes) -> ReadDataStream:
    return ReadDataStream(BytesIO(buf))


def read_summary(mm: mmap.mmap) -> Summary | None:
    """The summary section if the footer is intact and its CRC matches, else None."""
    size = len(mm)
    if size < len(MAGIC) * 2 + FOOTER_SIZE or mm[size - len(MAGIC) :] != MAGIC:
        return None
    fpos = size - len(MAGIC) - FOOTER_SIZE
    if mm[fpos] != OP_FOOTER or _u64(mm, fpos + 1) != FOOTER_SIZE - 9:
        return None
    footer = Footer.read(_stream(mm[fpos + 9 : fpos + FOOTER_SIZE]))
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
    stats: Statistics | None = None
    pos = footer.summary_start
    try:
        while pos + 9 <= fpos:
            op, length = mm[pos], _u64(mm, pos + 1)
            body = mm[pos + 9 : pos + 9 + length]
            if op == OP_SCHEMA:
                s = Schema.read(_stream(body))
                schemas[s.id] = s
            elif op == OP_CHANNEL:
                c = Channel.read(_stream(body))
                channels[c.id] = c
            elif op == OP_CHUNK_INDEX:
                chunks.append(ChunkIndex.read(_stream(body)))
            elif op == OP_STATISTICS:
                stats = Statistics.read(_stream(body))
            pos += 9 + length
    except Exception:  # a summary that passed its CRC but does not parse: not usable
        return None
    return Summary(schemas, channels, sorted(chunks, key=lambda c: c.chunk_start_offset), stats, footer.summary_start)


def _chunk_records(chunk: Chunk, check_crc: bool = True) -> tuple[bytes | None, str]:
    """The uncompressed records of a chunk, or None and why not."""
    if chunk.uncompressed_size > MAX_CHUNK_UNCOMPRESSED:
        return None, f"chunk claims {chunk.uncompressed_size} bytes uncompressed"
    try:
        if chunk.compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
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
class _ChunkRead:
    chunk: Chunk | None  # None: not even the header decodes
    data: bytes | None  # the uncompressed records when the chunk is sound
    why: str  # why it is not sound
    length: int  # bytes of record body to skip past it (the stated length, or the one its content implies)

    @property
    def sound(self) -> bool:
        return self.chunk is not None and self.data is not None


def _parse_chunk(mm: mmap.mmap, pos: int, check_crc: bool = True) -> _ChunkRead:
    """Decode the chunk record at ``pos``.

    A damaged length field (the issue's 2^31-1) does not lose an intact chunk: the length its own content
    implies (header + compression name + records length) is tried, and accepted when the CRC then matches.
    """
    size = len(mm)
    stated = _u64(mm, pos + 1) if pos + 9 <= size else 0
    if pos + 9 + 32 > size:
        return _ChunkRead(None, None, "truncated chunk header", stated)
    clen = struct.unpack_from("<I", mm, pos + 9 + 28)[0]
    if clen > 8 or pos + 9 + 32 + clen + 8 > size:
        return _ChunkRead(None, None, "bad chunk header", stated)
    if mm[pos + 9 + 32 : pos + 9 + 32 + clen] not in COMPRESSIONS:
        return _ChunkRead(None, None, "bad chunk header (compression name)", stated)
    if _u64(mm, pos + 9 + 16) > MAX_CHUNK_UNCOMPRESSED:
        return _ChunkRead(None, None, "bad chunk header (uncompressed size)", stated)
    implied = 32 + clen + 8 + _u64(mm, pos + 9 + 32 + clen)
    first = None
    for length in dict.fromkeys((stated, implied)):  # the stated length first, then the implied one
        if pos + 9 + length > size or length < 32 + clen + 8 or length > MAX_CHUNK_RECORD:
            read = _ChunkRead(None, None, f"record length {length} runs past the end of the file", length)
        else:
            try:
                chunk = Chunk.read(_stream(mm[pos + 9 : pos + 9 + length]))
            except Exception as exc:
                read = _ChunkRead(None, None, f"bad chunk header ({type(exc).__name__})", length)
            else:
                if 32 + clen + 8 + len(chunk.data) != length:
                    read = _ChunkRead(chunk, None, "chunk record length disagrees with its content", length)
                else:
                    data, why = _chunk_records(chunk, check_crc)
                    read = _ChunkRead(chunk, data, why, length)
        if read.sound:
            return read
        first = first or read
    assert first is not None
    return first


class _MalformedRecordError(Exception):
    """A record inside a chunk does not decode although the chunk's CRC matched."""


def _inner(data: bytes) -> Iterator[Schema | Channel | Message]:
    """Records inside a sound chunk.

    The CRC only says the chunk is as written: a writer interrupted in the middle of adding a record (a
    signal in a Python writer) leaves a chunk whose CRC matches a half record. That is
    :class:`_MalformedRecordError`, for the caller to count what the rest of the chunk held.
    """
    pos, end = 0, len(data)
    while pos < end:
        if end - pos < 9:
            raise _MalformedRecordError(f"{end - pos} stray bytes at the end of the chunk")
        op, length = data[pos], _u64(data, pos + 1)
        body = data[pos + 9 : pos + 9 + length]
        if len(body) != length:
            raise _MalformedRecordError(f"a record at byte {pos} of the chunk runs past its end")
        try:
            if op == OP_MESSAGE:
                yield Message.read(_stream(body), length)
            elif op == OP_SCHEMA:
                yield Schema.read(_stream(body))
            elif op == OP_CHANNEL:
                yield Channel.read(_stream(body))
        except _MalformedRecordError:
            raise
        except Exception as exc:
            what = f"record 0x{op:02x} at byte {pos} of the chunk ({type(exc).__name__})"
            raise _MalformedRecordError(what) from None
        pos += 9 + length


def _skip_zeros(mm: mmap.mmap, pos: int, end: int, fd: int | None) -> int:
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


def _hole_after(fd: int | None, pos: int, end: int) -> int:
    """Start of the next hole of a sparse file after ``pos`` (``end`` when unknown)."""
    if fd is None or not hasattr(os, "SEEK_HOLE"):
        return end
    try:
        return min(os.lseek(fd, pos, os.SEEK_HOLE), end)
    except OSError:
        return end


def _next_chunk(mm: mmap.mmap, start: int, end: int, summary: Summary | None, fd: int | None) -> int:
    """Offset of the next sound record to read after damage at ``start``; ``end`` if there is none."""
    if summary is not None:  # exact: the chunk index knows where every chunk starts
        later = [c.chunk_start_offset for c in summary.chunk_indexes if c.chunk_start_offset >= start]
        return min(later) if later else end
    pos = start
    while pos < end:
        pos = _skip_zeros(mm, pos, end, fd)
        window = min(end, pos + len(_ZERO), _hole_after(fd, pos, end))  # search data, a mebibyte at a time
        hit = mm.find(bytes([OP_CHUNK]), pos, window)
        if hit < 0:
            pos = window
            continue
        if _parse_chunk(mm, hit).sound:
            return hit
        pos = hit + 1
    return end


def _message_indexes(mm: mmap.mmap, pos: int, end: int) -> tuple[dict[int, int], int]:
    """Message counts per channel from the message-index records at ``pos``, and the offset after them."""
    counts: dict[int, int] = {}
    while pos + 9 <= end and mm[pos] == OP_MESSAGE_INDEX:
        length = _u64(mm, pos + 1)
        if pos + 9 + length > end:
            break
        try:
            idx = MessageIndex.read(_stream(mm[pos + 9 : pos + 9 + length]))
        except Exception:
            break
        counts[idx.channel_id] = counts.get(idx.channel_id, 0) + len(idx.records)
        pos += 9 + length
    return counts, pos


def _indexed_counts(mm: mmap.mmap, ci: ChunkIndex) -> dict[int, int] | None:
    """Messages per channel of an indexed chunk, from its message-index records; None if they are damaged."""
    counts: dict[int, int] = {}
    for channel, off in ci.message_index_offsets.items():
        if off + 9 > len(mm) or mm[off] != OP_MESSAGE_INDEX:
            return None
        length = _u64(mm, off + 1)
        try:
            idx = MessageIndex.read(_stream(mm[off + 9 : off + 9 + length]))
        except Exception:
            return None
        if idx.channel_id != channel:
            return None
        counts[channel] = len(idx.records)
    return counts


def scan(path: Path, check_crcs: bool = True) -> Iterator[Event]:
    """Every readable record of the MCAP file ``path`` in file order, with a :class:`Loss` for each damage.

    ``check_crcs=False`` exists for the benchmark that prices the checks (``bench/bench_bags.py``); a chunk
    that is skipped over damage is always CRC-checked before it is believed.

    Raises
    ------
    NotMcapError
        When the file does not start with the MCAP magic.
    BagError
        When the file cannot be opened.
    """
    if not path.is_file():  # a FIFO would block the open, a folder cannot be read
        raise NotMcapError(f"{path}: not an MCAP file (not a regular file)")
    try:
        with open(path, "rb") as fh:
            if fh.seek(0, 2) < len(MAGIC) or (fh.seek(0) == 0 and fh.read(len(MAGIC)) != MAGIC):
                raise NotMcapError(f"{path}: not an MCAP file (no MCAP magic at the start)")
            with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                summary = read_summary(mm)
                names = {c.id: c.topic for c in summary.channels.values()} if summary else {}
                for ev in _settled(_scan(mm, fh.fileno(), summary, check_crcs), summary):
                    if isinstance(ev, Channel):
                        names[ev.id] = ev.topic
                    elif isinstance(ev, Loss):
                        ev.topics = {names.get(c, f"(unknown channel {c})"): n for c, n in ev.messages.items()}
                    yield ev
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror})") from None


def _settled(events: Iterator[Event], summary: Summary | None) -> Iterator[Event]:
    """Settle the regions no index could count against the summary's statistics, when there are some.

    The statistics give each channel's message count; what was neither read nor counted in a region was in
    the regions that could not be counted. Those are held back to the end of the file and given the
    deficit (the first of them, when there are several: the total is exact, the split between them is not
    known). A deficit with no such region gets a region of its own, so no message goes unaccounted.
    """
    stats = summary.statistics if summary is not None else None
    if stats is None:
        yield from events
        return
    read: dict[int, int] = {}
    counted: dict[int, int] = {}
    pending: list[Loss] = []
    for ev in events:
        if isinstance(ev, Message):
            read[ev.channel_id] = read.get(ev.channel_id, 0) + 1
        elif isinstance(ev, Loss):
            if not ev.counted:
                pending.append(ev)
                continue
            for c, n in ev.messages.items():
                counted[c] = counted.get(c, 0) + n
        yield ev
    deficit = {
        c: n - read.get(c, 0) - counted.get(c, 0)
        for c, n in stats.channel_message_counts.items()
        if n - read.get(c, 0) - counted.get(c, 0) > 0
    }
    for i, loss in enumerate(pending):
        if i == 0:
            loss.messages, loss.counted = deficit, True
            if len(pending) > 1:
                loss.reason += f" (with the next {len(pending) - 1} region(s): counted from the summary statistics)"
            else:
                loss.reason += " (counted from the summary statistics)"
        else:
            loss.messages, loss.counted = {}, True
        yield loss
    if deficit and not pending:
        yield Loss(summary.start if summary else 0, 0, "the summary counts messages no readable chunk holds", deficit)


def _scan(mm: mmap.mmap, fd: int | None, summary: Summary | None, check_crcs: bool = True) -> Iterator[Event]:
    size = len(mm)
    end = summary.start if summary is not None else size
    by_offset = {c.chunk_start_offset: c for c in summary.chunk_indexes} if summary else {}
    known_channels: set[int] = set()
    crc = zlib.crc32(mm[: len(MAGIC)])
    crc_ok = check_crcs  # the data-section CRC is meaningful only if nothing was skipped
    pos = len(MAGIC)
    while pos < end:
        if end - pos < 9:
            yield Loss(pos, end - pos, "truncated record", counted=True)
            return
        op, length = mm[pos], _u64(mm, pos + 1)
        if op not in KNOWN and op < 0x80:  # 0x80-0xFF: private records, skipped by the specification
            nxt = _next_chunk(mm, pos + 1, end, summary, fd)
            yield _damage(mm, pos, nxt, summary, "zeroed region" if op == 0 else f"bad record opcode 0x{op:02x}")
            pos, crc_ok = nxt, False
            continue
        if op == OP_CHUNK:
            read = _parse_chunk(mm, pos, check_crcs)
            if read.sound and read.length != length:
                yield Loss(pos, 0, f"chunk length field says {length}, its content {read.length}: read by content")
            length, data, why = read.length, read.data, read.why
            if data is None:
                ci = by_offset.get(pos)
                trusted = read.chunk is not None and _after_is_sound(mm, pos + 9 + length, end)
                nxt = pos + 9 + length if trusted else _next_chunk(mm, pos + 1, end, summary, fd)
                if nxt == end and pos + 9 + length > size:
                    why = "file truncated inside a chunk (the open chunk of a killed writer)"
                elif nxt == end:
                    why += f"; no readable chunk in the {end - pos} bytes to the end"
                counted = _indexed_counts(mm, ci) if ci is not None else None
                if counted is not None:
                    loss = Loss(pos, nxt - pos, why, counted)
                elif trusted:
                    counts, _ = _message_indexes(mm, nxt, end)
                    loss = Loss(pos, nxt - pos, why, counts, counted=bool(counts))
                else:
                    loss = _damage(mm, pos, nxt, summary, why)
                yield loss
                pos, crc_ok = nxt, False
                continue
            unknown: dict[int, int] = {}
            got: dict[int, int] = {}
            try:
                for rec in _inner(data):
                    if isinstance(rec, Message):
                        got[rec.channel_id] = got.get(rec.channel_id, 0) + 1
                    yield from _checked(rec, known_channels, summary, unknown)
            except _MalformedRecordError as exc:
                ci = by_offset.get(pos)
                held = _indexed_counts(mm, ci) if ci is not None else _message_indexes(mm, pos + 9 + length, end)[0]
                lost = {c: n - got.get(c, 0) for c, n in (held or {}).items() if n > got.get(c, 0)}
                why = f"a malformed record inside a chunk whose CRC matches ({exc}: a writer interrupted mid-record)"
                yield Loss(pos, 9 + length, why, lost, counted=bool(held))
            if unknown:
                yield Loss(pos, 9 + length, "messages on a channel no readable record defines", unknown)
        elif pos + 9 + length > end:
            nxt = _next_chunk(mm, pos + 1, end, summary, fd)
            yield _damage(mm, pos, nxt, summary, f"record length {length} runs past the end")
            pos, crc_ok = nxt, False
            continue
        else:
            body = mm[pos + 9 : pos + 9 + length]
            try:
                if op == OP_METADATA:
                    yield Metadata.read(_stream(body))
                elif op == OP_SCHEMA:
                    yield Schema.read(_stream(body))
                elif op == OP_CHANNEL:
                    ch = Channel.read(_stream(body))
                    known_channels.add(ch.id)
                    yield ch
                elif op == OP_MESSAGE:  # an unchunked file
                    unknown = {}
                    yield from _checked(Message.read(_stream(body), length), known_channels, summary, unknown)
                    if unknown:
                        yield Loss(pos, 9 + length, "a message on a channel no readable record defines", unknown)
                elif op == OP_DATA_END:
                    de = DataEnd.read(_stream(body))
                    if crc_ok and de.data_section_crc != 0 and de.data_section_crc != crc:
                        yield Loss(pos, 0, "data section CRC mismatch outside the chunks (an index or metadata record)")
                    return
                elif op == OP_FOOTER:
                    return
            except Exception as exc:
                nxt = _next_chunk(mm, pos + 1, end, summary, fd)
                yield _damage(mm, pos, nxt, summary, f"unreadable record 0x{op:02x} ({type(exc).__name__})")
                pos, crc_ok = nxt, False
                continue
        if crc_ok:
            crc = zlib.crc32(mm[pos : pos + 9 + length], crc)
        pos += 9 + length


def _checked(
    rec: Schema | Channel | Message, known: set[int], summary: Summary | None, unknown: dict[int, int]
) -> Iterator[Event]:
    """Pass a record on; a message whose channel no record defined is counted in ``unknown`` instead."""
    if isinstance(rec, Channel):
        known.add(rec.id)
    elif isinstance(rec, Message) and rec.channel_id not in known:
        if summary is None or rec.channel_id not in summary.channels:
            unknown[rec.channel_id] = unknown.get(rec.channel_id, 0) + 1
            return
        known.add(rec.channel_id)  # defined only in the summary (its chunk was lost): announce it first
        yield summary.channels[rec.channel_id]
    yield rec


def _after_is_sound(mm: mmap.mmap, pos: int, end: int) -> bool:
    """Is a chunk's stated length believable: does a sound record start right after it?"""
    if pos == end:
        return True
    if pos + 9 > end:
        return False
    op = mm[pos]
    if op == OP_MESSAGE_INDEX:
        return bool(_message_indexes(mm, pos, end)[0]) or _u64(mm, pos + 1) == 6
    if op == OP_CHUNK:
        return _parse_chunk(mm, pos).sound
    return op in (OP_DATA_END, OP_METADATA, OP_SCHEMA, OP_CHANNEL) and pos + 9 + _u64(mm, pos + 1) <= end


def _damage(mm: mmap.mmap, pos: int, nxt: int, summary: Summary | None, why: str) -> Loss:
    """A skipped region: its messages counted from the summary's chunk index when there is one."""
    if summary is not None:
        counts: dict[int, int] = {}
        for ci in summary.chunk_indexes:
            start, stop = ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length
            if pos <= start < nxt or start <= pos < stop:
                got = _indexed_counts(mm, ci)
                if got is None:  # the damage reached the index too: the statistics settle it at the end
                    return Loss(pos, nxt - pos, why, {}, counted=False)
                for k, v in got.items():
                    counts[k] = counts.get(k, 0) + v
        return Loss(pos, nxt - pos, why, counts)
    # no summary: what the region held is told by message indexes following its chunks, when they survive
    return Loss(pos, nxt - pos, why, {}, counted=False)
