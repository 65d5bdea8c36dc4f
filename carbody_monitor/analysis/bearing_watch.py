"""One item's bearing inside the monitor: full-rate windows of its sensor, envelope spectra, a defect named.

:class:`BearingWatch` takes its sensor's samples at the channel's full rate (the ingest's raw hook, before any
decimation), cuts them into windows of ``bearing_window_s`` on the data clock (window k holds input samples
k·N … (k+1)·N − 1 of the stream, so every path cuts the same windows; a gap drops the window it falls in),
analyses each (:func:`~carbody_monitor.analysis.envelope.analyse_window`) and holds the result until the
monitor analyses that data time. There it averages the last ``bearing_averages`` envelope spectra and
names the defect at the item's shaft frequency of that moment (:func:`~carbody_monitor.analysis.bearing.
name_defect`), so the answer depends on the data and its time, never on when the samples arrived.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.bearing import BearingEvidence, name_defect
from carbody_monitor.analysis.envelope import EnvelopeWindow, analyse_window
from carbody_monitor.analysis.epochs import DataClock
from carbody_monitor.analysis.ingest import ChannelInput
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.model.bearing import BearingSpec

Array = NDArray[np.float64]
SHAFT_CHANGE = 1e-3  #: the evidence is named again when the shaft frequency moved more than this (fraction)
BAND_SPAN = 2.2  #: the demodulation band is at least this many times the highest line searched wide


class BearingWatch:
    """Envelope analysis of one item's bearing on one channel (see the module doc)."""

    def __init__(self, item: str, sensor: str, spec: BearingSpec, p: AnalysisParams, nominal_hz: float) -> None:
        self.item = item
        self.sensor = sensor
        self.orders = spec.defect_orders()
        self.p = p
        self.nominal_hz = nominal_hz
        self.fs: float | None = None
        self.n = 0  # samples per window
        self._buf: list[Array] = []
        self._filled = 0
        self._next: int | None = None  # input index the current window expects next
        self._start: int | None = None  # input index of the current window's first sample
        self.held: list[EnvelopeWindow] = []
        self.recent: deque[EnvelopeWindow] = deque(maxlen=p.bearing_averages)
        self.evidence: BearingEvidence | None = None
        self._shaft = math.nan  # the shaft frequency the evidence was named at
        self.origin_s = 0.0

    def attach(self, channel: ChannelInput, clock: DataClock) -> BearingWatch:
        """Feed this watch the channel's full-rate samples (its raw hook) on the monitor's data clock."""
        channel.raw_hooks.append(lambda _name, x, index, fs: self.feed(x, index, fs, clock.origin_s or 0.0))
        return self

    def _min_band_hz(self) -> float:
        """The band must carry the highest line searched (a 2nd harmonic and its shaft sideband) as modulation."""
        fund = max(o * (2.0 if d == "rolling_element" else 1.0) for d, o in self.orders.items())
        return BAND_SPAN * (2 * fund + 1) * self.nominal_hz

    def feed(self, x: Array, index: int, fs: float, origin_s: float) -> None:
        """Samples ``x`` of the sensor, the first at input index ``index`` of a stream at ``fs`` (Hz)."""
        if self.fs != fs:
            self.fs, self.n = fs, max(256, round(self.p.bearing_window_s * fs))
            self._reset()
        self.origin_s = origin_s
        if self._next is not None and index != self._next:
            self._reset()  # a gap: this window is incomplete
        pos = 0
        while pos < x.size:
            i = index + pos
            if self._start is None:
                skip = (-i) % self.n  # windows start at multiples of n on the data clock
                if skip >= x.size - pos:
                    break
                pos += skip
                self._start = index + pos
            take = min(self.n - self._filled, x.size - pos)
            self._buf.append(x[pos : pos + take])
            self._filled += take
            pos += take
            if self._filled == self.n:
                self._window()
        self._next = index + x.size

    def _reset(self) -> None:
        self._buf, self._filled, self._start = [], 0, None

    def _window(self) -> None:
        assert self.fs is not None and self._start is not None
        x = np.concatenate(self._buf)
        t_end = self.origin_s + (self._start + self.n) / self.fs
        self.held.append(analyse_window(x, self.fs, t_end, min(self._min_band_hz(), self.fs / 4)))
        self._reset()

    def at(self, t_s: float, shaft_hz: float) -> BearingEvidence | None:
        """The evidence at data time ``t_s`` (windows ending by then), the shaft at ``shaft_hz`` (Hz)."""
        new = False
        while self.held and self.held[0].t_end_s <= t_s:
            self.recent.append(self.held.pop(0))
            new = True
        if not self.recent:
            return self.evidence
        f_r = shaft_hz if math.isfinite(shaft_hz) and shaft_hz > 0 else self.nominal_hz
        if not new and self.evidence is not None and abs(f_r / self._shaft - 1) < SHAFT_CHANGE:
            return self.evidence  # nothing new to say: the same windows at (about) the same shaft speed
        self._shaft = f_r
        last = self.recent[-1]
        same = [w for w in self.recent if w.ses.size == last.ses.size]
        # each window's SES in units of its own level: windows demodulate bands of different power (the
        # kurtogram may choose another band), and a plain mean would be the loudest window's alone
        ses = np.mean([w.ses / _level(w) for w in same], axis=0)
        defect, line, lines = name_defect(
            ses, last.df_hz, f_r, self.orders, len(same), self.p.bearing_slip, self.p.false_detection
        )
        self.evidence = BearingEvidence(
            last.t_end_s, defect, line.frequency_hz if line else math.nan, line.margin_db if line else math.nan,
            line.ratio if line else math.nan, (last.band.lo_hz, last.band.hi_hz), last.band.kurtosis,
            last.kurtosis, last.crest_factor, dict(last.rms_bands),
            {d: {"frequency_hz": ln.frequency_hz, "margin_db": ln.margin_db} for d, ln in lines.items()},
        )
        return self.evidence


def _level(w: EnvelopeWindow) -> float:
    """The median of a window's SES over 2 Hz to a quarter of its band width (where the lines are searched)."""
    lo = max(1, round(2.0 / w.df_hz))
    hi = max(lo + 8, round(0.25 * w.band.width_hz / w.df_hz))
    m = float(np.median(w.ses[lo:hi]))
    return m if m > 0 else 1.0
