"""A run of equal blocks checked at once: what :meth:`ChannelInput.feed_block` checks block by block.

A recorded hour of 256-sample blocks is 28,800 blocks a channel; checking each one in Python (its arrival,
the received rate, clipping) cost more than its spectrum. :func:`feed_run` gives the same reports at the same
times as feeding the blocks one by one — the rate windows closed where the one-by-one check closes them,
clipping judged on the same groups of at least ``CLIP_SAMPLES`` samples, the common case of every group (each
extreme reached a few times: no run to look for) decided for all groups in one array operation — and hands
the samples to the spectrum stage in one piece.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.health import MIN_CLIP_FRACTION, MIN_CLIP_RUN, is_clipped, is_flat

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
    for r in np.flatnonzero((at >= need) & (hi != lo)):  # the few that may sit on an extreme: looked at whole
        out[r] = is_clipped(x[r])
    return out


def feed_run(ch: Any, blocks: Array, nows: Array, seqs: Any, clip_samples: int, rate_window_s: float) -> int:
    """Feed the stream's next blocks of one size to ``ch`` (see :meth:`ChannelInput.feed_blocks`)."""
    (k, n), last, seq = blocks.shape, ch.last_seq, np.asarray(seqs, dtype=np.int64)
    if (k == 0 or ch.index is None or last is None or seq.size != k or seq[0] != last + 1
            or np.any(np.diff(seq) != 1) or (ch.p.expected_block_size and n != ch.p.expected_block_size)
            or not np.all(np.isfinite(blocks))):
        return 0
    h = ch.health
    nows = np.asarray(nows, dtype=np.float64)
    n_before = h.received_samples
    _rate_windows(ch, nows, n_before, n, rate_window_s)
    h.received(float(nows[-1]), k * n)
    clip_pieces(ch, blocks, nows, clip_samples)
    for j in range(k) if ch.raw_hooks else ():
        for hook in ch.raw_hooks:
            hook(ch.name, blocks[j], ch.index + j * n, ch.fs)
    ch.last_seq, h.flat = int(seq[-1]), is_flat(blocks[-1], ch.p.flat_threshold)  # as the last block's
    ch.index += k * n
    ch._last_x = float(blocks[-1, -1])
    ch.stage.feed(blocks.reshape(-1))
    return k


def _rate_windows(ch: Any, nows: Array, n_before: int, n: int, window_s: float) -> None:
    """The received rate over every window of ``window_s`` that closes in the run, where the block-by-block check
    closes it (at the first block at least ``window_s`` after the window's start)."""
    j0 = 0
    if ch.rate_ref is None:
        ch.rate_ref = (float(nows[0]), n_before + n)
        j0 = 1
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
    for r in np.flatnonzero(clipped_rows(groups)):
        ch.health.report("clipped", float(nows[end_of_first + r * g]))
    ch._clip_buf.extend(blocks[j] for j in range(first + m * g, k))
