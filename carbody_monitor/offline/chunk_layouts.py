"""A chunk's messages of one layout read as arrays: blocks (their samples), speeds, rotor references.

A layout is verified by decoding one message, and kept by (topic, message size, the bytes before the values): a
message whose bytes before its values are those of a verified one has its layout (the CDR header, the array's
dimensions, its count), so its values are read at the same offset without decoding it. What does not have a
verified layout is read message by message (:mod:`carbody_monitor.offline.chunk_feed`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from carbody_monitor.analysis.block_run import BlockChunk
from carbody_monitor.bag.chunks import Fixed
from carbody_monitor.contract import FLOAT64, FLOAT64_ARRAY
from carbody_monitor.wire.imu_cdr import CDR_LE_U4
from carbody_monitor.wire.messages import decode_block, decode_rotor


@dataclasses.dataclass(frozen=True)
class Blocks:
    """A topic's blocks of a chunk that share one layout: their samples and the size their layout declares."""

    chunk: BlockChunk
    declared: int | None


@dataclasses.dataclass(frozen=True)
class Small:
    """A topic's messages of a chunk other than the accelerometers': their type, and their speeds or their rotor
    references' ``[t, f, angle]`` rows when they are read as arrays (else None: message by message)."""

    kind: str
    speeds: np.ndarray | None
    tail: np.ndarray | None


class Layouts:
    """The layouts verified so far in one bag (see the module doc)."""

    def __init__(self) -> None:
        self._rotor: set[tuple[str, int, bytes]] = set()
        self._block: dict[tuple[str, int], tuple[bytes, int, int | None]] = {}

    def small(self, feed: Any, topic: str, f: Fixed) -> Small:
        """A topic's messages of a chunk as :class:`Small`: their type, every speed or every rotor reference's
        ``[t, f, angle]`` (None where they are not read as arrays)."""
        meta = feed.prep.bag.topics.get(topic)
        kind = meta.msgtype if meta is not None else ""
        if (topic == feed.speed_topic and kind == FLOAT64 and f.size == 12
                and bool(np.all(f.scalar(0, "<u4") == CDR_LE_U4))):
            return Small(kind, f.scalar(4, "<f8"), None)  # std_msgs/Float64: the CDR header and the value
        if topic not in feed.rotor_topics or kind != FLOAT64_ARRAY or f.size < 28:
            return Small(kind, None, None)
        rows = f.rows()
        head, tail = rows[0, :-24], rows[:, -24:].copy().view("<f8")
        if not bool(np.all(rows[:, :-24] == head)):
            return Small(kind, None, None)
        key = (topic, f.size, head.tobytes())
        if key not in self._rotor:
            try:
                if not np.array_equal(np.asarray(decode_rotor(rows[0].tobytes())), tail[0]):
                    return Small(kind, None, None)
            except ValueError:
                return Small(kind, None, None)
            self._rotor.add(key)
        return Small(kind, None, tail)

    def _layout(self, ch: str, size: int, row: np.ndarray) -> tuple[int, int | None]:
        """(samples, declared size) of a block message of ``size`` bytes, from its decoding or a verified layout
        (-1 samples: it does not decode)."""
        known = self._block.get((ch, size))
        if known is not None and row[: len(known[0])].tobytes() == known[0]:
            return known[1], known[2]
        try:
            x0, declared = decode_block(row.tobytes())
        except Exception:
            return -1, None
        n = x0.size
        if n > 0 and size - 4 * n >= 4:
            self._block[(ch, size)] = (row[: size - 4 * n].tobytes(), n, declared)
        return n, declared

    def blocks(self, ch: str, f: Fixed, t_s: np.ndarray) -> Blocks | None:
        """Every block of ``f`` (received at ``t_s``) when they all have the bytes before their samples of a
        verified layout, with the size they declare; None: each block is decoded on its own."""
        rows = f.rows()
        n, declared = self._layout(ch, f.size, rows[0])
        tail = f.size - 4 * n
        if n <= 0 or tail < 4 or not bool(np.all(rows[:, :tail] == rows[0, :tail])):
            return None
        x = rows[:, tail:].copy().view("<f4").astype(np.float64)
        return Blocks(BlockChunk(x, t_s, f.sequence.astype(np.int64)), declared)
