"""From samples on the data clock to averaged PSDs at fixed points of it (epochs).

The data clock of every channel of a monitor counts samples from one origin, the stream's start
(:class:`DataClock`). A channel's :class:`SpectrumStage` decimates its samples to the analysis rate when
its own rate is higher than the analysis needs (:mod:`carbody_monitor.analysis.decimate`), runs the
streaming Welch PSD and queues a :class:`Snapshot` at fixed points of the clock. Welch segments start only
at multiples of the hop on that clock — after a gap a channel waits for the next one — so the channels of
one car produce their snapshots at the same analysis-sample indices (the snapshot's ``epoch``) and the
monitor can analyse them together, in data-time order, whatever the arrival order.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.decimate import Decimator, decimation_factor, usable_band_hz
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.spectrum import StreamingWelch, WelchParams

Array = NDArray[np.float64]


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
    """An averaged PSD to analyse: its epoch (analysis-sample index of its end), PSD, segments, end time."""

    epoch: int
    psd: Array
    segments: int
    t_end: float  # data time (s) of the end of its newest segment


@dataclasses.dataclass(frozen=True)
class AnalysisGrid:
    """How a stream at ``input_rate_hz`` is analysed: decimated by ``q``, Welch at the analysis rate, up to
    ``f_max_hz`` (the parameters' upper edge, at most what the analysis rate carries)."""

    input_rate_hz: float
    q: int
    welch: WelchParams
    f_max_hz: float

    @property
    def rate_hz(self) -> float:
        """The analysis rate (Hz)."""
        return self.welch.fs


def analysis_grid(p: AnalysisParams, input_rate_hz: float) -> AnalysisGrid:
    """The grid of ``p`` for a stream at ``input_rate_hz``: segments of ``rate / resolution_hz`` samples
    overlapping by ``overlap`` (8192 and 4096 at 2048 Hz and 0.25 Hz), after decimation to at most
    ``max_analysis_rate_hz``."""
    q = decimation_factor(input_rate_hz, p.max_analysis_rate_hz)
    fs = input_rate_hz / q
    nperseg = max(8, round(fs / p.resolution_hz))
    noverlap = min(nperseg - 1, round(p.overlap * nperseg))
    welch = WelchParams(fs, nperseg, noverlap, p.n_averages, p.window)
    return AnalysisGrid(input_rate_hz, q, welch, min(p.f_max_hz, usable_band_hz(input_rate_hz, q)))


def analysis_step_samples(welch: WelchParams, p: AnalysisParams) -> int:
    """Samples of the data clock between two analyses of a full averaged window (``analysis_interval_s``)."""
    return max(1, round(p.analysis_interval_s * welch.fs / welch.hop)) * welch.hop


def last_full_epoch_s(welch: WelchParams, p: AnalysisParams, t_s: float) -> float:
    """Data time (s from the stream start) of the last analysis of a full window at or before ``t_s``."""
    span, step = welch.span_samples, analysis_step_samples(welch, p)
    n = math.floor((t_s * welch.fs - span) / step + 1e-9)
    return (span + max(n, 0) * step) / welch.fs


class SpectrumStage:
    """One channel's samples (at its input rate, ``q`` times the analysis rate) to snapshots on the epoch grid.

    ``on_spectra(spectra, first_start)`` receives the complex spectra of new segments and the analysis-sample
    index where the first of them starts (for cross-spectra and order tracking), valid during the call only.
    """

    def __init__(
        self,
        welch: WelchParams,
        q: int,
        p: AnalysisParams,
        clock: DataClock,
        on_spectra: Callable[[Any, int], None] | None = None,
    ) -> None:
        self.wp = welch
        self.q = q
        self.p = p
        self.clock = clock
        self._on_spectra = on_spectra
        self.welch = StreamingWelch(welch, self._spectra if on_spectra is not None else None)
        self.decimator = Decimator(q) if q > 1 else None
        self.index = 0  # analysis-sample index of the next analysis sample
        self._seg0 = -1  # analysis index where the current run of segments starts (-1: waiting for the grid)
        self._every = analysis_step_samples(welch, p) // welch.hop
        self.pending: list[Snapshot] = []

    @property
    def delay(self) -> int:
        """Input samples an output lags its input by (the anti-alias filter's half length)."""
        return self.decimator.delay if self.decimator is not None else 0

    def restart(self, in_index: int) -> None:
        """The next input sample is input index ``in_index``: a start, or after a gap (the PSD restarts)."""
        self.welch.reset()
        self._seg0 = -1
        if self.decimator is not None:
            self.decimator.restart(in_index)
            self.index = -((-(in_index + self.delay)) // self.q)
        else:
            self.index = in_index

    def feed(self, x: Array) -> None:
        """Input samples that continue the run (see :meth:`restart`)."""
        if self.decimator is not None:
            first, y = self.decimator.feed(x)
            if not y.size:
                return
            self.index = first
            x = y
        self._feed(x)

    def preview(self, x: Array) -> None:
        """The input samples the next feeds may bring (see :meth:`StreamingWelch.preview`): only on a run of
        segments on the grid, without a decimator (whose output is not the input)."""
        if self.decimator is None and self._seg0 >= 0:
            self.welch.preview(x)

    def _spectra(self, spec: Any, first_index: int) -> None:
        assert self._on_spectra is not None
        self._on_spectra(spec, self._seg0 + first_index * self.wp.hop)

    def _due(self, count: int, end: int) -> bool:
        """Is the snapshot after the ``count``-th segment of this run (ending at sample ``end``) analysed?

        While the window fills every segment is; once full, every ``analysis_interval_s`` of data counted on
        the shared clock from the end of a full window started at the origin — so every channel of the car
        is analysed at the same epochs, and after a restart a channel rejoins them.
        """
        if count <= self.p.n_averages:
            return True
        return ((end - self.wp.span_samples) // self.wp.hop) % self._every == 0

    def _next_due(self, count: int) -> int:
        """The number (1-based) of the first segment after the ``count`` completed whose snapshot is due."""
        c = count + 1
        if c <= self.p.n_averages:
            return c
        # segment c ends at seg0 + (c - 1)·hop + nperseg; (end - span) // hop = seg0/hop + c - n_averages
        r = (self._seg0 // self.wp.hop + c - self.p.n_averages) % self._every
        return c + (self._every - r) % self._every

    def _feed(self, x: Array) -> None:
        """Feed analysis samples that start at ``self.index``, one due snapshot at a time: the segments
        between two snapshots are computed together (batched FFTs), not one at a call."""
        hop = self.wp.hop
        if self._seg0 < 0:  # (re)start: the first segment begins at the next multiple of the hop
            skip = (-self.index) % hop
            if skip >= x.size:
                self.index += x.size
                return
            x = x[skip:]
            self.index += skip
            self._seg0 = self.index
        while x.size:
            due = self._next_due(self.welch.segments_total)
            due_end = self._seg0 + (due - 1) * hop + self.wp.nperseg  # end of the next segment analysed
            n = max(1, min(x.size, due_end - self.index))
            self.index += n
            self.welch.feed(x[:n], defer=self.index < due_end)
            x = x[n:]
            if self.index == due_end:
                assert self.welch.segments_total == due and self._due(due, due_end)
                t_end = (self.clock.origin_s or 0.0) + due_end / self.wp.fs
                self.pending.append(Snapshot(due_end, self.welch.psd(), self.welch.n_segments, t_end))

    def quiet_samples(self) -> int:
        """Input samples that can be fed without completing a snapshot: those before the next one's last sample
        (0 while a run of segments waits for the grid, and behind a decimator, whose output lags its input)."""
        if self._seg0 < 0 or self.decimator is not None:
            return 0
        due = self._next_due(self.welch.segments_total)
        return max(0, self._seg0 + (due - 1) * self.wp.hop + self.wp.nperseg - self.index - 1)

    def take_pending(self) -> list[Snapshot]:
        """The snapshots waiting for analysis, oldest first, once."""
        snaps, self.pending = self.pending, []
        return snaps
