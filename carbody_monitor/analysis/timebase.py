"""The sample clock of a stamped stream: its rate, jitter, repeated stamps and dropouts, from the stamps.

A driver stamps every sample (the ``sensor_msgs/Imu`` header) with some clock: a counter of the device
(regular) or the host's time of arrival (late by a varying delay, in bursts after a stall, repeated when two
samples arrive within one tick of a millisecond clock). The samples themselves come at the sensor's rate.
So here:

- the **rate** is the slope of a straight line fitted to stamp against sample count, robustly (residuals
  beyond 4 MADs left out, so a delayed burst does not tilt it) and on a count corrected for the dropouts
  found (:func:`fit_rate`) — not the median interval, which a millisecond clock rounds (a phone's 203.4 Hz
  reads as 200 Hz);
- a sample's place on the data clock is its **count**; the stamps only say where samples are missing
  (:class:`SampleClock`): a *dropout* is a lead of the stamps over the count that **persists**: the
  smallest lead over the next ``W`` samples is more than half a sample period above the stamps' lower
  envelope (delivery delays are positive and pass; lost samples stay). ``W`` is 0.2 s of samples (at
  least 16), longer than a phone's delayed bursts.

The clock processes the samples in fixed chunks counted from the stream's first sample, each with ``W - 1``
samples of look-ahead, so where it places a sample depends on the samples only, never on how they were
batched on the way (a live node and an offline analysis place them alike).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.peak_finding import window_minima

Array = NDArray[np.float64]
CHUNK = 64  #: samples placed per step
MIN_LOOKAHEAD = 16  #: samples of look-ahead at least
LOOKAHEAD_S = 0.2  #: look-ahead in seconds (longer than a delayed burst of a phone's sensor thread)


@dataclasses.dataclass(frozen=True)
class RateFit:
    """A stream's rate from its stamps.

    Attributes
    ----------
    rate_hz : float
        Slope of the robust fit of stamp against dropout-corrected sample count (Hz).
    start_s : float
        The fitted line's time of the first sample (s, the stamps' clock).
    jitter_s : float
        Robust standard deviation of the stamps about the line (s).
    samples : int
        Samples fitted.
    repeated : int
        Stamps equal to the one before.
    dropped : int
        Samples missing (from the persistent leads of the stamps).
    """

    rate_hz: float
    start_s: float
    jitter_s: float
    samples: int
    repeated: int = 0
    dropped: int = 0

    def text(self) -> str:
        return (
            f"{self.rate_hz:.4g} Hz from {self.samples} stamps (jitter {1e3 * self.jitter_s:.2g} ms, "
            f"{self.repeated} repeated, {self.dropped} missing)"
        )


class RateError(ValueError):
    """Stamps from which no rate can be fitted (too few, not increasing)."""


def _line(k: Array, t: Array) -> tuple[float, float, float]:
    """Robust line t ≈ a·k + b: least squares, residuals beyond 4 MADs (+ a tenth of a period) left out."""
    keep = np.ones(k.size, dtype=bool)
    a, b, s = 0.0, float(t[0]), 0.0
    for _ in range(4):
        kk, tt = k[keep], t[keep]
        km, tm = kk.mean(), tt.mean()
        den = float(np.sum((kk - km) ** 2))
        a = float(np.sum((kk - km) * (tt - tm)) / den) if den > 0 else 0.0
        b = float(tm - a * km)
        r = t - (a * k + b)
        s = 1.4826 * float(np.median(np.abs(r[keep] - np.median(r[keep]))))
        new = np.abs(r - np.median(r[keep])) <= 4 * s + 0.1 * abs(a)
        if np.array_equal(new, keep) or np.count_nonzero(new) < 2:
            break
        keep = new
    return a, b, s


MAX_REFITS = 5  #: sample clock and line refitted at most this often (twice is usual)
HEAD_SAMPLES = 200_000  #: a record's rate is fitted to (at most) its first this many stamps


def fit_rate(stamps: Any) -> RateFit:
    """The rate of a stream from its sample stamps (s): see the module doc.

    Raises
    ------
    RateError
        Fewer than 8 stamps, or stamps that do not advance.
    """
    t = np.asarray(stamps, dtype=float).ravel()
    if t.size < 8 or not np.all(np.isfinite(t)):
        raise RateError(f"{t.size} stamps: at least 8 finite ones are needed to fit a rate")
    if t[-1] <= t[0]:
        raise RateError(f"stamps do not advance ({t[0]:.6f} s to {t[-1]:.6f} s)")
    d = np.diff(t)
    repeated = int(np.count_nonzero(d == 0))
    positive = d[d > 0]
    # two first periods: the bare count (a line over it reads 10 % slow when 10 % were lost) and the median
    # interval (robust to loss, but a logger's whole-ms rounding biases it); from each the sample clock finds
    # the dropouts, the line over the corrected count gives the rate, again until the count stays put
    starts = [float(t[-1] - t[0]) / (t.size - 1)]  # the bare count: right when nothing was lost
    if positive.size and abs(float(np.median(positive)) / starts[0] - 1) > 1e-12:
        starts.append(float(np.median(positive)))  # right when much was lost (but biased by ms rounding)
    fits = [_refit(t, a0) for a0 in starts]
    # the true rate leaves only the jitter; a wrong one leaves the saw-tooth of miscounted samples
    a, b, s, dropped = min(fits, key=lambda f: (round(f[2] * 1e7), f[3]))
    return RateFit(1.0 / a, b + float(t[0]), s, int(t.size), repeated, dropped)


#: Intervals all within this relative distance of the period: a clock so regular that the sample clock places
#: every stamp at the next count (64 intervals drift by at most 0.064 of a period, the clock's hole threshold is
#: half of one), so :func:`_refit` can fit the line to the count directly, without placing them.
REGULAR = 1e-3


def _refit(t: Array, a: float) -> tuple[float, float, float, int]:
    """From the period ``a`` (s): place the samples (dropouts found), fit the line again, until the count stays."""
    d = np.diff(t)
    if math.isfinite(a) and a > 0 and d.size and float(np.max(np.abs(d / a - 1))) < REGULAR:
        a, b, s = _line(np.arange(t.size, dtype=float), t - t[0])  # what the placement would count
        return a, b, s, 0
    b, s, dropped = 0.0, math.inf, 0
    previous: int | None = None
    for _ in range(MAX_REFITS):
        if not (math.isfinite(a) and a > 0):
            return math.inf, 0.0, math.inf, 0
        idx = SampleClock(1.0 / a).place_all(t)
        dropped = int(idx[-1] - (t.size - 1))
        a, b, s = _line(idx.astype(float), t - t[0])
        if dropped == previous:
            break
        previous = dropped
    return a, b, s, dropped


@dataclasses.dataclass(frozen=True)
class Run:
    """Samples placed contiguously on the clock: ``first`` is the clock index of ``x[0]``, ``t_first`` its stamp;
    ``jump`` when the stamps jumped beyond ``max_gap_s`` before it (the count then restarts from the stamp)."""

    first: int
    x: Array
    t_first: float
    jump: bool = False
    steps: int = 1  # placement steps of equal length it holds (the clip check sees each as it came)


@dataclasses.dataclass
class ClockCounts:
    """What a :class:`SampleClock` found so far."""

    samples: int = 0
    repeated: int = 0
    dropouts: int = 0  # events
    dropped: int = 0  # samples
    jumps: int = 0
    jitter_sum2: float = 0.0

    @property
    def jitter_s(self) -> float:
        """RMS of the stamps' lead over their lower envelope (s): the delivery jitter."""
        return math.sqrt(self.jitter_sum2 / self.samples) if self.samples else math.nan


class SampleClock:
    """Places stamped samples on a uniform clock of ``rate_hz`` (see the module doc).

    Parameters
    ----------
    rate_hz : float
        The samples' rate (fitted or declared).
    max_gap_s : float
        A hole longer than this is a jump of the stamps' clock: the count restarts from the stamp.
    """

    def __init__(self, rate_hz: float, max_gap_s: float = 60.0) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz = {rate_hz} (allowed: > 0)")
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.window = max(MIN_LOOKAHEAD, round(LOOKAHEAD_S * self.rate_hz))
        self.max_gap_s = max_gap_s
        self.counts = ClockCounts()
        self._t = np.zeros(0)
        self._x = np.zeros(0)
        self._next = 0  # clock index of the next sample to place
        self._t_ref: float | None = None  # stamp of index 0 of the current count
        self._phase = 0.0  # lower envelope of the stamps' lead over the count (s)
        self._last: float | None = None  # last stamp received
        self._jump = False

    def retime(self, rate_hz: float) -> None:
        """Place the samples from now on at ``rate_hz`` (the stamps' fitted rate), continuing the count."""
        if self._t_ref is not None:  # the next sample's predicted stamp stays where it was
            self._t_ref += self._next * (self.period - 1.0 / rate_hz)
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz

    def push(self, stamps: Any, x: Any) -> list[Run]:
        """Add samples (stamps must not go back: drop those first); return the runs placed so far."""
        t = np.asarray(stamps, dtype=float).ravel()
        v = np.asarray(x, dtype=float).ravel()
        if t.size:
            prev = np.concatenate([[self._last], t[:-1]]) if self._last is not None else t[:-1]
            self.counts.repeated += int(np.count_nonzero(t[-prev.size :] == prev)) if prev.size else 0
            self._last = float(t[-1])
            self._t = np.concatenate([self._t, t])
            self._x = np.concatenate([self._x, v])
        return self._place(final=False)

    def flush(self) -> list[Run]:
        """Place every sample held back for look-ahead (the end of the stream)."""
        return self._place(final=True)

    def place_all(self, stamps: Any) -> NDArray[np.int64]:
        """Clock index of every stamp of a whole record (for :func:`fit_rate`)."""
        t = np.asarray(stamps, dtype=float).ravel()
        runs = self.push(t, np.arange(t.size, dtype=float)) + self.flush()
        out = np.empty(t.size, dtype=np.int64)
        for r in runs:
            out[r.x.astype(np.int64)] = r.first + np.arange(r.x.size)
        return out

    def _place(self, final: bool) -> list[Run]:
        runs: list[Run] = []
        w = self.window
        while self._t.size and (final or self._t.size >= CHUNK + w - 1):
            if self._t_ref is None:  # a start, or after a jump: the count starts at this sample's stamp
                self._t_ref = float(self._t[0]) - self._next * self.period
                self._phase = 0.0
            # every held sample's lead over the count (before the phase) and its minimum over the look-ahead
            # window, min(lead[i:i + w]), computed once for what is held: the phase only shifts them (min(x - c) =
            # min(x) - c exactly, rounding being monotone), a hole or a jump computes them anew. A running minimum
            # (window_minima: log2(w) passes; scipy.ndimage's minimum_filter1d gives the same values, slower at these
            # windows and with scipy's import) replaced a sliding view per CHUNK, which cost w comparisons a sample
            m = self._t.size
            base = self._t - (self._t_ref + (self._next + np.arange(m)) * self.period)
            runmin = window_minima(np.concatenate([base, np.full(w - 1, np.inf)]), w)
            pos, hole = self._steps(runs, base, runmin, final)
            self._t, self._x = self._t[pos:], self._x[pos:]
            if not hole:
                break
        return runs

    def _steps(self, runs: list[Run], base: Array, runmin: Array, final: bool) -> tuple[int, bool]:
        """Place the held samples chunk by chunk; (samples placed, whether a hole ended it).

        The chunks without a hole are followed in one loop over two numbers each — the minimum and the maximum
        of the look-ahead minima, ``min(runmin − phase) = min(runmin) − phase`` exactly — and placed as one run
        of their steps, with the jitter of each step summed as the step-by-step loop sums it; the chunk with a
        hole, and the stream's last partial chunk, are placed sample by sample below.
        """
        m, w, half = base.size, self.window, 0.5 * self.period
        k_all = m // CHUNK if final else max(0, (m - w + 1) // CHUNK)
        k, phase, phases = 0, self._phase, []
        if k_all:
            r2 = runmin[: k_all * CHUNK].reshape(k_all, CHUNK)
            mins, maxs = r2.min(axis=1).tolist(), r2.max(axis=1).tolist()
            while k < k_all and not maxs[k] - phase > half:
                phases.append(phase)
                phase += mins[k] - phase  # the lower envelope, as the step-by-step loop follows it
                k += 1
        if k:
            ph = np.asarray(phases)
            low = np.minimum(np.asarray(mins[:k]) - ph, 0.0)
            jitter = (base[: k * CHUNK].reshape(k, CHUNK) - ph[:, None]) - low[:, None]
            c = self.counts
            for s in np.sum(jitter**2, axis=1).tolist():
                c.jitter_sum2 += s
            c.samples += k * CHUNK
            runs.append(Run(self._next, self._x[: k * CHUNK].copy(), float(self._t[0]), self._jump, k))
            self._jump = False
            self._next += k * CHUNK
            self._phase = phase
        pos = k * CHUNK
        while m - pos and (final or m - pos >= CHUNK + w - 1):
            n = min(CHUNK, m - pos)
            lead = base[pos : pos + n] - self._phase
            low_n = runmin[pos : pos + n] - self._phase
            over = np.flatnonzero(low_n > half)
            j = int(over[0]) if over.size else n
            if j:
                self._emit(runs, pos, j, lead[:j], low_n[:j])
            pos += j
            if over.size:
                self._hole(float(low_n[j]))
                return pos, True
        return pos, False

    def _emit(self, runs: list[Run], pos: int, j: int, lead: Array, low: Array) -> None:
        c = self.counts
        jitter = lead - min(float(low.min()), 0.0)
        c.samples += j
        c.jitter_sum2 += float(np.sum(jitter**2))
        runs.append(Run(self._next, self._x[pos : pos + j].copy(), float(self._t[pos]), self._jump))
        self._jump = False
        self._next += j
        self._phase += float(low.min())  # follow the lower envelope (drift of the stamps' clock, or its steps)

    def _hole(self, lead_s: float) -> None:
        c = self.counts
        if lead_s > self.max_gap_s:
            c.jumps += 1
            self._t_ref, self._jump = None, True
            return
        d = max(1, round(lead_s * self.rate_hz))
        c.dropouts += 1
        c.dropped += d
        self._next += d
