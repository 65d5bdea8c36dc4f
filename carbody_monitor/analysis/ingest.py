"""Ingest and health of one accelerometer channel: samples in, checked, into a streaming Welch PSD.

:class:`ChannelInput` takes blocks (with publication sequence numbers) or stamped IMU samples,
reports what is wrong with them to its :class:`~carbody_monitor.analysis.health.ChannelHealth`,
keeps a data clock (the time of its samples, not of their arrival) and queues the averaged PSD at
fixed points of that clock (:class:`Snapshot`), so that what is analysed depends on the data only,
not on when the caller asks or in which order the channels' messages arrived.

The data clock of every channel of a monitor counts samples from one origin, the stream's start
(:class:`DataClock`: the first sample any channel delivered). Welch segments start only at multiples
of the hop on that clock — after a gap a channel waits for the next one — so the channels of one car
produce their snapshots at the same sample indices (the snapshot's ``epoch``) and the monitor can
analyse them together, in data-time order, whatever the arrival order.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.health import MAX_GAP_S, ChannelHealth, is_clipped, is_flat
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.spectrum import StreamingWelch, WelchParams

Array = NDArray[np.float64]
RATE_WINDOW_S = 30.0  #: blocks: the received rate is compared with the sample rate over windows this long


@dataclasses.dataclass
class DataClock:
    """The data time origin shared by the channels of one monitor: the stream's first sample (s)."""

    origin_s: float | None = None

    def anchor(self, t_first: float) -> float:
        """The origin, set from the first sample of the first channel that delivers data (unless declared)."""
        if self.origin_s is None:
            self.origin_s = float(t_first)
        return self.origin_s

    def declare(self, t_start: float) -> None:
        """The stream's own start (its description says it), before any data: the origin of every path."""
        self.origin_s = float(t_start)


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """An averaged PSD to analyse: its epoch (data-clock sample index of its end), PSD, segments, end time."""

    epoch: int
    psd: Array
    segments: int
    t_end: float  # data time (s) of the end of its newest segment


def analysis_step_samples(welch: WelchParams, p: AnalysisParams) -> int:
    """Samples of the data clock between two analyses of a full averaged window (``analysis_interval_s``)."""
    return max(1, round(p.analysis_interval_s * welch.fs / welch.hop)) * welch.hop


def last_full_epoch_s(welch: WelchParams, p: AnalysisParams, t_s: float) -> float:
    """Data time (s from the stream start) of the last analysis of a full window at or before ``t_s``."""
    span, step = welch.span_samples, analysis_step_samples(welch, p)
    n = math.floor((t_s * welch.fs - span) / step + 1e-9)
    return (span + max(n, 0) * step) / welch.fs


class ChannelInput:
    """One channel's data clock, health and streaming PSD."""

    def __init__(
        self,
        name: str,
        welch: WelchParams,
        p: AnalysisParams,
        on_spectra: Callable[[str, Any, int], None] | None = None,
        clock: DataClock | None = None,
    ) -> None:
        self.name = name
        self.p = p
        self.fs = welch.fs
        self.wp = welch
        self.clock = clock if clock is not None else DataClock()
        self._on_spectra = on_spectra
        hook = self._spectra if on_spectra is not None else None
        self.welch = StreamingWelch(welch, hook)
        self.health = ChannelHealth(hold_s=p.problem_hold_s, stale_timeout_s=p.stale_timeout_s)
        self.last_seq: int | None = None
        self.last_stamp: float | None = None
        self.index: int | None = None  # data-clock sample index of the next sample (None before any data)
        self._seg0 = -1  # data-clock index where the current run of segments starts (-1: waiting for the grid)
        self.rate_ref: tuple[float, int] | None = None  # (arrival time, samples) at the start of the rate window
        self.pending: list[Snapshot] = []
        self._every = analysis_step_samples(welch, p) // welch.hop

    @property
    def started(self) -> bool:
        return self.index is not None

    @property
    def data_time(self) -> float:
        """Data time (s) of the end of the samples received so far (nan before any)."""
        if self.index is None or self.clock.origin_s is None:
            return math.nan
        return self.clock.origin_s + self.index / self.fs

    def _start_at(self, t_first: float) -> None:
        self.index = round((t_first - self.clock.anchor(t_first)) * self.fs)

    def _restart(self) -> None:
        self.welch.reset()
        self._seg0 = -1

    def _spectra(self, spec: Any, first_index: int) -> None:
        """Pass the segments' complex spectra on, keyed by the data-clock sample where each one starts."""
        assert self._on_spectra is not None
        self._on_spectra(self.name, spec, self._seg0 + first_index * self.wp.hop)

    def _due(self, count: int, end: int) -> bool:
        """Is the snapshot after the ``count``-th segment of this run (ending at sample ``end``) analysed?

        While the window fills every segment is; once full, every ``analysis_interval_s`` of data counted on
        the shared clock from the end of a full window started at the origin — so every channel of the car
        is analysed at the same epochs, and after a restart a channel rejoins them.
        """
        if count <= self.p.n_averages:
            return True
        return ((end - self.wp.span_samples) // self.wp.hop) % self._every == 0

    def _feed_welch(self, x: Array) -> None:
        """Feed samples that start at ``self.index``, one segment boundary at a time (each snapshot kept)."""
        hop = self.wp.hop
        assert self.index is not None
        if self._seg0 < 0:  # (re)start: the first segment begins at the next multiple of the hop
            skip = (-self.index) % hop
            if skip >= x.size:
                self.index += x.size
                return
            x = x[skip:]
            self.index += skip
            self._seg0 = self.index
        while x.size:
            count = self.welch.segments_total
            next_end = self._seg0 + count * hop + self.wp.nperseg  # end of the next segment to complete
            n = max(1, min(x.size, next_end - self.index))
            done = self.welch.feed(x[:n])
            self.index += n
            x = x[n:]
            if done and self._due(self.welch.segments_total, next_end):
                t_end = (self.clock.origin_s or 0.0) + next_end / self.fs
                self.pending.append(Snapshot(next_end, self.welch.psd(), self.welch.n_segments, t_end))

    def _accept(self, x: Array, now: float) -> None:
        h = self.health
        assert self.index is not None
        if not np.all(np.isfinite(x)):
            h.report("nonfinite", now, int(np.count_nonzero(~np.isfinite(x))))
            self._restart()
            self.index += x.size  # the data clock keeps running across the dropped block
            return
        h.flat = is_flat(x, self.p.flat_threshold)
        if is_clipped(x):
            h.report("clipped", now)
        self._feed_welch(x)

    def take_pending(self) -> list[Snapshot]:
        """The snapshots waiting for analysis, oldest first, once."""
        snaps, self.pending = self.pending, []
        return snaps

    def feed_block(
        self,
        samples: Any,
        now: float,
        seq: int | None = None,
        declared_size: int | None = None,
        t_first: float | None = None,
    ) -> None:
        """A block of samples (m/s²) received at ``now`` (s).

        ``seq`` is the publication sequence number (gaps and reordering are detected from it),
        ``declared_size`` the size its layout declares (a mismatch with the data is malformed),
        ``t_first`` the time of its first sample when the stream says it (else arrival − duration).
        """
        x = np.asarray(samples, dtype=float).ravel()
        h = self.health
        h.received(now, x.size)
        if x.size == 0 or (declared_size is not None and declared_size != x.size):
            h.report("malformed", now)
            return
        if self.p.expected_block_size and x.size != self.p.expected_block_size:
            h.report("size_mismatch", now)
        if seq is not None and self.last_seq is not None and self.index is not None:
            if seq <= self.last_seq:
                h.report("out_of_order", now)
                return
            if seq != self.last_seq + 1:
                missing = seq - self.last_seq - 1
                if missing * x.size > MAX_GAP_S * self.fs:  # a publisher restart, not lost data
                    h.report("time_jump", now)
                else:
                    h.report("gap", now, missing)
                self._restart()
                self.index += missing * x.size
        if seq is not None:
            self.last_seq = seq
        if self.index is None:
            self._start_at(t_first if t_first is not None else now - x.size / self.fs)
        self._check_rate(now)
        self._accept(x, now)

    def feed_imu(self, stamps_s: Any, z: Any, now: float) -> None:
        """Stamped samples (s, m/s² including gravity), received at ``now``."""
        t = np.asarray(stamps_s, dtype=float).ravel()
        x = np.asarray(z, dtype=float).ravel()
        h = self.health
        h.received(now, x.size)
        if t.size != x.size or x.size == 0:
            h.report("malformed", now)
            return
        dt = 1.0 / self.fs
        prev = self.last_stamp
        newest = np.maximum.accumulate(np.concatenate([[prev if prev is not None else -math.inf], t]))[:-1]
        keep = t > newest  # a sample must advance past every stamp accepted before it
        if not np.all(keep):
            h.report("out_of_order", now, int(np.count_nonzero(~keep)))
            t, x = t[keep], x[keep]
            if t.size == 0:
                return
        steps = np.diff(np.concatenate([[prev], t])) if prev is not None else np.diff(t)
        restarted = self.index is None
        if steps.size:
            if np.any(steps > 1.5 * dt):
                holes = steps[steps > 1.5 * dt]
                jumps = holes > MAX_GAP_S  # a clock jump: one event each, not billions of "missing" samples
                if np.any(jumps):
                    h.report("time_jump", now, int(np.count_nonzero(jumps)))
                if np.any(~jumps):
                    h.report("gap", now, int(np.sum(np.round(holes[~jumps] / dt) - 1)))
                self._restart()
                restarted = True
            regular = steps[steps <= 1.5 * dt]
            if regular.size >= 4 and abs(float(np.median(regular)) / dt - 1) > 0.01:
                h.report("rate_mismatch", now)
        origin = self.clock.anchor(float(t[0]))
        if restarted:  # the data clock follows the stamps at a start and across a gap; else it counts samples
            self.index = round((t[0] - origin) / dt)
        self.last_stamp = float(t[-1])
        self._accept(x, now)

    def _check_rate(self, now: float) -> None:
        """Blocks: compare the samples received with the elapsed time over windows of RATE_WINDOW_S."""
        if self.rate_ref is None:
            self.rate_ref = (now, self.health.received_samples)
            return
        t_ref, n_ref = self.rate_ref
        if now - t_ref >= RATE_WINDOW_S:
            rate = (self.health.received_samples - n_ref) / (now - t_ref)
            if abs(rate / self.fs - 1) > 0.05:
                self.health.report("rate_mismatch", now)
            self.rate_ref = (now, self.health.received_samples)


class ImuBatcher:
    """Collects per-sample IMU readings per channel and hands them on in batches of ``size``."""

    def __init__(self, size: int = 64) -> None:
        self.size = size
        self._buf: dict[str, tuple[list[float], list[float]]] = {}

    def add(self, channel: str, stamp_s: float, z: float) -> tuple[list[float], list[float]] | None:
        """Add one reading; returns a full batch (stamps, z) when one is ready."""
        stamps, zs = self._buf.setdefault(channel, ([], []))
        stamps.append(stamp_s)
        zs.append(z)
        if len(zs) >= self.size:
            return self._take(channel)
        return None

    def _take(self, channel: str) -> tuple[list[float], list[float]]:
        batch = self._buf[channel]
        self._buf[channel] = ([], [])
        return batch

    def drain(self) -> list[tuple[str, list[float], list[float]]]:
        """Every non-empty partial batch, emptied."""
        return [(ch, *self._take(ch)) for ch, (_, zs) in list(self._buf.items()) if zs]
