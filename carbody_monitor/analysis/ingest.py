"""Ingest and health of one accelerometer channel: samples in, checked, into a streaming Welch PSD.

:class:`ChannelInput` takes blocks (with publication sequence numbers) or stamped IMU samples,
reports what is wrong with them to its :class:`~carbody_monitor.analysis.health.ChannelHealth`,
keeps a data clock (the time of its samples, not of their arrival) and snapshots the averaged
PSD at fixed segment counts, so that what is analysed depends on the data only, not on when the
caller asks. :class:`ImuBatcher` groups per-sample IMU messages into arrays for it.
"""

from __future__ import annotations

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


class ChannelInput:
    """One channel's data clock, health and streaming PSD."""

    def __init__(
        self,
        name: str,
        welch: WelchParams,
        p: AnalysisParams,
        on_spectra: Callable[[str, Any, int], None] | None = None,
    ) -> None:
        self.name = name
        self.p = p
        self.fs = welch.fs
        self._on_spectra = on_spectra
        self._restart_sample = 0  # the data-clock sample where the current run of segments starts
        hook = self._spectra if on_spectra is not None else None
        self.welch = StreamingWelch(welch, hook)
        self.health = ChannelHealth(hold_s=p.problem_hold_s, stale_timeout_s=p.stale_timeout_s)
        self.last_seq: int | None = None
        self.last_stamp: float | None = None
        self.t0: float | None = None  # data time of this channel's first sample, s
        self.samples = 0  # samples accepted (data clock)
        self.segments_seen = 0
        self.rate_ref: tuple[float, int] | None = None  # (arrival time, samples) at the start of the rate window
        self.pending: tuple[Array, int, float] | None = None  # (PSD, segments, data time) to analyse
        hop = welch.hop
        self._every = max(1, round(p.analysis_interval_s * self.fs / hop))

    @property
    def data_time(self) -> float:
        return (self.t0 or 0.0) + self.samples / self.fs

    def _restart(self) -> None:
        self.welch.reset()
        self.segments_seen = 0
        self._restart_sample = -1  # set from the data clock when the next accepted block starts

    def _spectra(self, spec: Any, first_index: int) -> None:
        """Pass the segments' complex spectra on, keyed by the data-clock sample where each one starts."""
        assert self._on_spectra is not None
        self._on_spectra(self.name, spec, self._restart_sample + first_index * self.welch.p.hop)

    def _due(self) -> bool:
        """Analyse the averaged PSD every ``analysis_interval_s`` of data.

        The averaged window (``n_averages`` segments) is longer than the interval, so every
        sample takes part in an analysis; while the window fills, every segment is analysed.
        """
        if self.welch.n_segments < self.p.n_averages:
            return True
        first_full = self.segments_seen < self.p.n_averages
        return first_full or self.welch.segments_total - self.segments_seen >= self._every

    def _accept(self, x: Array, now: float) -> None:
        h = self.health
        if not np.all(np.isfinite(x)):
            h.report("nonfinite", now, int(np.count_nonzero(~np.isfinite(x))))
            self._restart()
            self.samples += x.size  # the data clock keeps running across the dropped block
            return
        h.flat = is_flat(x, self.p.flat_threshold)
        if is_clipped(x):
            h.report("clipped", now)
        if self._restart_sample < 0:
            self._restart_sample = self.samples
        self.samples += x.size
        if self.welch.feed(x) and self._due():
            self.segments_seen = self.welch.segments_total
            t_end = self.data_time - self.welch.pending_samples / self.fs
            self.pending = (self.welch.psd(), self.welch.n_segments, t_end)

    def take_pending(self) -> tuple[Array, int, float] | None:
        """The PSD snapshot waiting for analysis (PSD, segments averaged, data time of its end), once."""
        snap, self.pending = self.pending, None
        return snap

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
        if seq is not None and self.last_seq is not None:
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
                self.samples += missing * x.size
        if seq is not None:
            self.last_seq = seq
        if self.t0 is None:
            self.t0 = t_first if t_first is not None else now - x.size / self.fs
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
        if steps.size:
            if np.any(steps > 1.5 * dt):
                holes = steps[steps > 1.5 * dt]
                jumps = holes > MAX_GAP_S  # a clock jump: one event each, not billions of "missing" samples
                if np.any(jumps):
                    h.report("time_jump", now, int(np.count_nonzero(jumps)))
                if np.any(~jumps):
                    h.report("gap", now, int(np.sum(np.round(holes[~jumps] / dt) - 1)))
                self._restart()
            regular = steps[steps <= 1.5 * dt]
            if regular.size >= 4 and abs(float(np.median(regular)) / dt - 1) > 0.01:
                h.report("rate_mismatch", now)
        if self.t0 is None:
            self.t0 = float(t[0])
        self.last_stamp = float(t[-1])
        self.samples = round((t[-1] - self.t0) / dt) + 1 - x.size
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
