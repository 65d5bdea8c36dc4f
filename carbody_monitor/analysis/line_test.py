"""Is a rotor line really there? A statistical test of a PSD bin against the local broadband level.

A Welch PSD of stationary noise is, at each bin, the true density times a χ²_ν/ν variable, with ν the
equivalent degrees of freedom of the average (Welch 1967; for overlapping segments
``ν = 2K / (1 + 2 Σ_j (1 - j/K) c_j²)``, ``c_j`` the window's correlation at a shift of j hops; Hann at 50 %
overlap gives ν ≈ 1.89 K). A line at a frequency we expect (the rotor's) is *measured* only when the
largest bin of its search window exceeds the local level by the factor ``F = F⁻¹_{ν, Mν}(1 − p/W)``
(the ratio of the bin to the mean of ``M`` reference bins is F-distributed under noise alone), with ``p``
the false-detection probability chosen for the whole window of ``W`` bins (Bonferroni).

The reference bins lie just outside the line's main lobe (``lobe+1`` to ``lobe+3`` bins each side of the
largest bin): a tone leaves them at its window's sidelobe level, while a broadband hump (the track response
through the wheelset comb filter, a structural resonance: 2–3 Hz wide on the floor at 300 km/h) lifts them
nearly as much as its top bin. Adjacent bins of a Hann-windowed estimate are correlated, so the reference
counts as ``M/2`` independent bins. A second, shape test rejects what is still wider than a line: the
excess over the level of the bins two away from the top (the edge of a Hann lobe, under 5 % of the top for
any bin offset of a pure tone) must stay below 15 % of the top's excess.

When the test fails the sensor reports *not detectable*, with an upper bound on the tone amplitude: the
largest tone that, even at the worst bin offset (the window's scalloping), would still leave the observed
maximum bin below its own value after the noise took its 5 % lower quantile.

References
----------
Welch, P. D., IEEE Trans. Audio Electroacoust. 15 (1967) 70–73 (degrees of freedom of overlapped averages).
Harris, F. J., Proc. IEEE 66 (1978) 51–83 (scalloping loss, equivalent noise bandwidth).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.quantiles import chi2_ppf, f_isf
from carbody_monitor.analysis.windows import periodic_window

Array = NDArray[np.float64]


@functools.lru_cache(maxsize=32)
def welch_dof(window: str, nperseg: int, noverlap: int, n_segments: int) -> float:
    """Equivalent degrees of freedom of a Welch average of ``n_segments`` overlapping segments."""
    w = periodic_window(window, nperseg)
    hop = nperseg - noverlap
    e = float(np.dot(w, w))
    corr = 0.0
    for j in range(1, n_segments):
        shift = j * hop
        if shift >= nperseg:
            break
        c = float(np.dot(w[: nperseg - shift], w[shift:])) / e
        corr += (1 - j / n_segments) * c * c
    return 2.0 * n_segments / (1.0 + 2.0 * corr)


@functools.lru_cache(maxsize=256)
def _threshold(p: float, dof1: float, dof2: float) -> float:
    """The F-distribution quantile the ratio must exceed (cached: the same few are asked for all the time)."""
    return f_isf(p, dof1, dof2)


@functools.lru_cache(maxsize=256)
def _chi2_lower(dof: float) -> float:
    """The 5 % quantile of a χ²_ν/ν density estimate (cached: a handful of ν per monitor)."""
    return chi2_ppf(0.05, dof) / dof


@functools.lru_cache(maxsize=32)
def bin_fraction(window: str, nperseg: int, offset: float) -> float:
    """Share of a tone's mean square that lands in its nearest bin, at ``offset`` bins from its centre."""
    w = periodic_window(window, nperseg)
    n = np.arange(nperseg)
    coherent = abs(np.sum(w * np.exp(-2j * math.pi * offset * n / nperseg))) ** 2
    return float(coherent / (nperseg * np.dot(w, w)))


def edge_share(psd: Array, k: int, level: float, lobe: int = 2) -> float:
    """Excess over ``level`` of the bins ``lobe`` away from bin ``k``, as a share of bin ``k``'s excess.

    Under 0.05 for a pure tone through a Hann window at any bin offset; near 1 for anything as wide as a
    few bins (a hump, a lightly damped resonance at coarse resolution). ``inf`` when bin ``k`` is not above
    ``level`` at all.
    """
    top = float(psd[k]) - level
    edge = 0.5 * (float(psd[max(k - lobe, 0)]) + float(psd[min(k + lobe, psd.size - 1)])) - level
    return edge / top if top > 0 else math.inf


@dataclasses.dataclass(frozen=True)
class LineTest:
    """The test of one expected line on one PSD."""

    frequency_hz: float  # where the largest bin of the window is (refined by a parabola)
    detected: bool
    ratio: float  # largest bin / local level
    threshold: float  # the factor F the ratio had to exceed
    level: float  # local broadband level, unit²/Hz
    amplitude: float  # tone amplitude (0-pk) from the lobe power over the level; 0 when not detected
    amplitude_rel_std: float  # from the PSD statistics
    upper_bound: float  # amplitude (0-pk) no larger tone can have; the amplitude itself when detected
    dof: float

    @property
    def margin_db(self) -> float:
        return 10 * math.log10(max(self.ratio, 1e-300) / self.threshold)


@dataclasses.dataclass(frozen=True)
class DetectionParams:
    """Settings of the line test."""

    false_detection: float = 1e-3  # probability of a false detection per search window
    reference_bins: int = 3  # reference bins on each side, just outside the lobe
    max_edge_share: float = 0.15  # lobe-edge excess / top excess above which the peak is too wide for a line
    lobe_bins: int = 2


@functools.lru_cache(maxsize=8)
def _reference_offsets(lobe: int, m: int) -> NDArray[np.intp]:
    """Offsets of the ``m`` reference bins each side of a line, outside its main lobe (± ``lobe``)."""
    out = np.r_[np.arange(-lobe - m, -lobe), np.arange(lobe + 1, lobe + 1 + m)]
    out.flags.writeable = False
    return out


def detect_line(
    f: Array,
    psd: Array,
    f_center: float,
    half_window_hz: float,
    dof: float,
    window: str,
    nperseg: int,
    params: DetectionParams = DetectionParams(),
) -> LineTest | None:
    """Test for a line within ``half_window_hz`` of ``f_center`` on ``psd`` (density at ``f``, Hz).

    None when the window falls outside the spectrum.
    """
    df = float(f[1] - f[0])
    lo = max(math.floor((f_center - half_window_hz) / df), 1)
    hi = min(math.ceil((f_center + half_window_hz) / df), f.size - 2)
    if hi < lo:
        return None
    k = lo + int(np.argmax(psd[lo : hi + 1]))
    width = hi - lo + 1
    lobe = params.lobe_bins
    m = params.reference_bins
    near = k + _reference_offsets(lobe, m)
    if near[0] < 0 or near[-1] >= f.size:
        near = near[(near >= 0) & (near < f.size)]
    if near.size < 4:
        return None
    ref = psd[near]
    level = float(ref.sum()) / ref.size  # np.mean's value, without its dispatch
    threshold = _threshold(params.false_detection / width, round(dof, 3), round(dof * near.size / 2, 3))
    peak = float(psd[k])
    ratio = peak / level if level > 0 else math.inf
    narrow = edge_share(psd, k, level, lobe) <= params.max_edge_share
    detected = ratio > threshold and narrow
    # sub-bin frequency: parabola through the log power of the top bin and its neighbours
    la, lb, lc = (math.log(max(float(psd[i]), 1e-300)) for i in (k - 1, k, k + 1))
    den = la - 2 * lb + lc
    delta = max(-0.5, min(0.5, 0.5 * (la - lc) / den)) if den < 0 else 0.0
    freq = (k + delta) * df
    lobe_sum = float(psd[max(k - lobe, 0) : k + lobe + 1].sum()) * df
    p_noise = level * (2 * lobe + 1) * df
    p_tone = max(lobe_sum - p_noise, 0.0)
    amp = math.sqrt(2 * p_tone) if detected else 0.0
    # var of a density estimate: 2/ν of its square; the amplitude's relative std is half the power's
    rel = math.inf
    if detected and p_tone > 0:
        rel = 0.5 * math.sqrt((2 * p_tone * p_noise + p_noise**2) * 2 / dof) / p_tone
    g_min = bin_fraction(window, nperseg, 0.5)
    q_lo = _chi2_lower(dof)
    ub = math.sqrt(2 * df * max(peak - q_lo * level, 0.0) / g_min)
    return LineTest(freq, detected, ratio, threshold, level, amp, rel, max(ub, amp), dof)
