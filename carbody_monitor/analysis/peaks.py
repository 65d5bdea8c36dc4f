"""Tonal peaks in a PSD: detection, sub-bin frequency and tone amplitude.

Detection uses :func:`scipy.signal.find_peaks` on the PSD in dB with a prominence threshold over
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
from scipy.signal import find_peaks

Array = NDArray[np.float64]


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


def refine_frequency(psd: Array, k: int, df: float) -> float:
    """Sub-bin frequency of the peak at bin ``k`` by a parabola through log power."""
    if k <= 0 or k >= psd.size - 1:
        return k * df
    a, b, c = np.log(np.maximum(psd[k - 1 : k + 2], 1e-300))
    den = a - 2 * b + c
    delta = 0.5 * (a - c) / den if den < 0 else 0.0
    return float((k + max(-0.5, min(0.5, delta))) * df)


def tone_amplitude(psd: Array, k: int, df: float, lobe: int, n_avg: int, floor: float) -> tuple[float, float]:
    """Peak amplitude of the tone at bin ``k`` and its relative standard deviation.

    ``A = sqrt(2·(Σ_{|j−k|≤lobe} PSD_j·Δf − floor·(2·lobe+1)·Δf))``. For the uncertainty, the
    lobe power of a Welch average over ``n_avg`` segments has variance ≈ (2·P_t·P_n + P_n²)/n_avg
    (tone P_t and noise P_n power in the lobe); the amplitude's relative std is half that of the power.
    """
    lo, hi = max(k - lobe, 0), min(k + lobe + 1, psd.size)
    total = float(np.sum(psd[lo:hi]) * df)
    p_noise = floor * (hi - lo) * df
    p_tone = max(total - p_noise, 0.0)
    amp = math.sqrt(2 * p_tone)
    if p_tone <= 0:
        return 0.0, math.inf
    var = (2 * p_tone * p_noise + p_noise**2) / max(n_avg, 1)
    return amp, 0.5 * math.sqrt(var) / p_tone


def find_tones(f: Array, psd: Array, params: PeakParams, n_averages: int = 1) -> list[Peak]:
    """Tones of ``psd`` (density, unit²/Hz, at frequencies ``f``) in ``[f_min_hz, f_max_hz]``.

    Returns at most ``max_peaks`` peaks, strongest first.
    """
    if f.size < 3 or not np.any(psd > 0):
        return []
    df = float(f[1] - f[0])
    sel = np.flatnonzero((f >= params.f_min_hz) & (f <= params.f_max_hz))
    if sel.size < 3:
        return []
    lo, hi = sel[0], sel[-1] + 1
    db = 10 * np.log10(np.maximum(psd[lo:hi], 1e-300))
    wlen = max(round(params.wlen_hz / df) | 1, 3)
    idx, props = find_peaks(db, prominence=params.prominence_db, wlen=wlen)
    peaks = []
    half = wlen // 2
    for i, prom in zip(idx, props["prominences"], strict=True):
        k = int(i + lo)
        a, b = max(k - half, 0), min(k + half + 1, psd.size)
        neigh = np.concatenate(
            [psd[a : max(k - 2 * params.lobe_bins, a)], psd[min(k + 2 * params.lobe_bins + 1, b) : b]]
        )
        floor = float(np.median(neigh)) if neigh.size else 0.0
        amp, rel = tone_amplitude(psd, k, df, params.lobe_bins, n_averages, floor)
        p_noise = floor * (2 * params.lobe_bins + 1) * df
        snr = 10 * math.log10((amp**2 / 2) / p_noise) if p_noise > 0 and amp > 0 else math.inf
        if amp >= params.min_amplitude:
            peaks.append(Peak(refine_frequency(psd, k, df), amp, float(prom), floor, snr, rel))
    peaks.sort(key=lambda p: p.amplitude, reverse=True)
    return peaks[: params.max_peaks]
