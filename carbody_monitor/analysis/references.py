"""Time-indexed reference values (the vehicle speed, a rotor's tachometer frequency) looked up at data time.

The monitor analyses an epoch of data (:class:`~carbody_monitor.analysis.ingest.Snapshot`) when all its
channels have delivered it, which may be later than the references of that time arrived. So references are
kept with their times and read *at the epoch's time*, not as "the latest received": the same data gives the
same answer whenever it is analysed.
"""

from __future__ import annotations

import bisect
import collections
import itertools
import math
from typing import Any

import numpy as np


class TimedValues:
    """(time s, value) pairs in time order, the last ``keep_s`` of them; :meth:`at` the value valid at a time."""

    def __init__(self, keep_s: float = 300.0) -> None:
        self.keep_s = keep_s
        self._t: collections.deque[float] = collections.deque()
        self._v: collections.deque[float] = collections.deque()

    def add(self, t: float, value: float) -> None:
        """Add a value; one older than the newest is put in its place (references may arrive out of order)."""
        if self._t and t < self._t[-1]:
            i = bisect.bisect_right(self._t, t)
            self._t.insert(i, t)
            self._v.insert(i, value)
        else:
            self._t.append(t)
            self._v.append(value)
        while self._t and self._t[-1] - self._t[0] > self.keep_s:
            self._t.popleft()
            self._v.popleft()

    def extend(self, t: list[float], values: list[float]) -> None:
        """:meth:`add` of each pair; pairs in time order after the newest are appended at once."""
        if t and (not self._t or t[0] >= self._t[-1]) and all(a <= b for a, b in itertools.pairwise(t)):
            self._t.extend(t)
            self._v.extend(values)
            while self._t[-1] - self._t[0] > self.keep_s:  # what adding them one by one would have dropped
                self._t.popleft()
                self._v.popleft()
            return
        for a, v in zip(t, values, strict=True):
            self.add(a, v)

    @property
    def latest_time(self) -> float | None:
        return self._t[-1] if self._t else None

    def at(self, t: float, max_age_s: float, lead_s: float = 0.0) -> float | None:
        """The newest value with time ≤ ``t + lead_s``, if it is at most ``max_age_s`` older than ``t``."""
        i = bisect.bisect_right(self._t, t + lead_s)
        if i == 0:
            return None
        if t - self._t[i - 1] > max_age_s:
            return None
        return self._v[i - 1]


class SpeedInput:
    """The vehicle speed (m/s) as it arrives: every valid value at its data time (``values``, read at an epoch's
    time), and the latest one with the time it was received (its staleness, on the receiver's clock)."""

    def __init__(self) -> None:
        self.values = TimedValues()
        self.latest_mps: float | None = None
        self.received_s: float | None = None

    def add(self, speed_mps: float, t: float, now: float | None = None) -> None:
        """A speed valid at data time ``t`` received at ``now`` (default ``t``); negative or non-finite: ignored."""
        if math.isfinite(speed_mps) and speed_mps >= 0 and math.isfinite(t):
            self.latest_mps = float(speed_mps)
            self.received_s = now if now is not None else t
            self.values.add(t, float(speed_mps))

    def extend(self, speeds_mps: Any, t: Any) -> None:
        """:meth:`add` of each speed at its data time (in time order, each received then)."""
        v, ts = np.asarray(speeds_mps, dtype=np.float64), np.asarray(t, dtype=np.float64)
        if (ok := np.isfinite(v) & (v >= 0) & np.isfinite(ts)).any():
            self.values.extend(ts[ok].tolist(), v[ok].tolist())
            self.latest_mps, self.received_s = float(v[ok][-1]), float(ts[ok][-1])

    def stale(self, now: float, timeout_s: float) -> bool:
        """No speed received in the ``timeout_s`` before ``now``."""
        return self.received_s is None or now - self.received_s > timeout_s
