"""Ingest and health of one accelerometer channel: samples in, checked, placed on the data clock, into its PSD.

:class:`ChannelInput` takes blocks (with publication sequence numbers) or stamped IMU samples, reports what
is wrong with them to its :class:`~carbody_monitor.analysis.health.ChannelHealth`, places them on the data
clock (the time of the samples, not of their arrival; :mod:`carbody_monitor.analysis.epochs`) and hands them
to its :class:`~carbody_monitor.analysis.epochs.SpectrumStage`.

Stamped samples are placed by their count (:class:`~carbody_monitor.analysis.timebase.SampleClock`), the
stamps telling only where samples are missing: a short dropout (up to ``max_fill_s``) is filled by linear
interpolation and counted (no WARN), a longer hole is a ``gap`` (the PSD restarts), one beyond
``MAX_GAP_S`` a ``time_jump``. Repeated stamps are counted and the samples kept. The stamps' own rate is
fitted over every ``rate_fit_s`` of data (:func:`~carbody_monitor.analysis.timebase.fit_rate`); one that
disagrees with the rate the monitor runs at by more than ``rate_tolerance`` is a ``rate_mismatch`` naming
both rates.

Hooks see the samples at the channel's full rate before any decimation (``raw_hooks``: the bearing analysis
needs the band above the rotor lines).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.block_run import BlockChunk, clip_pieces, feed_run
from carbody_monitor.analysis.epochs import DataClock, SpectrumStage
from carbody_monitor.analysis.health import MAX_GAP_S, ChannelHealth, Extremes, is_clipped, is_flat
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.spectrum import WelchParams
from carbody_monitor.analysis.timebase import RateError, RateFit, Run, SampleClock, fit_rate

Array = NDArray[np.float64]
RATE_WINDOW_S = 30.0  #: blocks: the received rate is compared with the sample rate over windows this long
CLIP_SAMPLES = 1024  #: clipping is judged on at least this many samples at a time
MIN_FIT_S = 1.0  #: a record shorter than rate_fit_s has its rate fitted at its end if at least this long (s)
RawHook = Callable[[str, Array, int, float], None]  # (channel, samples, input index of the first, input rate)


class ChannelInput:
    """One channel's data clock, health and spectrum stage.

    Parameters
    ----------
    name : str
    welch : WelchParams
        At the analysis rate (the input rate divided by ``q``).
    p : AnalysisParams
    on_spectra : callable, optional
        Receives (channel, complex spectra of new segments, analysis index of the first's start); the spectra
        are valid during the call only.
    clock : DataClock
        Shared by the channels of one monitor.
    q : int
        Decimation factor from the input rate to the analysis rate.
    """

    def __init__(
        self,
        name: str,
        welch: WelchParams,
        p: AnalysisParams,
        on_spectra: Callable[[str, Any, int], None] | None = None,
        clock: DataClock | None = None,
        q: int = 1,
    ) -> None:
        self.name = name
        self.p = p
        self.q = q
        self.fs = welch.fs * q  # input rate, Hz
        self.wp = welch
        self.clock = clock if clock is not None else DataClock()
        hook = (lambda spec, first: on_spectra(name, spec, first)) if on_spectra is not None else None
        self.stage = SpectrumStage(welch, q, p, self.clock, hook)
        self.health = ChannelHealth(hold_s=p.problem_hold_s, stale_timeout_s=p.stale_timeout_s)
        self.raw_hooks: list[RawHook] = []
        self.last_seq: int | None = None
        self.last_stamp: float | None = None
        self.index: int | None = None  # data-clock input-sample index of the next sample (None before any data)
        self.rate_ref: tuple[float, int] | None = None  # (arrival time, samples) at the start of the rate window
        self.sample_clock: SampleClock | None = None
        self.rate_fit: RateFit | None = None  # the stamps' rate over the latest window of rate_fit_s
        self._fit_t: list[Array] = []  # stamps of the current rate window
        self._clock_offset = 0  # data-clock index minus the sample clock's index
        self._last_x = math.nan  # the last sample accepted (a dropout is filled from it)
        self._clip_buf: list[Array] = []  # samples not yet judged for clipping

    @property
    def started(self) -> bool:
        return self.index is not None

    @property
    def analysis_next(self) -> int:
        """Analysis-sample index below which this channel has delivered (or never will deliver) its samples."""
        if self.index is None:
            return -1
        return (self.index - self.stage.delay) // self.q

    @property
    def data_time(self) -> float:
        """Data time (s) of the end of the samples received so far (nan before any)."""
        if self.index is None or self.clock.origin_s is None:
            return math.nan
        return self.clock.origin_s + self.index / self.fs

    @property
    def pending(self) -> list[Any]:
        return self.stage.pending

    def take_pending(self) -> list[Any]:
        """The snapshots waiting for analysis, oldest first, once."""
        return self.stage.take_pending()

    def _start_at(self, t_first: float) -> None:
        self.index = round((t_first - self.clock.anchor(t_first)) * self.fs)
        self.stage.restart(self.index)

    def _restart(self) -> None:
        assert self.index is not None
        self.stage.restart(self.index)

    def _accept(self, x: Array, now: float, steps: int = 1) -> None:
        """Samples that continue the data clock; ``steps`` equal pieces of them as they came (a sample clock's
        placement steps: each is judged as if it came alone, the samples go to the spectrum in one piece)."""
        h = self.health
        assert self.index is not None
        hi, lo = float(x.max()), float(x.min())  # both finite: every sample is (max and min carry any nan or inf)
        if not (math.isfinite(hi) and math.isfinite(lo)):
            if steps > 1:  # the pieces one by one: only those with a non-finite sample are dropped
                n = x.size // steps
                for i in range(steps):
                    self._accept(x[i * n : (i + 1) * n], now)
                return
            h.report("nonfinite", now, int(np.count_nonzero(~np.isfinite(x))))
            self.index += x.size  # the data clock keeps running across the dropped block
            self._restart()
            return
        if steps > 1:
            pieces = x.reshape(steps, x.size // steps)
            h.flat = is_flat(pieces[-1], self.p.flat_threshold)  # as the last piece's
            clip_pieces(self, pieces, np.full(steps, now), CLIP_SAMPLES)
        else:
            h.flat = is_flat(x, self.p.flat_threshold, (hi, lo))
            self._clip_check(x, now, (hi, lo))
        for hook in self.raw_hooks:
            hook(self.name, x, self.index, self.fs)
        self.index += x.size
        self._last_x = float(x[-1])
        self.stage.feed(x)

    def clock_json(self) -> dict[str, Any]:
        """What the channel's clock says: its rate, the analysis rate, and for stamped samples the stamps'
        fitted rate, jitter, repeated stamps and dropouts (counted, not raised)."""
        doc: dict[str, Any] = {"sample_rate_hz": self.fs, "analysis_rate_hz": self.wp.fs, "decimation": self.q}
        if self.sample_clock is not None:
            c = self.sample_clock.counts
            doc.update(stamped=True, jitter_s=c.jitter_s, repeated_stamps=c.repeated, dropouts=c.dropped)
        if self.rate_fit is not None:
            doc["stamps_rate_hz"] = self.rate_fit.rate_hz
        return doc

    def _clip_check(self, x: Array, now: float, extremes: Extremes) -> None:
        """Clipping judged on at least ``CLIP_SAMPLES`` at a time: stamped samples come in pieces of 64, where
        one slow crest of a quantised signal looks like a flat top. ``extremes``: ``x``'s (max, min)."""
        if x.size >= CLIP_SAMPLES and not self._clip_buf:
            if is_clipped(x, extremes=extremes):
                self.health.report("clipped", now)
            return
        self._clip_buf.append(x)
        if sum(b.size for b in self._clip_buf) >= CLIP_SAMPLES:
            joined, self._clip_buf = np.concatenate(self._clip_buf), []
            if is_clipped(joined):
                self.health.report("clipped", now)

    # ------------------------------------------------------------------ blocks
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
                self.index += missing * x.size
                self._restart()
        if seq is not None:
            self.last_seq = seq
        if self.index is None:
            self._start_at(t_first if t_first is not None else now - x.size / self.fs)
        self._check_block_rate(now)
        self._accept(x, now)

    def feed_blocks(self, run: BlockChunk, lo: int = 0, hi: int | None = None) -> int:
        """The stream's next blocks of one size (rows ``lo:hi`` of ``run``) as :meth:`feed_block` takes each,
        checked and analysed as one run (:func:`~carbody_monitor.analysis.block_run.feed_run`); how many it took
        (0: a gap, a size or a non-finite sample, the stream's first block — the caller feeds them one by one)."""
        return feed_run(self, run, lo, run.x.shape[0] if hi is None else hi, CLIP_SAMPLES, RATE_WINDOW_S)

    def _check_block_rate(self, now: float) -> None:
        """Blocks: compare the samples received with the elapsed time over windows of RATE_WINDOW_S."""
        if self.rate_ref is None:
            self.rate_ref = (now, self.health.received_samples)
            return
        t_ref, n_ref = self.rate_ref
        if now - t_ref >= RATE_WINDOW_S:
            rate = (self.health.received_samples - n_ref) / (now - t_ref)
            if abs(rate / self.fs - 1) > 0.05:
                self.health.report("rate_mismatch", now)
                text = f"blocks arrive at {rate:.4g} Hz, the stream runs at {self.fs:.4g} Hz"
                self.health.note("rate_mismatch", text)
            self.rate_ref = (now, self.health.received_samples)

    # ------------------------------------------------------------------ stamped samples
    def feed_imu(self, stamps_s: Any, z: Any, now: float) -> None:
        """Stamped samples (s, m/s² including gravity), received at ``now``."""
        t = np.asarray(stamps_s, dtype=float).ravel()
        x = np.asarray(z, dtype=float).ravel()
        h = self.health
        h.received(now, x.size)
        if t.size != x.size or x.size == 0:
            h.report("malformed", now)
            return
        prev = self.last_stamp
        newest = np.maximum.accumulate(np.concatenate([[prev if prev is not None else -math.inf], t]))[:-1]
        keep = np.isfinite(t) & (t >= newest)  # a stamp may repeat the one before, never go back
        if not np.all(keep):
            h.report("out_of_order", now, int(np.count_nonzero(~keep)))
            t, x = t[keep], x[keep]
            if t.size == 0:
                return
        self.last_stamp = float(t[-1])
        if self.sample_clock is None:
            self.sample_clock = SampleClock(self.fs, MAX_GAP_S)
        self._check_stamp_rate(t, now)
        self._take_runs(self.sample_clock.push(t, x), now)

    def flush(self, now: float) -> None:
        """The end of the stream: place the samples held back for the stamps' look-ahead."""
        if self.sample_clock is None:
            return
        if self._fit_t and self.rate_fit is None:  # a record shorter than rate_fit_s: fit what there is
            stamps = np.concatenate(self._fit_t)
            if stamps[-1] - stamps[0] >= MIN_FIT_S:
                self._fit_t = []
                self._judge_rate(stamps, now)
        self._take_runs(self.sample_clock.flush(), now)

    def _take_runs(self, runs: list[Run], now: float) -> None:
        h = self.health
        assert self.sample_clock is not None
        counts = self.sample_clock.counts
        for r in runs:
            if self.index is None or r.jump:
                if r.jump:
                    h.report("time_jump", now)
                self._start_at(r.t_first)
                assert self.index is not None
                self._clock_offset = self.index - r.first
            else:
                hole = r.first + self._clock_offset - self.index
                if 0 < hole <= max(1, round(self.p.max_fill_s * self.fs)) and math.isfinite(self._last_x):
                    fill = np.linspace(self._last_x, float(r.x[0]), hole + 2)[1:-1]
                    h.report("dropout", now, hole)
                    self._accept(fill, now)
                elif hole > 0:
                    h.report("gap", now, hole)
                    self.index += hole
                    self._restart()
            self._accept(r.x, now, r.steps)
        if counts.repeated > h.counts["repeated_stamp"]:
            h.report("repeated_stamp", now, counts.repeated - h.counts["repeated_stamp"])

    def _check_stamp_rate(self, t: Array, now: float) -> None:
        """Fit the stamps' rate over every ``rate_fit_s`` of data; a disagreement is a rate_mismatch."""
        self._fit_t.append(t)
        first = self._fit_t[0][0]
        if t[-1] - first < self.p.rate_fit_s:
            return
        stamps = np.concatenate(self._fit_t)
        self._fit_t = []
        self._judge_rate(stamps, now)

    def _judge_rate(self, stamps: Array, now: float) -> None:
        try:
            fit = fit_rate(stamps)
        except RateError:
            return
        self.rate_fit = fit
        if abs(fit.rate_hz / self.fs - 1) > self.p.rate_tolerance:
            self.health.report("rate_mismatch", now)
            self.health.note(
                "rate_mismatch", f"stamps say {fit.rate_hz:.5g} Hz, the stream runs at {self.fs:.5g} Hz"
            )
            if self.sample_clock is not None:  # place the samples by their own rate (the PSD axis stays wrong)
                self.sample_clock.retime(fit.rate_hz)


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
