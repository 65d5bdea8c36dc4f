"""Peaks of a 1-D array and their prominences within a window: :func:`scipy.signal.find_peaks` with
``prominence`` and ``wlen``, as its documentation defines them, vectorised over the peaks — and over the rows of
a 2-D array (an epoch's channels at once: the arrays are short, so the calls, not the samples, are the cost).

- A peak is a sample (or the middle of a flat run, the left one of two middles) whose neighbours on both sides
  are lower; the first and last samples are never peaks.
- Its prominence: from the peak, the array is followed to each side until a higher sample or the window's edge
  (``peak ± wlen // 2``, clipped to the array); the lowest sample passed on each side is that side's base, and
  the prominence is the peak's height over the higher of the two bases.

Why our own: scipy.signal's import costs ~1 s at every start-up on current scipy (see
:mod:`~carbody_monitor.analysis.windows`), and this is the analysis's only other use of it. The windows are a
few tens of bins, so the bases come from one (peaks × window) array instead of a loop over the peaks, and only
for the peaks an upper bound of the prominence (the lowest sample of each half window) does not rule out. Tested
equal to scipy's (indices and prominences) on noise, plateaus and tones.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def local_maxima(x: Array) -> Index:
    """Indices of the peaks of ``x`` (flat tops: the middle sample, rounded down)."""
    n = x.size
    if n < 3:
        return np.zeros(0, dtype=np.intp)
    mid = x[1:-1]
    if not (x[1:] == x[:-1]).any():  # no flat run (a PSD's usual case): higher than both neighbours
        return np.flatnonzero((mid > x[:-2]) & (mid > x[2:])) + 1
    # runs of equal values: a run is a peak when the samples before and after it are both lower
    starts = np.r_[0, np.flatnonzero(x[1:] != x[:-1]) + 1]
    ends = np.r_[starts[1:] - 1, n - 1]
    inner = (starts > 0) & (ends < n - 1)
    s, e = starts[inner], ends[inner]
    top = (x[s - 1] < x[s]) & (x[e + 1] < x[s])
    return ((s[top] + e[top]) // 2).astype(np.intp)


def window_minima(x: Array, length: int) -> Array:
    """``out[..., j] = min(x[..., j : j + length])`` for every full window along the last axis: minima over
    doubling lengths, then two overlapping windows of the largest power of two (a sparse table); NaN propagates.
    (The stamped clock's look-ahead uses it too: faster than scipy.ndimage's running minimum at its windows, and
    no scipy import.)"""
    m, span = x, 1
    while 2 * span <= length:
        m = np.minimum(m[..., :-span], m[..., span:])
        span *= 2
    n = x.shape[-1]
    return np.minimum(m[..., : n - length + 1], m[..., length - span : n - span + 1])


@functools.lru_cache(maxsize=16)
def _walk_offsets(half: int) -> Index:
    """Offsets into the padded array of the samples ``1..half`` left and right of a peak, (1, 2, half)."""
    steps = np.arange(1, half + 1)
    out = (half + np.stack([-steps, steps]))[None]
    out.flags.writeable = False
    return out


def find_peaks_prominence(x: Array, min_prominence: float, wlen: int) -> tuple[Index, Array]:
    """Peaks of ``x`` whose prominence within ``wlen`` samples (odd, >= 3) is at least ``min_prominence``.

    Returns (indices, prominences), in increasing index order, as ``scipy.signal.find_peaks(x,
    prominence=min_prominence, wlen=wlen)`` returns them and its ``"prominences"``.
    """
    _, idx, prominence = peaks_of_rows(np.asarray(x, dtype=np.float64)[None, :], min_prominence, wlen)
    return idx, prominence


def _row_maxima(x: Array) -> tuple[Index, Index]:
    """(rows, indices) of the peaks of every row of ``x``, row by row in increasing index order."""
    if x.shape[1] < 3:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    flat = (x[:, 1:] == x[:, :-1]).any(axis=1)
    mid = x[:, 1:-1]
    if not flat.any():  # no flat run (a PSD's usual case): higher than both neighbours
        rows, idx = np.nonzero((mid > x[:, :-2]) & (mid > x[:, 2:]))
        return rows, idx + 1
    found = [local_maxima(row) for row in x]  # a flat run somewhere: every row by local_maxima, which follows runs
    rows = np.repeat(np.arange(x.shape[0]), [f.size for f in found])
    return rows, np.concatenate(found)


def peaks_of_rows(x: Array, min_prominence: float, wlen: int) -> tuple[Index, Index, Array]:
    """:func:`find_peaks_prominence` of every row of the 2-D ``x``: (rows, indices, prominences), row by row."""
    if wlen < 3:
        raise ValueError(f"wlen = {wlen} (allowed: >= 3 samples)")
    rows, peaks = _row_maxima(x)
    if peaks.size == 0:
        return rows, peaks, np.zeros(0)
    half = wlen // 2
    n = x.shape[1]
    padded = np.full((x.shape[0], n + 2 * half), np.inf)  # past the ends: a higher sample
    padded[:, half : half + n] = x
    # the prominence cannot exceed the peak's height over the higher of the lowest samples of its two half
    # windows (the walks pass through subsets of them): only the peaks that bound lets through are walked.
    # Rows and columns are read as flat positions (a 1-D take is several times cheaper than a 2-D fancy index)
    low = window_minima(padded, half + 1).ravel()  # low[p]: min of x[p - half : p + 1]; [p + half]: of x[p : p+half+1]
    at = rows * (n + half) + peaks
    top = x.ravel()[rows * n + peaks]
    walked = ~(top - np.maximum(low[at], low[at + half]) < min_prominence)  # NaN: walked
    rows, peaks, top = rows[walked], peaks[walked], top[walked][:, None, None]
    vals = padded.ravel()[(rows * (n + 2 * half) + peaks)[:, None, None] + _walk_offsets(half)]  # (peak, side, step)
    stopped = np.logical_or.accumulate(~(vals <= top), axis=2)  # from the first higher sample on (NaN too)
    bases = np.minimum(np.where(stopped, np.inf, vals).min(axis=2), top[:, :, 0])
    prominence = top[:, 0, 0] - bases.max(axis=1)
    keep = prominence >= min_prominence
    return rows[keep], peaks[keep], prominence[keep]
