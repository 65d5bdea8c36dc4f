"""Streaming decimation to the band an analysis needs: an anti-alias FIR, then every ``q``-th sample.

A 12 kHz or 48 kHz bearing-rig channel analysed for rotor lines below a few hundred hertz needs neither
its full rate nor 192,000-sample segments: :func:`decimation_factor` picks the smallest integer ``q`` that
brings the rate to at most ``max_rate_hz``, and :class:`Decimator` low-passes (a linear-phase Kaiser FIR
from :func:`scipy.signal.firwin`, pass band to 0.4 of the output rate, stop band from its Nyquist
frequency, 80 dB) and keeps every ``q``-th sample, block by block.

The output sample ``j`` is the filtered value centred on input sample ``j·q`` of the data clock (the
filter's delay is compensated, its length is ``2·q·r + 1``), so the decimated channels of one car stay
on one grid whatever their block sizes, and after a restart the first output is the first whose whole
filter span lies in the new run (no start transient). Why not :func:`scipy.signal.decimate`: it filters a
whole array at once (or with zero-phase filtering, both ways), not an endless stream in blocks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

Array = NDArray[np.float64]
PASS_FRACTION = 0.4  #: pass band edge as a fraction of the output rate
STOP_DB = 80.0  #: stop-band attenuation


def decimation_factor(rate_hz: float, max_rate_hz: float) -> int:
    """The smallest integer ``q`` with ``rate_hz / q <= max_rate_hz`` (1: no decimation)."""
    if max_rate_hz <= 0 or rate_hz <= max_rate_hz:
        return 1
    return math.ceil(rate_hz / max_rate_hz - 1e-9)


def usable_band_hz(rate_hz: float, q: int) -> float:
    """Highest frequency an analysis at ``rate_hz / q`` may use (Hz): the FIR's pass band, else 0.45·rate."""
    return PASS_FRACTION * rate_hz / q if q > 1 else 0.45 * rate_hz


def anti_alias_taps(q: int) -> Array:
    """The linear-phase low-pass FIR for decimation by ``q`` (odd length, delay a multiple of ``q``)."""
    from scipy.signal import firwin, kaiser_beta  # here: only a rate above the analysis rate needs it

    width = (0.5 - PASS_FRACTION) / q  # transition band, as a fraction of the input rate
    beta = kaiser_beta(STOP_DB)
    n = (STOP_DB - 7.95) / (2.285 * 2 * math.pi * width) + 1  # Kaiser's length formula
    r = max(2, math.ceil((n - 1) / (2 * q)))
    taps = firwin(2 * q * r + 1, (0.5 - (0.5 - PASS_FRACTION) / 2) / q, window=("kaiser", beta), fs=1.0)
    return np.asarray(taps, dtype=np.float64)


class Decimator:
    """Decimate one channel by ``q`` in blocks, on the data clock (see the module doc)."""

    def __init__(self, q: int) -> None:
        if q < 2:
            raise ValueError(f"q = {q} (allowed: >= 2; no decimator is needed for 1)")
        self.q = q
        self.taps = anti_alias_taps(q)
        self.delay = (self.taps.size - 1) // 2  # a multiple of q
        self._buf = np.zeros(0)
        self._start = 0  # input index of _buf[0]
        self._next: int | None = None  # output index of the next output sample

    def restart(self, index: int) -> None:
        """The next input sample is input index ``index`` of the data clock (a start, or after a gap)."""
        self._buf = np.zeros(0)
        self._start = index
        self._next = None

    def feed(self, x: Any) -> tuple[int, Array]:
        """Add input samples; return (output index of the first output, outputs) — possibly none."""
        x = np.asarray(x, dtype=float).ravel()
        self._buf = np.concatenate([self._buf, x]) if self._buf.size else x.copy()
        q, d = self.q, self.delay
        if self._next is None:  # the first output whose filter span starts inside this run
            self._next = -((-(self._start + d)) // q)
        first = self._next
        end = self._start + self._buf.size  # input index one past the newest sample
        last = (end - 1 - d) // q  # newest output whose span is complete
        if last < first:
            return first, np.zeros(0)
        lo = first * q - d - self._start  # buffer index of the first output's span start
        n_out = last - first + 1
        spans = sliding_window_view(self._buf[lo : lo + (n_out - 1) * q + self.taps.size], self.taps.size)[::q]
        y = spans @ self.taps[::-1]
        self._next = last + 1
        keep = self._next * q - d - self._start
        self._buf = self._buf[keep:]
        self._start += keep
        return first, np.asarray(y, dtype=np.float64)
