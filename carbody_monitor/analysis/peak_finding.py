"""Peaks of a 1-D array and their prominences within a window: :func:`scipy.signal.find_peaks` with
``prominence`` and ``wlen``, as its documentation defines them, vectorised over the peaks.

- A peak is a sample (or the middle of a flat run, the left one of two middles) whose neighbours on both sides
  are lower; the first and last samples are never peaks.
- Its prominence: from the peak, the array is followed to each side until a higher sample or the window's edge
  (``peak ± wlen // 2``, clipped to the array); the lowest sample passed on each side is that side's base, and
  the prominence is the peak's height over the higher of the two bases.

Why our own: scipy.signal's import costs ~1 s at every start-up on current scipy (see
:mod:`~carbody_monitor.analysis.windows`), and this is the analysis's only other use of it. The windows are a
few tens of bins, so the bases come from one (peaks × window) array instead of a loop over the peaks. Tested
equal to scipy's (indices and prominences) on noise, plateaus and tones.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def local_maxima(x: Array) -> Index:
    """Indices of the peaks of ``x`` (flat tops: the middle sample, rounded down)."""
    n = x.size
    if n < 3:
        return np.zeros(0, dtype=np.intp)
    # runs of equal values: a run is a peak when the samples before and after it are both lower
    starts = np.r_[0, np.flatnonzero(x[1:] != x[:-1]) + 1]
    ends = np.r_[starts[1:] - 1, n - 1]
    inner = (starts > 0) & (ends < n - 1)
    s, e = starts[inner], ends[inner]
    top = (x[s - 1] < x[s]) & (x[e + 1] < x[s])
    return ((s[top] + e[top]) // 2).astype(np.intp)


def _side_base(x: Array, peaks: Index, steps: Index, limit: Index) -> Array:
    """The lowest sample met from each peak in the direction ``steps`` (±1, 2, ...) before a higher one or
    ``limit`` (the window's last index on that side)."""
    idx = peaks[:, None] + steps[None, :]
    inside = (idx >= limit[:, None]) if steps[-1] < 0 else (idx <= limit[:, None])
    vals = x[np.clip(idx, 0, x.size - 1)]
    higher = inside & ~(vals <= x[peaks][:, None])  # NaN stops the walk, as in scipy
    passed = inside & ~np.logical_or.accumulate(higher, axis=1)
    return np.minimum(np.where(passed, vals, np.inf).min(axis=1), x[peaks])


def find_peaks_prominence(x: Array, min_prominence: float, wlen: int) -> tuple[Index, Array]:
    """Peaks of ``x`` whose prominence within ``wlen`` samples (odd, >= 3) is at least ``min_prominence``.

    Returns (indices, prominences), in increasing index order, as ``scipy.signal.find_peaks(x,
    prominence=min_prominence, wlen=wlen)`` returns them and its ``"prominences"``.
    """
    x = np.asarray(x, dtype=np.float64)
    if wlen < 3:
        raise ValueError(f"wlen = {wlen} (allowed: >= 3 samples)")
    peaks = local_maxima(x)
    if peaks.size == 0:
        return peaks, np.zeros(0)
    half = wlen // 2
    left = _side_base(x, peaks, -np.arange(1, half + 1), np.maximum(peaks - half, 0))
    right = _side_base(x, peaks, np.arange(1, half + 1), np.minimum(peaks + half, x.size - 1))
    prominence = x[peaks] - np.maximum(left, right)
    keep = prominence >= min_prominence
    return peaks[keep], prominence[keep]
