"""Sensor-channel health: what is wrong with the incoming data, counted and timed.

Problems are counted per kind; a channel is WARN while a problem happened within the last
``hold_s`` seconds (of the caller's clock), ERROR while it is flat (dead) or its samples are not
finite, STALE when no data came for ``stale_timeout_s``. Some kinds are only counted (level OK): what a real
driver's clock does without harming the analysis (a filled dropout, a repeated stamp).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.contract import ERROR, OK, STALE, WARN

Array = NDArray[np.float64]

#: Problem kinds and the level each raises.
PROBLEMS = {
    "nonfinite": ERROR,  # NaN/inf samples: the block is dropped
    "malformed": WARN,  # layout size not the data length, empty block: dropped
    "size_mismatch": WARN,  # block size other than the expected one: used
    "gap": WARN,  # missing sequence numbers or samples (counted): the PSD restarts
    "time_jump": WARN,  # stamps or sequence numbers jumping beyond MAX_GAP_S (counted as events): restarts
    "out_of_order": WARN,  # stamp or sequence number going back: dropped
    "rate_mismatch": WARN,  # samples arrive faster/slower than the sample rate, or their stamps say another rate
    "dropout": OK,  # samples missing for at most max_fill_s (counted in samples): filled by interpolation
    "repeated_stamp": OK,  # a stamp equal to the one before (a coarse clock): the sample is kept
    "clipped": WARN,  # samples stuck at the extreme value (saturated sensor)
    "flat": ERROR,  # no variation: a dead sensor
}


#: A hole longer than this (s) is no lost data but a clock or publisher reset: one time_jump, not a gap count.
MAX_GAP_S = 60.0


@dataclasses.dataclass
class ChannelHealth:
    """Counts and recent times of the problems of one channel."""

    hold_s: float = 10.0
    stale_timeout_s: float = 3.0
    counts: dict[str, int] = dataclasses.field(default_factory=lambda: dict.fromkeys(PROBLEMS, 0))
    last_time: dict[str, float] = dataclasses.field(default_factory=dict)
    notes: dict[str, str] = dataclasses.field(default_factory=dict)  # kind -> what was seen, latest
    last_rx: float | None = None
    flat: bool = False
    received_samples: int = 0

    def report(self, kind: str, now: float, n: int = 1) -> None:
        self.counts[kind] += n
        self.last_time[kind] = now

    def note(self, kind: str, text: str) -> None:
        """What the latest problem of ``kind`` was (shown in the status message)."""
        self.notes[kind] = text

    def received(self, now: float, n: int) -> None:
        self.last_rx = now
        self.received_samples += n

    def status(self, now: float) -> tuple[str, str]:
        """(level, message) of the channel at time ``now``."""
        if self.last_rx is None:
            return STALE, "no data received"
        if now - self.last_rx > self.stale_timeout_s:
            return STALE, f"no data for {now - self.last_rx:.1f} s (stalled sensor?)"
        active = [k for k, t in self.last_time.items() if now - t <= self.hold_s and PROBLEMS[k] != OK]
        if self.flat:
            active.append("flat")
        if not active:
            return OK, "ok"
        level = ERROR if any(PROBLEMS[k] == ERROR for k in active) else WARN
        parts = [
            "flat signal (dead sensor?)" if k == "flat"
            else f"{k} ({self.counts[k]}: {self.notes[k]})" if k in self.notes else f"{k} ({self.counts[k]})"
            for k in sorted(set(active))
        ]
        return level, ", ".join(parts)


Extremes = tuple[float, float]  #: (highest, lowest) sample of a block, when the caller has them already


def is_flat(x: Array, threshold: float, extremes: Extremes | None = None) -> bool:
    """True when the block does not vary: its peak-to-peak range is below ``threshold`` (signal unit)."""
    if x.size < 8:
        return False
    hi, lo = extremes if extremes is not None else (float(x.max()), float(x.min()))
    return hi - lo < threshold


def _longest_runs(x: Array) -> tuple[Array, Array]:
    """(value, length) of every run of equal consecutive samples."""
    starts = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))
    lengths = np.diff(np.concatenate([starts, [x.size]]))
    return x[starts], lengths


MIN_CLIP_RUN = 3  #: samples at an extreme in a row that count as a run
MIN_CLIP_FRACTION = 0.005  #: share of samples at the extremes below which a block is not clipped


def is_clipped(
    x: Array, min_run: int = MIN_CLIP_RUN, min_fraction: float = MIN_CLIP_FRACTION, extremes: Extremes | None = None
) -> bool:
    """True when samples stick at the block's highest or lowest value in runs (a saturated sensor).

    A healthy signal reaches its extremes once; a clipped one sits on them for several consecutive samples,
    repeatedly (two runs at least) — longer than it sits on any value in between (a quantised sensor, a
    phone's 0.014 m/s² steps, repeats every value it is quiet at, its extremes no more than the rest).
    Highest and lowest, not the largest magnitude: a sensor with gravity on its axis clips at one side only.
    ``extremes``: ``x``'s (max, min), when the caller has them.
    """
    if x.size < 16:
        return False
    hi, lo = extremes if extremes is not None else (float(np.max(x)), float(np.min(x)))
    if hi == lo or not (math.isfinite(hi) and math.isfinite(lo)):  # max/min carry any nan or inf
        return False
    # a healthy block reaches each extreme once: counted first, the runs looked for only when it does not
    if np.count_nonzero(x == hi) + np.count_nonzero(x == lo) < max(min_run, int(min_fraction * x.size)):
        return False
    at = (x >= hi) | (x <= lo)
    edges = np.diff(np.concatenate([[0], at.astype(np.int8), [0]]))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)  # runs at an extreme
    stuck = runs[runs >= min_run]
    values, lengths = _longest_runs(x)
    inside = (values < hi) & (values > lo)
    others = int(lengths[inside].max()) if np.any(inside) else 0
    # repeatedly (two runs at least: one slow crest of a quantised signal is flat for a few samples once)
    return bool(stuck.size >= 2 and int(stuck.max()) > 2 * others)
