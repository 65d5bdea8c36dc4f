"""Tonal peaks in a PSD: detection, sub-bin frequency and tone amplitude.

Detection finds the peaks of the PSD in dB (:mod:`~carbody_monitor.analysis.peak_finding`, as
:func:`scipy.signal.find_peaks` defines them) with a prominence threshold over
the local floor and a bounded ``wlen`` (so prominence is measured against the neighbourhood,
not the whole spectrum). The frequency is refined by fitting a parabola through the log power
of the peak bin and its two neighbours. The tone amplitude is recovered from the power in the
window's main lobe minus the local noise floor: for a one-sided density PSD,
``Σ_k PSD_k·Δf`` over the lobe is the tone's mean square ``A²/2`` (Parseval), which accounts
for the window's equivalent noise bandwidth without a scalloping correction.

Amplitudes are reported as **peak (0-pk)** values, in the unit of the signal (m/s²);
``amplitude_rms = amplitude / √2``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.peak_finding import peaks_of_rows

Array = NDArray[np.float64]
_PARABOLA = np.arange(-1, 2)  #: a peak bin's offsets to itself and its two neighbours
#: a tone found: (amplitude, bin, prominence, floor, tone power, noise power, the power of its three top bins)
_Candidate = tuple[float, int, float, float, float, float, list[float]]


@dataclasses.dataclass(frozen=True)
class Peak:
    """A tone found in a PSD."""

    frequency_hz: float
    amplitude: float  # peak (0-pk), signal unit
    prominence_db: float
    noise_floor: float  # local PSD floor, unit²/Hz
    snr_db: float  # tone mean square over the noise power in its lobe, dB
    amplitude_rel_std: float  # relative standard deviation of the amplitude from the PSD statistics

    @property
    def amplitude_rms(self) -> float:
        return self.amplitude / math.sqrt(2)


@dataclasses.dataclass(frozen=True)
class PeakParams:
    """Peak-search settings."""

    f_min_hz: float = 5.0
    f_max_hz: float = 200.0
    prominence_db: float = 10.0
    wlen_hz: float = 8.0
    lobe_bins: int = 2  # half-width of the main lobe summed for the amplitude (2 for Hann)
    max_peaks: int = 12
    min_amplitude: float = 1e-5  # tones below this (0-pk, signal unit) are ignored: leakage, not machines


class ToneFinder:
    """Finds tones in PSDs on one fixed frequency grid; band and window offsets computed once."""

    def __init__(self, f: Array, params: PeakParams) -> None:
        self.params = params
        self.n = f.size
        self.df = float(f[1] - f[0]) if f.size > 1 else 1.0
        sel = np.flatnonzero((f >= params.f_min_hz) & (f <= params.f_max_hz))
        self.lo, self.hi = (int(sel[0]), int(sel[-1]) + 1) if sel.size >= 3 else (0, 0)
        self.wlen = max(round(params.wlen_hz / self.df) | 1, 3)
        lobe = params.lobe_bins
        half = max(self.wlen // 2, 2 * lobe + 4)  # at least 4 floor bins each side of the lobe
        self.floor_offsets = np.r_[np.arange(-half, -2 * lobe), np.arange(2 * lobe + 1, half + 1)]
        self.lobe_offsets = np.arange(-lobe, lobe + 1)
        # a band whose peaks' windows all lie inside the spectrum needs no clipping of their indices
        self._inside = self.lo - half >= 0 and self.hi - 1 + half <= self.n - 1
        m = self.floor_offsets.size
        self._mid = [m // 2] if m % 2 else [m // 2 - 1, m // 2]  # the median's order statistics

    def _at(self, k: NDArray[np.intp], offsets: NDArray[np.intp]) -> NDArray[np.intp]:
        """Bins ``k + offsets`` (peaks × offsets), clipped to the spectrum where they may leave it."""
        idx = k[:, None] + offsets
        return idx if self._inside else np.clip(idx, 0, self.n - 1)

    def _median_floor(self, flat: Array, at: NDArray[np.intp], k: NDArray[np.intp]) -> Array:
        """Median of each peak's floor bins: ``np.median``'s value, from one partition (a quarter of its cost).
        ``flat``: the PSDs' table as one array, ``at``: each peak's row's first position in it."""
        part = np.partition(flat[at[:, None] + self._at(k, self.floor_offsets)], self._mid, axis=1)
        mid = self._mid
        return part[:, mid[0]] if len(mid) == 1 else (part[:, mid[0]] + part[:, mid[1]]) / 2

    def find(self, psd: Array, n_averages: int = 1) -> list[Peak]:
        """Tones of ``psd`` (unit²/Hz), strongest first, at most ``max_peaks``."""
        return self.find_many([psd], [n_averages])[0]

    def find_many(self, psds: list[Array], n_averages: list[int]) -> list[list[Peak]]:
        """:meth:`find` of each PSD (an epoch's channels), the arrays' work done once for all of them: the arrays
        are an 800-bin band and a handful of peaks, so the numpy calls, not the samples, were the finder's cost."""
        out: list[list[Peak]] = [[] for _ in psds]
        mine = [i for i, psd in enumerate(psds) if self.hi - self.lo >= 3 and psd.size == self.n]
        table = np.array([psds[i] for i in mine]).reshape(len(mine), self.n)  # (PSDs, bins)
        band = table[:, self.lo : self.hi]
        some = np.asarray(band.any(axis=1), dtype=bool)
        if not some.all():  # an all-zero band has no tones
            mine, table, band = [i for i, s in zip(mine, some.tolist(), strict=True) if s], table[some], band[some]
        if not mine:
            return out
        p, df = self.params, self.df
        rows, idx, prominences = peaks_of_rows(10 * np.log10(np.maximum(band, 1e-300)), p.prominence_db, self.wlen)
        k = idx + self.lo
        # per peak, from here on, in Python floats: the peaks are a handful of an 800-bin band, and the ~40 numpy
        # calls on arrays of a few elements they took were half the finder's cost (the same IEEE operations in
        # the same order, so the same values; tested against the array form)
        # noise floor: median of the prominence window without the tone's main lobe (±2·lobe)
        flat, at = table.ravel(), rows * self.n  # (rows and bins as flat positions: a 1-D take is the cheapest)
        floors = self._median_floor(flat, at, k).tolist()
        # tone power: main-lobe sum minus the floor under it (Parseval)
        totals = (flat[at[:, None] + self._at(k, self.lobe_offsets)].sum(axis=1) * df).tolist()
        tops = flat[at[:, None] + self._at(k, _PARABOLA)].tolist()  # the peak bin and its two neighbours
        lobe_n = self.lobe_offsets.size
        found: list[list[_Candidate]] = [[] for _ in mine]
        for r, kk, floor, total, prom, top3 in zip(rows.tolist(), k.tolist(), floors, totals, prominences.tolist(),
                                                   tops, strict=True):
            p_noise = floor * lobe_n * df
            p_tone = max(total - p_noise, 0.0)  # (NaN stays NaN: the first of max's arguments, as np.maximum)
            amp = math.sqrt(2 * p_tone)
            if amp >= p.min_amplitude and p_tone > 0:
                found[r].append((amp, kk, prom, floor, p_tone, p_noise, top3))
        for i, peaks in zip(mine, found, strict=True):
            peaks.sort(key=lambda row: -row[0])  # strongest first; stable, as the array form's argsort
            out[i] = [self._peak(*row, max(n_averages[i], 1)) for row in peaks[: p.max_peaks]]
        return out

    def _peak(self, amp: float, kk: int, prom: float, floor: float, p_tone: float, p_noise: float,
              top3: list[float], n_avg: int) -> Peak:
        """One of the strongest tones: its sub-bin frequency (a parabola through the log power of the three top
        bins, only for the tones kept), its SNR and the amplitude's relative std from the average."""
        a, b, c = top3  # (three calls, not a generator: a third of this method's time)
        la, lb, lc = math.log(max(a, 1e-300)), math.log(max(b, 1e-300)), math.log(max(c, 1e-300))
        den = la - 2 * lb + lc
        delta = min(max(0.5 * (la - lc) / (den if den < 0 else -math.inf), -0.5), 0.5)  # a clip
        return Peak((kk + delta) * self.df, amp, prom, floor, 10 * math.log10(p_tone / max(p_noise, 1e-300)),
                    0.5 * math.sqrt((2 * p_tone * p_noise + p_noise * p_noise) / n_avg) / p_tone)


def find_tones(f: Array, psd: Array, params: PeakParams, n_averages: int = 1) -> list[Peak]:
    """Tones of ``psd`` (density, unit²/Hz, at frequencies ``f``) in ``[f_min_hz, f_max_hz]``.

    Returns at most ``max_peaks`` peaks, strongest first. The local noise floor of a peak is the
    median of its prominence window (``wlen_hz``) without the tone's own main lobe.
    """
    if f.size < 3:
        return []
    return ToneFinder(f, params).find(psd, n_averages)
