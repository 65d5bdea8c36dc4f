"""Stamped samples held until their rate is known: the stamps' own fit when no stream description comes.

A driver that publishes ``sensor_msgs/Imu`` per sample says nothing of its rate; the analysis node holds
its first ``rate_fit_s`` seconds (data time, by their stamps), fits the rate to them
(:func:`~carbody_monitor.analysis.timebase.fit_rate`) and only then builds its monitor, so the first PSD is on
the right grid. Nothing held is lost: :meth:`StampHold.release` gives it back in arrival order.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from carbody_monitor.analysis.timebase import RateError, RateFit, fit_rate


class StampHold:
    """Holds batches of stamped samples until ``fit_s`` seconds of one channel's stamps give a rate."""

    def __init__(self, fit_s: float) -> None:
        self.fit_s = fit_s
        self.done = False
        self.fit: RateFit | None = None
        self._held: list[tuple[str, Any, Any, float]] = []
        self._stamps: dict[str, list[Any]] = {}

    def add(self, channel: str, stamps: Any, x: Any, now: float) -> RateFit | None:
        """Hold a batch; the fitted rate once the channel's stamps span ``fit_s`` (None before)."""
        self._held.append((channel, stamps, x, now))
        got = self._stamps.setdefault(channel, [])
        got.append(np.asarray(stamps, dtype=float))
        span = float(got[-1][-1] - got[0][0]) if got[0].size and got[-1].size else 0.0
        if span < self.fit_s:
            return None
        try:
            self.fit = fit_rate(np.concatenate(got))
        except RateError:
            self._stamps[channel] = []  # stamps that give no rate: try the next window
            return None
        self.done = True
        return self.fit

    def release(self) -> list[tuple[str, Any, Any, float]]:
        """Everything held, in arrival order, once."""
        held, self._held = self._held, []
        self._stamps = {}
        return held
