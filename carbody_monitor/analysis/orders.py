"""Order tracking: a rotor's 1× followed through speed changes (run-up, coast-down), segment by segment.

The averaged PSD the monitor judges smears a line whose frequency moves; the tracker looks at every Welch
segment on its own (4 s at 0.25 Hz resolution, one every hop). In each it finds the 1× as the bin whose
power over the local noise floor (the running median over ±``wlen_hz``, robust to the line's own lobe) exceeds what
noise reaches with probability ``false_detection`` anywhere in the searched window — a single segment's
bin is χ² with 2 degrees of freedom, so ``P/median > ln(W/p)/ln 2`` over ``W`` bins. (Not the averaged
PSD's line test: a line moving through a segment is wider than a tone, and that test wants it narrow.)

- with a speed reference (a tachometer, an rpm column) at the segment's time, within 2 % of it;
- without one, from the spectrum itself: within ``slew_hz_per_s`` × elapsed time of the last point while
  the track holds, else anywhere in the item's band. A line whose half (or third) is also a detected line
  is that line's harmonic, so the track takes the lower one; a new track is confirmed only when two
  consecutive segments agree (a single noise bin never starts one).

Each point is (data time of the segment's centre, frequency by parabolic interpolation, 0-pk amplitude
in m/s², where it came from). The tracker keeps the spectrogram of its band for the figure when asked.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.references import TimedValues
from carbody_monitor.analysis.spectrum import WelchParams
from carbody_monitor.analysis.windows import periodic_window

Array = NDArray[np.float64]
LOBE = 2  #: bins each side of a Hann line's peak bin (summed for its power)
REFERENCE_WINDOW = 0.02  #: with a speed reference, the 1× is searched within this fraction of it
SUB_HARMONICS = (3, 2)  #: a line whose 1/3 or 1/2 is also a line is taken as that line's harmonic


@dataclasses.dataclass(frozen=True)
class SegmentLine:
    """The strongest line of a window of one segment's PSD."""

    frequency_hz: float
    amplitude: float  # m/s² 0-pk
    ratio: float  # peak bin over the local floor (median)
    threshold: float

    @property
    def detected(self) -> bool:
        return self.ratio > self.threshold


@dataclasses.dataclass(frozen=True)
class TrackPoint:
    """One segment's 1×: data time of the segment's centre (s, the stream's clock), frequency (Hz),
    amplitude (m/s² 0-pk), the line's margin over its detection threshold (dB), and its source."""

    t_s: float
    frequency_hz: float
    amplitude: float
    margin_db: float
    source: str  # "reference" or "spectrum"


class OrderTracker:
    """Follows one item's 1× on one channel's segments (see the module doc).

    Parameters
    ----------
    welch : WelchParams
        The channel's analysis grid.
    band : (float, float)
        Where the 1× may be (Hz).
    slew_hz_per_s : float
        Fastest change of the 1× the track follows.
    false_detection : float
        Probability of calling noise a line, per searched window.
    reference : TimedValues, optional
        The item's speed reference (Hz at data times), read at each segment's time.
    spectrogram_hz : float, optional
        Keep each segment's PSD up to this frequency (for the figure); None keeps none.
    """

    def __init__(
        self,
        welch: WelchParams,
        band: tuple[float, float],
        slew_hz_per_s: float,
        false_detection: float,
        reference: TimedValues | None = None,
        spectrogram_hz: float | None = None,
        wlen_hz: float = 8.0,
    ) -> None:
        self.wp = welch
        self.f = welch.frequencies()
        self.df = welch.resolution_hz
        self.band = (max(band[0], 2 * self.df), min(band[1], float(self.f[-3])))
        self.slew = slew_hz_per_s
        self.false_detection = false_detection
        self.floor_bins = max(2 * round(wlen_hz / self.df) + 1, 4 * LOBE + 9)
        self.reference = reference
        win = periodic_window(welch.window, welch.nperseg)
        self._scale = 1.0 / (welch.fs * float(np.sum(win**2)))
        self.points: list[TrackPoint] = []
        self._tentative: TrackPoint | None = None
        self._held: list[tuple[float, Array]] = []  # (segment centre, s; PSD) not yet tracked
        n_view = int(np.searchsorted(self.f, spectrogram_hz, side="right")) if spectrogram_hz else 0
        self._view = n_view
        self.spectrogram_t: list[float] = []
        self.spectrogram: list[Array] = []

    def _test(self, psd: Array, lo: float, hi: float) -> SegmentLine | None:
        """The strongest line between ``lo`` and ``hi`` (Hz) against the local floor; None outside the grid."""
        lo, hi = max(lo, self.band[0]), min(hi, self.band[1])  # never outside the item's band
        k_lo = max(math.ceil(lo / self.df), LOBE + 1)
        k_hi = min(math.floor(hi / self.df), self.f.size - LOBE - 2)
        if k_hi < k_lo:
            return None
        pad = self.floor_bins // 2
        a, b = max(k_lo - pad, 0), min(k_hi + pad + 1, psd.size)
        from scipy.ndimage import median_filter  # here: only a rotor reference's order test needs scipy.ndimage

        region = psd[a:b]
        floor = median_filter(region, size=self.floor_bins, mode="nearest")[k_lo - a : k_hi + 1 - a]
        ratio = psd[k_lo : k_hi + 1] / np.maximum(floor, 1e-300)
        j = int(np.argmax(ratio))
        k = k_lo + j
        la, lb, lc = (math.log(max(float(psd[i]), 1e-300)) for i in (k - 1, k, k + 1))
        den = la - 2 * lb + lc
        delta = max(-0.5, min(0.5, 0.5 * (la - lc) / den)) if den < 0 else 0.0
        noise_mean = float(floor[j]) / math.log(2.0)  # an exponential's median is ln 2 of its mean
        power = float(np.sum(psd[k - LOBE : k + LOBE + 1]) - (2 * LOBE + 1) * noise_mean) * self.df
        threshold = math.log((k_hi - k_lo + 1) / self.false_detection) / math.log(2.0)
        return SegmentLine((k + delta) * self.df, math.sqrt(2 * max(power, 0.0)), float(ratio[j]), threshold)

    def _fundamental(self, psd: Array, t: SegmentLine) -> SegmentLine:
        """The line itself, or the lower line it is the harmonic of (its 1/3 or 1/2, when detected in band)."""
        for h in SUB_HARMONICS:
            f = t.frequency_hz / h
            if f < self.band[0]:
                continue
            sub = self._test(psd, f - 1.5 * self.df, f + 1.5 * self.df)
            if sub is not None and sub.detected:
                return sub
        return t

    def add(self, spectra: Any, first_start: int, origin_s: float) -> None:
        """New segments' complex spectra, the first starting at analysis sample ``first_start``, tracked now."""
        self.queue(spectra, first_start, origin_s)
        self.advance(math.inf)

    def queue(self, spectra: Any, first_start: int, origin_s: float) -> None:
        """New segments, held until :meth:`advance` reaches their time (so the speed reference is read when
        the monitor analyses that time, whatever order the topics arrived in)."""
        spec = np.atleast_2d(spectra)
        hop = self.wp.hop
        for i in range(spec.shape[0]):
            psd = (spec[i].real ** 2 + spec[i].imag ** 2) * self._scale
            psd[1 : (None if self.wp.nperseg % 2 else -1)] *= 2.0
            t = origin_s + (first_start + i * hop + 0.5 * self.wp.nperseg) / self.wp.fs
            self._held.append((t, psd))

    def advance(self, t_until: float) -> None:
        """Track the held segments whose centre is at or before data time ``t_until`` (s)."""
        while self._held and self._held[0][0] <= t_until:
            t, psd = self._held.pop(0)
            if self._view:
                self.spectrogram_t.append(t)
                self.spectrogram.append(psd[: self._view].astype(np.float32))
            self._segment(psd, t)

    def _segment(self, psd: Array, t: float) -> None:
        ref = self.reference.at(t, 2 * self.wp.nperseg / self.wp.fs) if self.reference is not None else None
        if ref is not None:
            half = max(REFERENCE_WINDOW * ref, 1.5 * self.df)
            line = self._test(psd, ref - half, ref + half)
            if line is not None and line.detected:
                self.points.append(self._point(t, line, "reference"))
            return
        last = self.points[-1] if self.points else None
        gap = 2.5 * self.wp.hop / self.wp.fs
        if last is not None and t - last.t_s <= gap:  # the track holds: follow it
            reach = self.slew * (t - last.t_s) + 2 * self.df
            line = self._test(psd, last.frequency_hz - reach, last.frequency_hz + reach)
            if line is not None and line.detected:
                self.points.append(self._point(t, line, "spectrum"))
                return
        line = self._test(psd, *self.band)
        if line is None or not line.detected:
            self._tentative = None
            return
        p = self._point(t, self._fundamental(psd, line), "spectrum")
        prev = self._tentative
        if prev is not None and t - prev.t_s <= gap and abs(p.frequency_hz - prev.frequency_hz) <= (
            self.slew * (t - prev.t_s) + 2 * self.df
        ):
            self.points += [prev, p]
            self._tentative = None
        else:
            self._tentative = p

    @staticmethod
    def _point(t: float, line: SegmentLine, source: str) -> TrackPoint:
        margin = 10 * math.log10(max(line.ratio / line.threshold, 1e-30))
        return TrackPoint(t, line.frequency_hz, line.amplitude, margin, source)

    def at(self, t: float, max_age_s: float) -> TrackPoint | None:
        """The newest point at or before data time ``t``, if at most ``max_age_s`` older."""
        for p in reversed(self.points):
            if p.t_s <= t:
                return p if t - p.t_s <= max_age_s else None
        return None

    def to_json(self, origin_s: float) -> dict[str, Any]:
        """The track with times from the stream start: ``{time_s, frequency_hz, amplitude, source}``."""
        return {
            "time_s": [round(p.t_s - origin_s, 4) for p in self.points],
            "frequency_hz": [round(p.frequency_hz, 4) for p in self.points],
            "amplitude": [p.amplitude for p in self.points],
            "source": [p.source for p in self.points],
        }
