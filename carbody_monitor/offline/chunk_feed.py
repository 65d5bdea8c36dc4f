"""``analyze`` at the speed of the data: a bag fed to the monitor chunk by chunk, as numpy arrays.

:func:`feed_chunks` reads every file of the bag with :func:`carbody_monitor.bag.chunks.chunk_batches`
(a chunk decompressed once, its CRC checked, each channel's messages gathered through the chunk's message
index) and feeds the monitor what the message-by-message path feeds it, in the same data-time order and with
the same reports: every message before a report is fed before it (per-sample Imu as one array per channel,
decoded at its fixed offsets, blocks of one layout in runs, speeds and rotor references as arrays, the other
topics as messages). Between two epochs, the reports of a recording's every second analyse nothing: their
blocks, speeds and references are fed in one run each (held back, or the reports passed over), before the
report that may analyse an epoch — the state it reports on is the message path's.

It returns None — nothing fed — when a file is not eligible, and raises
:class:`~carbody_monitor.bag.chunks.ChunkError` when a chunk turns out damaged or the summary's counts are not
met; :func:`carbody_monitor.offline.analyze.analyze_bag` then reads the bag the general way, which counts the
losses.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from carbody_monitor.analysis.block_run import BlockChunk, takes
from carbody_monitor.bag.chunks import ChunkBatch, ChunkError, Fixed, chunk_batches
from carbody_monitor.bag.reader import RawMessage
from carbody_monitor.contract import BLOCK
from carbody_monitor.offline.chunk_layouts import Blocks, Layouts, Small
from carbody_monitor.wire.imu_cdr import decode_batch, decode_fixed
from carbody_monitor.wire.messages import decode_block


def reports_due(next_report: float, now: float, period: float) -> int:
    """How many reports of the grid (one each ``period`` s from ``next_report``) fall before ``now``."""
    return math.floor((now - next_report) / period) + 1


def feed_chunks(prep: Any, feed: Any, window: tuple[float, float] | None,
                reports_until: Any) -> tuple[float | None, float, float] | None:
    """Feed the bag of ``prep`` into ``feed`` (see the module doc); (first log time s, last fed s, last seen s)."""
    iters = []
    for f in prep.bag.files:
        it = chunk_batches(f, feed.wanted, min_fixed=1, summary_of=prep.bag.summary_of(f))
        if it is None:
            return None
        iters.append(it)
    state = _State(prep.params.report_period_s, window)
    ended = False  # past the window's end: the rest is not read (nor counted against metadata.yaml)
    for it in iters:
        for batch in it:
            if state.feed_batch(batch, feed, reports_until):
                ended = True
                break
        if ended:
            break
    if not ended:
        prep.bag._check_counts(state.counts, set(feed.wanted))  # what metadata.yaml declares, as the reader does
    return state.t0, state.now, state.t_last


class _State:
    def __init__(self, period: float, window: tuple[float, float] | None) -> None:
        self.period, self.window = period, window
        self.t0: float | None = None
        self.next_report = 0.0
        self.now = 0.0
        self.t_last = -math.inf
        self.counts: dict[str, int] = {}
        self.done = False
        self.layouts = Layouts()  # the layouts verified, to read the chunks' messages as arrays
        # a topic's messages of this chunk decoded once, for all its reports: blocks (_blocks), the others (_small)
        self._blocks_of: dict[str, Blocks | None] = {}
        self._small_of: dict[str, Small] = {}
        # channel -> (its chunk's blocks, rows lo:hi): blocks held back while they cannot complete a snapshot (_run)
        self._held: dict[str, tuple[BlockChunk, int, int]] = {}
        # topic -> (its chunk's speeds or references, rows lo:hi, their times): held back as the blocks are
        self._held_small: dict[str, tuple[Small, int, int, np.ndarray]] = {}

    def feed_batch(self, b: ChunkBatch, feed: Any, reports_until: Any) -> bool:
        """Feed one chunk; True once the window's end is passed."""
        times = {t: f.log_time_ns.astype(np.float64) * 1e-9 for t, f in b.fixed.items()}
        other = [m.log_time_ns * 1e-9 for m in b.other]
        for t, f in b.fixed.items():
            self.counts[t] = self.counts.get(t, 0) + f.starts.size
        for m in b.other:
            self.counts[m.topic] = self.counts.get(m.topic, 0) + 1
        allt = np.concatenate([*times.values(), np.asarray(other)]) if times or other else np.empty(0)
        if not allt.size:
            return False
        self.t_last = max(self.t_last, float(allt.max()))
        if self.t0 is None:  # the first message read, in stored order (the message reader's t0)
            self.t0 = b.first_ns * 1e-9
            self.next_report = self.t0 + (self.window[0] if self.window else 0.0) + self.period
        lo_w, hi_w = (self.t0 + self.window[0], self.t0 + self.window[1]) if self.window else (-math.inf, math.inf)
        other_t = np.asarray(other)
        self._blocks_of, self._small_of = {}, {}
        cur = dict.fromkeys(times, 0)  # each topic's times are sorted (chunk_batches): a cursor per topic
        cur_other = 0
        # every message's time, sorted, where the reports that would analyse nothing may be passed over (_quiet)
        order = np.sort(allt) if self.window is None and not any(m.topic in feed.by_topic for m in b.other) else None
        while True:
            if order is not None:
                self.next_report = self._quiet(feed, b, times, cur, order)
            # everything before the next report, inside the window, not fed yet
            for t, v in times.items():
                hi = int(np.searchsorted(v, self.next_report, "left"))
                if hi > cur[t]:
                    # the window's messages among them: one run of them, the times being sorted
                    lo, top = cur[t], hi
                    if self.window:
                        lo = max(lo, int(np.searchsorted(v, lo_w, "left")))
                        top = min(top, int(np.searchsorted(v, hi_w, "left")))
                    if top > lo:
                        self._feed_fixed(feed, t, b.fixed[t], slice(lo, top), v)
                    cur[t] = hi
            hi = int(np.searchsorted(other_t, self.next_report, "left"))
            for k in range(cur_other, hi):
                if lo_w <= other[k] < hi_w:
                    self.now = other[k]
                    feed.feed(b.other[k], self.now)
            cur_other = hi
            rest = [float(v[cur[t]]) for t, v in times.items() if cur[t] < v.size]
            if cur_other < other_t.size:
                rest.append(float(other_t[cur_other]))
            e = min(rest) if rest else math.inf  # the next message at or after the report: the reports due before it
            if e >= hi_w or _epoch_waiting(feed.monitor):
                self._release(feed)  # an epoch may be analysed at the next report: every block before it fed
            if not rest:
                return False
            if e >= hi_w:
                return True
            self.next_report = reports_until(feed, self.next_report, e, self.period)

    def _quiet(self, feed: Any, b: ChunkBatch, times: dict[str, np.ndarray], cur: dict[str, int],
               order: np.ndarray) -> float:
        """The next report's time once the steps of reports that would analyse nothing are passed over.

        A step is what the loop does from a report's time ``r``: feed the messages before ``r``, make the reports
        due before the next message (``reports_until``). Its reports analyse nothing when no snapshot is pending
        or queued and no block before ``r`` completes one (:meth:`_completing`): they make no report and change
        nothing (``_Feed.report``), so the step is passed over, its next report's time computed as
        ``reports_until`` computes it. Its messages are fed with the next step's, as one run a topic.
        """
        r = self.next_report
        if _epoch_waiting(feed.monitor):
            return r
        t_safe = min((self._completing(feed, t, b.fixed[t], v, cur[t]) for t, v in times.items()
                      if t in feed.by_topic and cur[t] < v.size), default=math.inf)
        while r <= t_safe:
            j = int(np.searchsorted(order, r, "left"))
            if j >= order.size:
                break
            r += reports_due(r, float(order[j]), self.period) * self.period
        return r

    def _completing(self, feed: Any, topic: str, f: Fixed, v: np.ndarray, lo: int) -> float:
        """The time of the first block from row ``lo`` on that may complete a snapshot of its channel: after the
        blocks that the channel's stage takes without completing one (``quiet_samples``, those held back counted),
        when they follow each other in one layout; else the next block's (math.inf: none in the chunk)."""
        meta, inp = feed.prep.bag.topics.get(topic), feed.monitor.inputs.get(feed.by_topic[topic])
        if meta is None or meta.msgtype != BLOCK or inp is None:
            return float(v[lo])
        blocks, held = self._chunk_blocks(feed.by_topic[topic], topic, f, v), self._held.get(feed.by_topic[topic])
        if blocks is None or blocks.declared != blocks.chunk.x.shape[1]:
            return float(v[lo])
        first = lo
        if held is not None:
            if held[0] is not blocks.chunk or held[2] != lo:
                return float(v[lo])
            first = held[1]
        hi = min(first + inp.stage.quiet_samples() // blocks.chunk.x.shape[1], v.size)
        if hi <= lo or not takes(inp, blocks.chunk, first, hi):
            return float(v[lo])
        return float(v[hi]) if hi < v.size else math.inf

    def _chunk_blocks(self, ch: str, topic: str, f: Fixed, t_s: np.ndarray) -> Blocks | None:
        """The chunk's blocks of ``topic`` (channel ``ch``) when they share one layout, decoded once a chunk."""
        if topic not in self._blocks_of:
            self._blocks_of[topic] = self.layouts.blocks(ch, f, t_s)
        return self._blocks_of[topic]

    def _feed_fixed(self, feed: Any, topic: str, f: Fixed, run: slice, t_s: np.ndarray) -> None:
        """The messages ``run`` of a topic's (views, not copies)."""
        if topic not in feed.by_topic:  # speed, rotor references, truth: as messages, in log-time order
            self._feed_small(feed, topic, f, run, t_s)
            return
        sub = f.part(run)
        ch = feed.by_topic[topic]
        self.now = float(t_s[run.stop - 1])
        feed.n_msgs += run.stop - run.start
        meta = feed.prep.bag.topics.get(topic)
        if meta is not None and meta.msgtype == BLOCK:
            # the chunk's blocks of one layout, else these blocks' when they have one
            whole = self._chunk_blocks(ch, topic, f, t_s)
            part = None if whole else self.layouts.blocks(ch, sub, t_s[run])
            one = (whole, run.start, run.stop) if whole else (part, 0, run.stop - run.start) if part else None
            self._blocks(feed, ch, sub, t_s[run], one)
            return
        out = decode_fixed(sub, feed.prep.roles[ch].axis)
        if out is None:  # not one layout: the general decoder, message by message
            rows = sub.rows()
            out = decode_batch([r.tobytes() for r in rows], feed.prep.roles[ch].axis)
        stamps, x, bad = out
        if bad:
            feed.decode_errors[topic] = feed.decode_errors.get(topic, 0) + bad
        if stamps.size:
            feed.monitor.feed_imu(ch, stamps, x, self.now)

    def _feed_small(self, feed: Any, topic: str, f: Fixed, run: slice, t_all: np.ndarray) -> None:
        """The messages ``run`` of a topic other than the accelerometers' as the message reader feeds them. Speeds
        (``std_msgs/Float64``) and rotor references (Float64MultiArray ``[t, f, angle]``, read at the end of the
        message when every message of the chunk has the bytes before them of one that decodes to the same numbers
        there) go in arrays; the others message by message."""
        if topic not in self._small_of:
            self._small_of[topic] = self.layouts.small(feed, topic, f)
        small = self._small_of[topic]
        kind, speeds, tail = small.kind, small.speeds, small.tail
        t_s = t_all[run]
        good = None
        if tail is not None:  # the rows whose [t, f, angle] are all finite with f > 0, judged all at once
            tail = tail[run]
            good = np.isfinite(tail).all(axis=1) & (tail[:, 1] > 0)
        if speeds is not None or (good is not None and good.all()):  # (the usual case) all at once, as one by one
            self._hold_small(feed, topic, small, run, t_all)
            self.now = float(t_s[-1])
            return
        self._release_small(feed, topic)
        usable = good.tolist() if good is not None else [False] * t_s.size
        rows = f.part(run).rows() if tail is None or not all(usable) else None
        for k in range(t_s.size):
            self.now = float(t_s[k])
            if usable[k] and tail is not None:
                feed.monitor.set_rotor_hz(feed.rotor_topics[topic], float(tail[k, 1]), float(tail[k, 0]))
            elif rows is not None:
                i = run.start + k
                feed.feed(RawMessage(topic, kind, int(f.log_time_ns[i]), 0, int(f.sequence[i]), rows[k].tobytes()),
                          self.now)

    def _blocks(self, feed: Any, ch: str, sub: Fixed, t_s: np.ndarray,
                one: tuple[Blocks, int, int] | None) -> None:
        """The blocks ``sub``: with ``one`` (their rows of a chunk of blocks of one layout) the stream's next ones
        in one piece, else decoded one by one."""
        blocks, lo, hi = one if one is not None else (None, 0, 0)
        x_all = blocks.chunk.x[lo:hi] if blocks is not None else None
        declared = blocks.declared if blocks is not None else None
        rows = sub.rows() if x_all is None else None
        si = feed.prep.info.get(ch)
        taken = 0
        if blocks is not None and declared == blocks.chunk.x.shape[1]:  # the stream's next blocks in one piece, once
            # it has started (a run of one block too: the chunk's checks are made once for all its runs)
            taken = self._run(feed, ch, blocks.chunk, lo, hi)
        else:
            self._release(feed, ch)
        for k in range(taken, t_s.size):
            seq = int(sub.sequence[k]) or None
            t_first = si.block_start_s(seq) if si is not None and seq is not None else None
            if x_all is not None:
                x = x_all[k]
            elif rows is not None:
                try:
                    x, declared = decode_block(rows[k].tobytes())
                except Exception:
                    topic = feed.prep.roles[ch].topic
                    feed.decode_errors[topic] = feed.decode_errors.get(topic, 0) + 1
                    continue
            feed.monitor.feed_block(ch, x, float(t_s[k]), seq=seq, declared_size=declared, t_first=t_first)

    def _run(self, feed: Any, ch: str, run: BlockChunk, lo: int, hi: int) -> int:
        """Rows ``lo:hi`` of ``run`` fed as one run (how many taken, as ``feed_blocks``), or held back with those
        held before them while together they cannot complete a snapshot of the channel.

        Until a snapshot is completed the monitor's reports analyse nothing and are not made (``_Feed.report``):
        the blocks between reports ~8 s apart go in one run instead of one a report. They are fed before any
        report that may analyse an epoch (a snapshot pending or queued), the chunk's end or the window's.
        """
        held = self._held.pop(ch, None)
        if held is not None and (held[0] is not run or held[2] != lo):
            feed.monitor.feed_blocks(ch, *held)
            held = None
        first = held[1] if held is not None else lo
        inp = feed.monitor.inputs.get(ch)
        if inp is None or not takes(inp, run, first, hi):
            if held is not None:
                feed.monitor.feed_blocks(ch, run, first, lo)
            return feed.monitor.feed_blocks(ch, run, lo, hi)
        if self.window is None and (hi - first) * run.x.shape[1] <= inp.stage.quiet_samples():
            self._held[ch] = (run, first, hi)
            return hi - lo
        feed.monitor.feed_blocks(ch, run, first, hi)
        return hi - lo

    def _release(self, feed: Any, ch: str | None = None) -> None:
        """Feed the blocks held back (of ``ch``, default every channel's, and every speed and reference)."""
        for c in [ch] if ch is not None else list(self._held):
            if (held := self._held.pop(c, None)) is not None:
                feed.monitor.feed_blocks(c, *held)
        for topic in list(self._held_small) if ch is None else ():
            self._release_small(feed, topic)

    def _hold_small(self, feed: Any, topic: str, small: Small, run: slice, t_all: np.ndarray) -> None:
        """Speeds or references ``run`` of a topic held back, with those held before them (the monitor reads them
        at an epoch's time, or at a report made: both after :meth:`_release`)."""
        held = self._held_small.get(topic)
        if self.window is None and held is not None and held[0] is small and held[2] == run.start:
            self._held_small[topic] = (small, held[1], run.stop, t_all)
            return
        self._release_small(feed, topic)
        self._held_small[topic] = (small, run.start, run.stop, t_all)

    def _release_small(self, feed: Any, topic: str) -> None:
        """Feed a topic's speeds or references held back, all at once, as ``_Feed.feed`` does each message's."""
        if (held := self._held_small.pop(topic, None)) is None:
            return
        small, lo, hi, t_all = held
        t_s = t_all[lo:hi]
        if small.speeds is not None:
            feed.monitor.set_speeds(small.speeds[lo:hi], t_s)
            feed.speeds.extend(small.speeds[lo:hi].tolist(), float(t_s[0]))
        elif small.tail is not None:
            feed.monitor.set_rotor_hz(feed.rotor_topics[topic], small.tail[lo:hi, 1], small.tail[lo:hi, 0])


def _epoch_waiting(mon: Any) -> bool:
    """May the monitor's next report analyse an epoch (a snapshot pending in a channel, or queued)?"""
    return bool(mon.queue) or any(i.pending for i in mon.inputs.values())


__all__ = ["ChunkError", "feed_chunks"]
