"""A run of equal blocks checked at once: what :meth:`ChannelInput.feed_block` checks block by block.

A recorded hour of 256-sample blocks is 28,800 blocks a channel; checking each one in Python (its arrival,
the received rate, clipping) cost more than its spectrum. :func:`feed_run` gives the same reports at the same
times as feeding the blocks one by one — the rate windows closed where the one-by-one check closes them,
clipping judged on the same groups of at least ``CLIP_SAMPLES`` samples, the common case of every group (each
extreme reached a few times: no run to look for) decided for all groups in one array operation — and hands
the samples to the spectrum stage in one piece.

A bag's chunk holds a few hundred of a topic's blocks, fed in runs of a handful (those between two reports):
:class:`BlockChunk` checks the whole chunk once and judges its clipping groups in one operation, so a run costs
a few scalar steps besides its spectrum.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.health import MIN_CLIP_FRACTION, MIN_CLIP_RUN, is_clipped

Array = NDArray[np.float64]


def clipped_rows(x: Array) -> NDArray[np.bool_]:
    """:func:`~carbody_monitor.analysis.health.is_clipped` of every row of ``x``."""
    out = np.zeros(x.shape[0], bool)
    if x.shape[1] < 16 or x.shape[0] == 0:
        return out
    hi, lo = x.max(axis=1), x.min(axis=1)
    # samples at either extreme, counted once (a sample is at both only where hi == lo, a row never judged):
    # one bool sum costs half of two count_nonzero over an axis (numpy casts and sums in Python there)
    at = ((x == hi[:, None]) | (x == lo[:, None])).sum(axis=1)
    need = max(MIN_CLIP_RUN, int(MIN_CLIP_FRACTION * x.shape[1]))
    maybe = (at >= need) & (hi != lo)  # the few that may sit on an extreme: looked at whole
    for r in maybe.nonzero()[0] if maybe.any() else ():
        out[r] = is_clipped(x[r])
    return out


class BlockChunk:
    """A stream's consecutive blocks of one size (rows of ``x``, received at ``nows``, sequence numbers ``seqs``),
    as a bag's chunk holds them, fed in runs (a run: the blocks between two reports) by :func:`feed_run`.

    What does not depend on where the runs split is computed once for the chunk: each row's range (its
    finiteness: max and min carry any nan or inf; the flat check of a run's last block), the steps of the
    sequence, whether the times are sorted — and clipping, judged on the groups the block-by-block check
    judges: once a run leaves the samples held for clipping at the start of a group made of the chunk's rows,
    every whole group after it in the chunk is judged in one :func:`clipped_rows`, and the later runs report the
    groups that end in them (``_grid``).
    """

    def __init__(self, x: Array, nows: Any, seqs: Any) -> None:
        self.x, self.nows, self.seqs = x, np.asarray(nows, dtype=np.float64), np.asarray(seqs, dtype=np.int64)
        k = x.shape[0]
        hi, lo = (x.max(axis=1), x.min(axis=1)) if x.size else (np.zeros(k), np.zeros(k))
        self.span = hi - lo  # as is_flat computes it
        self.bad = np.concatenate([[0], np.cumsum(~(np.isfinite(hi) & np.isfinite(lo)))])  # rows with a nan or inf
        self.steps = np.concatenate([[0], np.cumsum(self.seqs[1:] - self.seqs[:-1] != 1)])  # steps other than +1
        self.sorted = bool((self.nows[1:] >= self.nows[:-1]).all())
        self._grid: tuple[int, int, NDArray[np.bool_]] | None = None  # (first row, rows a group, clipped) of groups
        self._held: tuple[list[Array], int] | None = None  # the list a grid run left held, and its length
        self.next_row = -1  # the row after the last run fed

    def ok(self, lo: int, hi: int) -> bool:
        """Do rows ``lo:hi`` follow each other (sequence +1) with every sample finite?"""
        return bool(self.steps[hi - 1] == self.steps[lo] and self.bad[hi] == self.bad[lo])

    def clip(self, ch: Any, lo: int, hi: int, clip_samples: int) -> None:
        """Clipping of rows ``lo:hi``, fed next to ``ch``: by the grid when the run continues the last one fed by
        it, else as :func:`clip_pieces` judges them (the grid then set up for the chunk's rows after them)."""
        held = self._held
        if self._grid is None or self.next_row != lo or held is None or ch._clip_buf is not held[0] \
                or len(held[0]) != held[1]:
            clip_pieces(ch, self.x[lo:hi], self.nows[lo:hi], clip_samples)
            self._grid_from(ch, hi, clip_samples)
        else:
            s0, g, clipped = self._grid
            i_lo, i_hi = (lo - s0) // g, (hi - s0) // g  # groups that end before rows lo, hi: those between end here
            for i in range(i_lo, i_hi):
                if clipped[i]:
                    ch.health.report("clipped", float(self.nows[s0 + (i + 1) * g - 1]))
            ch._clip_buf = [self.x[j] for j in range(s0 + i_hi * g, hi)]
        self._held = (ch._clip_buf, len(ch._clip_buf)) if self._grid is not None else None
        self.next_row = hi

    def _grid_from(self, ch: Any, hi: int, clip_samples: int) -> None:
        """The grid of groups from the one ``ch``'s held samples begin, when they are the chunk's rows before
        ``hi`` (by value); else none."""
        self._grid = None
        n = self.x.shape[1]
        held = sum(b.size for b in ch._clip_buf)
        g = 1 if n >= clip_samples else -(-clip_samples // n)
        s0 = hi - held // n
        if held % n or s0 < 0 or held >= g * n:
            return
        if held and not np.array_equal(np.concatenate(ch._clip_buf), self.x[s0:hi].reshape(-1)):
            return
        m = (self.x.shape[0] - s0) // g  # the chunk's whole groups from s0
        self._grid = (s0, g, clipped_rows(self.x[s0 : s0 + m * g].reshape(m, g * n)))


def takes(ch: Any, run: BlockChunk, lo: int, hi: int) -> bool:
    """Would :func:`feed_run` take rows ``lo:hi`` of ``run`` as ``ch``'s next blocks (it has started, they follow
    its last block and each other, every sample is finite, their size is the one expected)?"""
    n, last = run.x.shape[1], ch.last_seq
    return not (hi <= lo or ch.index is None or last is None or run.seqs[lo] != last + 1 or not run.ok(lo, hi)
                or (ch.p.expected_block_size and n != ch.p.expected_block_size))


def feed_run(ch: Any, run: BlockChunk, lo: int, hi: int, clip_samples: int, rate_window_s: float) -> int:
    """Feed rows ``lo:hi`` of ``run``, the stream's next blocks of one size, to ``ch`` (see
    :meth:`ChannelInput.feed_blocks`)."""
    if not takes(ch, run, lo, hi):
        return 0
    k, n = hi - lo, run.x.shape[1]
    h = ch.health
    nows = run.nows[lo:hi]
    n_before = h.received_samples
    _rate_windows(ch, nows, n_before, n, rate_window_s, float(nows[-1]) if run.sorted else float(nows.max()))
    h.received(float(nows[-1]), k * n)
    run.clip(ch, lo, hi, clip_samples)
    blocks = run.x[lo:hi]
    for j in range(k) if ch.raw_hooks else ():
        for hook in ch.raw_hooks:
            hook(ch.name, blocks[j], ch.index + j * n, ch.fs)
    ch.last_seq, h.flat = int(run.seqs[hi - 1]), bool(n >= 8 and run.span[hi - 1] < ch.p.flat_threshold)  # as
    ch.index += k * n  # the last block's (is_flat)
    ch._last_x = float(blocks[-1, -1])
    ch.stage.preview(run.x[lo:])  # the run and the rest of its chunk: what the next feeds are likely to bring
    ch.stage.feed(blocks.reshape(-1))
    return k


def _rate_windows(ch: Any, nows: Array, n_before: int, n: int, window_s: float, t_max: float) -> None:
    """The received rate over every window of ``window_s`` that closes in the run, where the block-by-block check
    closes it (at the first block at least ``window_s`` after the window's start)."""
    j0 = 0
    if ch.rate_ref is None:
        ch.rate_ref = (float(nows[0]), n_before + n)
        j0 = 1
    elif t_max - ch.rate_ref[0] < window_s:  # the usual run (t_max: its latest arrival): no window closes in it
        return
    while j0 < nows.size:
        t_ref, n_ref = ch.rate_ref
        hit = np.flatnonzero(nows[j0:] - t_ref >= window_s)
        if not hit.size:
            return
        j = j0 + int(hit[0])
        now, received = float(nows[j]), n_before + (j + 1) * n
        rate = (received - n_ref) / (now - t_ref)
        if abs(rate / ch.fs - 1) > 0.05:
            ch.health.report("rate_mismatch", now)
            ch.health.note("rate_mismatch", f"blocks arrive at {rate:.4g} Hz, the stream runs at {ch.fs:.4g} Hz")
        ch.rate_ref = (now, received)
        j0 = j + 1


def clip_pieces(ch: Any, blocks: Array, nows: Array, clip_samples: int) -> None:
    """Clipping on the groups the block-by-block check judges: the samples held from before and the blocks up to
    the first that brings at least ``clip_samples``, then every ``ceil(clip_samples / n)`` blocks; the rest held.

    Held samples of whole blocks of this size (a stream's usual case) make the first group as long as the others:
    all groups are then judged in one :func:`clipped_rows`."""
    k, n = blocks.shape
    held = sum(b.size for b in ch._clip_buf)  # fewer than clip_samples: a group is judged once it has them
    g = 1 if n >= clip_samples else -(-clip_samples // n)  # blocks a group
    first = -(-(clip_samples - held) // n)  # blocks that close the group begun by the held samples
    if first > k:
        ch._clip_buf.extend(blocks[j] for j in range(k))
        return
    m = (k - first) // g  # whole groups after that one
    head = blocks[: first + m * g].reshape(-1)
    x = np.concatenate([*ch._clip_buf, head]) if held else head
    ch._clip_buf = []
    lead = held + first * n  # samples of the first group
    if lead == g * n:  # as long as the others: judged with them
        groups, end_of_first = x.reshape(m + 1, g * n), first - 1
    else:
        if is_clipped(x[:lead]):
            ch.health.report("clipped", float(nows[first - 1]))
        groups, end_of_first = x[lead:].reshape(m, g * n), first - 1 + g
    clipped = clipped_rows(groups)
    for r in clipped.nonzero()[0] if clipped.any() else ():
        ch.health.report("clipped", float(nows[end_of_first + r * g]))
    ch._clip_buf.extend(blocks[j] for j in range(first + m * g, k))
