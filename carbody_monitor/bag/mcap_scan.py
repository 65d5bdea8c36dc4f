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
import zlib
from collections.abc import Generator, Iterator
from pathlib import Path

from mcap.records import Channel, DataEnd, Message, Metadata, Schema

from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.mcap_records import (
    KNOWN,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_MESSAGE,
    OP_METADATA,
    OP_SCHEMA,
    MalformedRecordError,
    after_is_sound,
    indexed_counts,
    inner,
    message_indexes,
    next_chunk,
    parse_chunk,
    stream,
    u64,
)
from carbody_monitor.bag.mcap_summary import Summary, SummaryOf, read_summary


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


Event = Schema | Channel | Message | Metadata | Loss


def scan(path: Path, check_crcs: bool = True, summary_of: SummaryOf = read_summary) -> Iterator[Event]:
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
                summary = summary_of(mm)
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
    return _Scanner(mm, fd, summary, check_crcs).run()


class _Scanner:
    """The framing loop over one file's data section: each record read, checked, or skipped with its loss."""

    def __init__(self, mm: mmap.mmap, fd: int | None, summary: Summary | None, check_crcs: bool) -> None:
        self.mm, self.fd, self.summary, self.check_crcs = mm, fd, summary, check_crcs
        self.size = len(mm)
        self.end = summary.start if summary is not None else self.size
        self.by_offset = {c.chunk_start_offset: c for c in summary.chunk_indexes} if summary else {}
        self._starts = self.by_offset.keys() if summary is not None else None  # where chunks start, when known
        self.known_channels: set[int] = set()
        self.crc = zlib.crc32(mm[: len(MAGIC)])
        self.crc_ok = check_crcs  # the data-section CRC is meaningful only if nothing was skipped

    def run(self) -> Iterator[Event]:
        mm, pos = self.mm, len(MAGIC)
        while pos < self.end:
            if self.end - pos < 9:
                yield Loss(pos, self.end - pos, "truncated record", counted=True)
                return
            op, length = mm[pos], u64(mm, pos + 1)
            nxt: int | None
            if op not in KNOWN and op < 0x80:  # 0x80-0xFF: private records, skipped by the specification
                nxt = yield from self._skip(pos, "zeroed region" if op == 0 else f"bad record opcode 0x{op:02x}")
            elif op == OP_CHUNK:
                nxt = yield from self._chunk(pos, length)
            elif pos + 9 + length > self.end:
                nxt = yield from self._skip(pos, f"record length {length} runs past the end")
            else:
                nxt = yield from self._record(pos, op, length)
            if nxt is None:  # the data end or the footer
                return
            pos = nxt

    def _advance(self, pos: int, length: int) -> int:
        """Past a record read whole: into the data-section CRC, on to the next."""
        if self.crc_ok:
            self.crc = zlib.crc32(self.mm[pos : pos + 9 + length], self.crc)
        return pos + 9 + length

    def _skip(self, pos: int, why: str) -> Generator[Event, None, int]:
        nxt = next_chunk(self.mm, pos + 1, self.end, self._starts, self.fd)
        yield _damage(self.mm, pos, nxt, self.summary, why)
        self.crc_ok = False
        return nxt

    def _chunk(self, pos: int, length: int) -> Generator[Event, None, int]:
        mm, end = self.mm, self.end
        read = parse_chunk(mm, pos, self.check_crcs)
        if read.sound and read.length != length:
            yield Loss(pos, 0, f"chunk length field says {length}, its content {read.length}: read by content")
        length, data, why = read.length, read.data, read.why
        ci = self.by_offset.get(pos)
        if data is None:
            trusted = read.chunk is not None and after_is_sound(mm, pos + 9 + length, end)
            nxt = pos + 9 + length if trusted else next_chunk(mm, pos + 1, end, self._starts, self.fd)
            if nxt == end and pos + 9 + length > self.size:
                why = "file truncated inside a chunk (the open chunk of a killed writer)"
            elif nxt == end:
                why += f"; no readable chunk in the {end - pos} bytes to the end"
            counted = indexed_counts(mm, ci) if ci is not None else None
            if counted is not None:
                yield Loss(pos, nxt - pos, why, counted)
            elif trusted:
                counts, _ = message_indexes(mm, nxt, end)
                yield Loss(pos, nxt - pos, why, counts, counted=bool(counts))
            else:
                yield _damage(mm, pos, nxt, self.summary, why)
            self.crc_ok = False
            return nxt
        unknown: dict[int, int] = {}
        got: dict[int, int] = {}
        try:
            for rec in inner(data):
                if isinstance(rec, Message):
                    got[rec.channel_id] = got.get(rec.channel_id, 0) + 1
                yield from _checked(rec, self.known_channels, self.summary, unknown)
        except MalformedRecordError as exc:
            held = indexed_counts(mm, ci) if ci is not None else message_indexes(mm, pos + 9 + length, end)[0]
            lost = {c: n - got.get(c, 0) for c, n in (held or {}).items() if n > got.get(c, 0)}
            why = f"a malformed record inside a chunk whose CRC matches ({exc}: a writer interrupted mid-record)"
            yield Loss(pos, 9 + length, why, lost, counted=bool(held))
        if unknown:
            yield Loss(pos, 9 + length, "messages on a channel no readable record defines", unknown)
        return self._advance(pos, length)

    def _record(self, pos: int, op: int, length: int) -> Generator[Event, None, int | None]:
        body = self.mm[pos + 9 : pos + 9 + length]
        try:
            if op == OP_METADATA:
                yield Metadata.read(stream(body))
            elif op == OP_SCHEMA:
                yield Schema.read(stream(body))
            elif op == OP_CHANNEL:
                ch = Channel.read(stream(body))
                self.known_channels.add(ch.id)
                yield ch
            elif op == OP_MESSAGE:  # an unchunked file
                unknown: dict[int, int] = {}
                yield from _checked(Message.read(stream(body), length), self.known_channels, self.summary, unknown)
                if unknown:
                    yield Loss(pos, 9 + length, "a message on a channel no readable record defines", unknown)
            elif op == OP_DATA_END:
                de = DataEnd.read(stream(body))
                if self.crc_ok and de.data_section_crc != 0 and de.data_section_crc != self.crc:
                    yield Loss(pos, 0, "data section CRC mismatch outside the chunks (an index or metadata record)")
                return None
            elif op == OP_FOOTER:
                return None
        except Exception as exc:
            nxt = yield from self._skip(pos, f"unreadable record 0x{op:02x} ({type(exc).__name__})")
            return nxt
        return self._advance(pos, length)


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


def _damage(mm: mmap.mmap, pos: int, nxt: int, summary: Summary | None, why: str) -> Loss:
    """A skipped region: its messages counted from the summary's chunk index when there is one."""
    if summary is not None:
        counts: dict[int, int] = {}
        for ci in summary.chunk_indexes:
            start, stop = ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length
            if pos <= start < nxt or start <= pos < stop:
                got = indexed_counts(mm, ci)
                if got is None:  # the damage reached the index too: the statistics settle it at the end
                    return Loss(pos, nxt - pos, why, {}, counted=False)
                for k, v in got.items():
                    counts[k] = counts.get(k, 0) + v
        return Loss(pos, nxt - pos, why, counts)
    # no summary: what the region held is told by message indexes following its chunks, when they survive
    return Loss(pos, nxt - pos, why, {}, counted=False)
