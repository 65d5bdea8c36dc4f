"""Sensor-channel health: what is wrong with the incoming data, counted and timed.

Problems are counted per kind; a channel is WARN while a problem happened within the last
``hold_s`` seconds (of the caller's clock), ERROR while it is flat (dead) or its samples are not
finite, STALE when no data came for ``stale_timeout_s``.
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
    "rate_mismatch": WARN,  # samples arrive faster/slower than the sample rate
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
    last_rx: float | None = None
    flat: bool = False
    received_samples: int = 0

    def report(self, kind: str, now: float, n: int = 1) -> None:
        self.counts[kind] += n
        self.last_time[kind] = now

    def received(self, now: float, n: int) -> None:
        self.last_rx = now
        self.received_samples += n

    def status(self, now: float) -> tuple[str, str]:
        """(level, message) of the channel at time ``now``."""
        if self.last_rx is None:
            return STALE, "no data received"
        if now - self.last_rx > self.stale_timeout_s:
            return STALE, f"no data for {now - self.last_rx:.1f} s (stalled sensor?)"
        active = [k for k, t in self.last_time.items() if now - t <= self.hold_s]
        if self.flat:
            active.append("flat")
        if not active:
            return OK, "ok"
        level = ERROR if any(PROBLEMS[k] == ERROR for k in active) else WARN
        parts = [
            f"{k} ({self.counts[k]})" if k != "flat" else "flat signal (dead sensor?)" for k in sorted(set(active))
        ]
        return level, ", ".join(parts)


def is_flat(x: Array, threshold: float) -> bool:
    """True when the block does not vary: its peak-to-peak range is below ``threshold`` (signal unit)."""
    return bool(x.size >= 8 and float(x.max() - x.min()) < threshold)


def is_clipped(x: Array, min_run: int = 3, min_fraction: float = 0.005) -> bool:
    """True when samples stick at the block's extreme value in runs (a saturated sensor).

    A healthy signal reaches its extreme once; a clipped one sits on it for several
    consecutive samples, repeatedly.
    """
    if x.size < 16:
        return False
    peak = float(np.max(np.abs(x)))
    if peak == 0 or not math.isfinite(peak):
        return False
    at = np.abs(x) >= peak * (1 - 1e-7)
    if np.count_nonzero(at) < max(min_run, int(min_fraction * x.size)):
        return False
    # longest run of consecutive samples at the extreme
    edges = np.diff(np.concatenate([[0], at.astype(np.int8), [0]]))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    return bool(runs.max() >= min_run)
