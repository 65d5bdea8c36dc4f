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
