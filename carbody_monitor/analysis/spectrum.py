"""Streaming Welch PSD over a sliding window of segments.

:class:`StreamingWelch` takes samples in blocks of any size, computes each segment's
periodogram exactly once (constant detrend, window, one-sided density scaling, as
:func:`scipy.signal.welch` does) and averages the last ``n_averages`` of them. Its PSD equals
``scipy.signal.welch`` on the samples those segments cover.

References
----------
Welch, P. D., "The use of the fast Fourier transform for the estimation of power spectra",
IEEE Trans. Audio Electroacoust. 15 (1967) 70–73.
Harris, F. J., "On the use of windows for harmonic analysis with the DFT", Proc. IEEE 66 (1978).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.fft import NUMPY_2, rfft
from carbody_monitor.analysis.windows import periodic_window

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class WelchParams:
    """Welch settings: ``nperseg`` samples per segment, ``noverlap`` overlap, window name."""

    fs: float
    nperseg: int
    noverlap: int
    n_averages: int
    window: str = "hann"

    def __post_init__(self) -> None:
        if self.fs <= 0:
            raise ValueError(f"fs = {self.fs:g} Hz (allowed: > 0)")
        if self.nperseg < 8:
            raise ValueError(f"nperseg = {self.nperseg} (allowed: >= 8)")
        if not 0 <= self.noverlap < self.nperseg:
            raise ValueError(f"noverlap = {self.noverlap} (allowed: 0 <= noverlap < nperseg = {self.nperseg})")
        if self.n_averages < 1:
            raise ValueError(f"n_averages = {self.n_averages} (allowed: >= 1)")

    @property
    def hop(self) -> int:
        return self.nperseg - self.noverlap

    @property
    def resolution_hz(self) -> float:
        return self.fs / self.nperseg

    @property
    def span_samples(self) -> int:
        """Samples covered by a full window of ``n_averages`` segments."""
        return (self.n_averages - 1) * self.hop + self.nperseg

    def frequencies(self) -> Array:
        return np.fft.rfftfreq(self.nperseg, 1.0 / self.fs).astype(np.float64)


def enbw_bins(win: Array) -> float:
    """Equivalent noise bandwidth of a window, in bins: N·Σw² / (Σw)² (1.5 for Hann)."""
    return float(win.size * np.sum(win**2) / np.sum(win) ** 2)


def segment_periodograms(
    x: Array, p: WelchParams, win: Array, scale: float | None = None, spectra: list[Any] | None = None
) -> Array:
    """One-sided density periodograms (n_segments, n_freq) of the full segments of ``x``.

    ``scale`` = 1/(fs·Σw²) may be passed precomputed; ``spectra``, when given, receives the segments'
    complex spectra (for cross-spectra with another channel segmented the same way).
    """
    if x.size < p.nperseg:
        return np.zeros((0, p.nperseg // 2 + 1))
    x = np.ascontiguousarray(x, dtype=np.float64)
    n_seg = (x.size - p.nperseg) // p.hop + 1
    work = _Workspace(p, n_seg)
    pxx, spec = work.periodograms(x, n_seg, win, 1.0 / (p.fs * np.sum(win**2)) if scale is None else scale)
    if spectra is not None:
        spectra.append(spec)
    return pxx


BATCH = 8
"""Segments transformed together by a :class:`StreamingWelch`, into arrays it keeps.

Why kept arrays: a batch's arrays (a few hundred kB each) are above glibc's threshold for mapping fresh pages.
Allocated anew at every batch, on this project's 2-core host, they cost 175,000 page faults for an hour of three
channels at 2048 Hz, and the monitor's hour took 1.07–1.10 s; kept, 500 faults and 0.69–0.70 s
(``bench/bench_analysis.py``'s loop, old and new alternating).
"""


class _Workspace:
    """The arrays one batch of up to ``rows`` segments is computed in: windowed segments, spectra, periodograms."""

    def __init__(self, p: WelchParams, rows: int) -> None:
        self.p = p
        n_f = p.nperseg // 2 + 1
        self.work = np.empty((rows, p.nperseg))
        self.mean = np.empty((rows, 1))
        self.spec = np.empty((rows, n_f), np.complex128) if NUMPY_2 else None  # scipy.fft's rfft has no ``out``
        self.pxx = np.empty((rows, n_f))

    def periodograms(self, x: Array, n: int, win: Array, scale: float) -> tuple[Array, Any]:
        """The periodograms and complex spectra (views of this workspace, valid until its next use) of the ``n``
        segments of contiguous ``x`` starting at multiples of the hop: constant detrend, window, one-sided
        density scaling, in the order of operations :func:`scipy.signal.welch` uses."""
        p = self.p
        # the overlapping segments as one view of x (numpy checks it lies inside x; as_strided took 5 µs a call)
        segs = np.ndarray((n, p.nperseg), np.float64, x, 0, (p.hop * 8, 8))
        s, mean = self.work[:n], self.mean[:n]
        np.add.reduce(segs, axis=1, keepdims=True, out=mean)  # the mean as ndarray.mean forms it: sum, then / n
        mean /= p.nperseg
        np.subtract(segs, mean, out=s)
        s *= win
        spec = rfft(s, axis=1) if self.spec is None else rfft(s, axis=1, out=self.spec[:n])
        pxx, im2 = self.pxx[:n], self.work[:n, : spec.shape[1]]  # the segments' rows are free once transformed
        np.square(spec.real, out=pxx)
        pxx += np.square(spec.imag, out=im2)
        pxx *= scale
        pxx[:, 1 : (None if p.nperseg % 2 else -1)] *= 2.0
        return pxx, spec


@dataclasses.dataclass
class _Ahead:
    """Segments transformed before their samples were fed (:meth:`StreamingWelch.preview`): ``k`` of them from
    segment number ``first``, over the samples ``x`` that begin at sample ``base`` (counted from the first fed)."""

    first: int
    k: int
    base: int
    x: Array
    pxx: Array
    spec: Any

    def rows(self, c0: int, m: int) -> tuple[Array, Any] | None:
        """The periodograms and spectra of segments ``c0 .. c0 + m - 1``, when all of them are here."""
        i = c0 - self.first
        return (self.pxx[i : i + m], self.spec[i : i + m]) if i >= 0 and i + m <= self.k else None


class StreamingWelch:
    """Sliding-window Welch PSD of one channel, fed in blocks.

    Parameters
    ----------
    params : WelchParams
    on_spectra : callable, optional
        Called with the complex spectra of new segments (rows) and the index of the first of them; the array is
        valid during the call only (it is this object's workspace): keep a copy of what is kept.

    Notes
    -----
    After feeding samples ``x[0:n]``, :meth:`psd` equals
    ``scipy.signal.welch(x[m:n'], fs, window, nperseg, noverlap)[1]`` where the last
    ``n_averages`` complete segments span ``x[m:n']``.
    """

    def __init__(self, params: WelchParams, on_spectra: Callable[[Any, int], None] | None = None) -> None:
        self.p = params
        self.on_spectra = on_spectra
        self.win = periodic_window(params.window, params.nperseg)
        self._scale = 1.0 / (params.fs * float(np.sum(self.win**2)))
        # samples not yet past the start of the next segment, in one array kept (see BATCH): _buf[:_n]
        self._capacity = params.nperseg + BATCH * params.hop
        self._buf = np.empty(self._capacity)
        self._n = 0
        self._work = _Workspace(params, BATCH)
        # a preview's workspace and samples, made at the first (a reader's; a live node never has one)
        self._ahead_space: tuple[_Workspace, Array] | None = None
        self._ahead: _Ahead | None = None
        self._ring = np.zeros((params.n_averages, params.nperseg // 2 + 1))
        self._count = 0  # segments computed so far
        self.samples_in = 0  # samples fed so far
        self.f = params.frequencies()

    @property
    def n_segments(self) -> int:
        """Segments in the current average (≤ n_averages)."""
        return min(self._count, self.p.n_averages)

    @property
    def pending_samples(self) -> int:
        """Samples fed after the start of the next segment (not yet in any periodogram's end)."""
        return self._n - (self.p.noverlap if self._count else 0)

    @property
    def segments_total(self) -> int:
        return self._count

    def end_sample(self) -> int:
        """Index (from the first sample fed) one past the last sample of the newest segment."""
        if self._count == 0:
            return 0
        return (self._count - 1) * self.p.hop + self.p.nperseg

    def feed(self, x: Array, defer: bool = False) -> int:
        """Add samples; returns how many new segments were completed.

        ``defer``: only hold the samples; their segments are computed, in batches of :data:`BATCH`, at the next
        call without it (a caller that needs the PSD only at some segment ends).
        """
        x = np.asarray(x, dtype=float)
        if (a := self._ahead) is not None:  # the previewed segments stand only if these are the samples previewed
            lo = self.samples_in - a.base
            hi = min(lo + x.size, a.x.size)
            if hi > lo and not np.array_equal(a.x[lo:hi], x[: hi - lo]):
                self._ahead = None
        self.samples_in += x.size
        if self._n + x.size > self._buf.size:
            grown = np.empty(max(2 * self._buf.size, self._n + x.size))
            grown[: self._n] = self._buf[: self._n]
            self._buf = grown
        self._buf[self._n : self._n + x.size] = x
        self._n += x.size
        if defer or self._n < self.p.nperseg:
            return 0
        hop, k = self.p.hop, self.p.n_averages
        n_new = (self._n - self.p.nperseg) // hop + 1
        for lo in range(0, n_new, BATCH):
            m = min(BATCH, n_new - lo)
            got = self._ahead.rows(self._count, m) if self._ahead is not None else None
            pxx, spec = got or self._work.periodograms(self._buf[lo * hop :], m, self.win, self._scale)
            if self.on_spectra is not None:
                self.on_spectra(spec, self._count)
            last = pxx[-k:]  # only the newest k segments can be in the average
            self._ring[(self._count + m - last.shape[0] + np.arange(last.shape[0])) % k] = last
            self._count += m
        rest = self._n - n_new * hop
        if self._buf.size > 4 * self._capacity and rest <= self._capacity:  # a long run fed once: not kept grown
            self._buf = np.concatenate([self._buf[n_new * hop : self._n], np.empty(self._capacity - rest)])
        else:
            self._buf[:rest] = self._buf[n_new * hop : self._n]
        self._n = rest
        return n_new

    def preview(self, future: Array) -> None:
        """Samples that the next feeds may bring (a reader that holds them; 1-D, or blocks as the rows of a 2-D
        array, in order): the segments they would complete, up to
        :data:`BATCH`, are transformed now, together, and used as their samples are fed — each fed sample compared
        with the one previewed, a difference dropping them (nothing else changes: the spectra are handed on and
        averaged when their segment completes).

        Why: a reader feeds a short recording one snapshot at a time, and while the average fills every segment
        is one (a fleet bag's 20 s: 8 segments, 8 snapshots). A segment transformed alone costs twice its share of
        a batch (numpy's FFT plans at every call, and vectorises across rows only: 43 against 21 µs here for
        8192 samples); the same bits either way (tested).
        """
        p, c = self.p, self._count
        if self._ahead is not None and self._ahead.rows(c, 1) is not None:
            return
        self._ahead = None
        total = self._n + future.size
        k = min((total - p.nperseg) // p.hop + 1, BATCH) if total >= p.nperseg else 0
        span = (k - 1) * p.hop + p.nperseg
        if k < 2 or span <= self._n:  # one segment, or segments the next feed computes together anyway
            return
        need = span - self._n
        if future.ndim == 2:  # blocks (rows): only those the segments reach are joined
            future = future[: -(-need // future.shape[1])].reshape(-1)
        if self._ahead_space is None:  # kept, as the feed's are (see BATCH)
            self._ahead_space = _Workspace(p, BATCH), np.empty(self._capacity)
        work, x = self._ahead_space[0], self._ahead_space[1][:span]
        x[: self._n] = self._buf[: self._n]
        x[self._n :] = future[:need]
        pxx, spec = work.periodograms(x, k, self.win, self._scale)
        self._ahead = _Ahead(c, k, self.samples_in - self._n, x, pxx, spec)

    def reset(self) -> None:
        """Forget everything (e.g. after a gap in the data)."""
        self._ahead = None
        self._n = 0
        self._ring[:] = 0.0
        self._count = 0

    def psd(self) -> Array:
        """Average of the last ``n_averages`` segment periodograms, (unit²)/Hz."""
        n = self.n_segments
        if n == 0:
            return np.zeros_like(self.f)
        if n < self.p.n_averages:
            return self._ring[:n].mean(axis=0)  # type: ignore[no-any-return]
        return self._ring.mean(axis=0)  # type: ignore[no-any-return]
