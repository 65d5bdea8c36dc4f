"""A topic's message rate judged as diagnostic_updater's ``FrequencyStatus`` judges it (no rclpy).

diagnostic_updater (ros/diagnostics, ``_update_functions.py``) keeps the event counts and times of the last
``window_size`` reports and says, at each report, *No events recorded.* (ERROR) when none came in the
window, *Frequency too low.* / *Frequency too high.* (WARN) outside ``[min·(1 − tolerance), max·(1 +
tolerance)]``, else *Desired frequency met*, with the values *Events in window*, *Events since startup*,
*Duration of window (s)*, *Actual frequency (Hz)* and *Target frequency (Hz)* (min = max) — the names and
messages tools and operators know. :class:`FrequencyCheck` is that rule on the clock the caller gives (the
node's ROS clock: simulated time when replaying with ``use_sim_time``). It judges the transport (are the
accelerometer messages arriving at the rate the stream describes?); no monitor decision depends on it.
"""

from __future__ import annotations

import dataclasses

from carbody_monitor.contract import ERROR, OK, WARN


@dataclasses.dataclass
class FrequencyCheck:
    """Events per second over the last ``window_size`` reports against ``target_hz`` ± ``tolerance``."""

    target_hz: float | None = None  #: messages per second the stream should give; None: not known yet
    tolerance: float = 0.1
    window_size: int = 5
    count: int = 0
    history: list[tuple[float, int]] = dataclasses.field(default_factory=list)  # (time s, count) per report

    def tick(self, n: int = 1) -> None:
        self.count += n

    def set_target(self, target_hz: float | None) -> None:
        """The messages per second to judge against; a new one (a stream described after the node started, or a
        rate off the last by more than the tolerance) restarts the window, so the seconds before the stream are
        not judged against it (diagnostic_updater's target is fixed when its window starts)."""
        old, self.target_hz = self.target_hz, target_hz
        if (old is None) != (target_hz is None) or (
                old is not None and target_hz is not None and (old <= 0 or abs(target_hz / old - 1) > self.tolerance)):
            self.history.clear()  # a fitted rate's last digits (a few ppm each report) go on with the window

    def report(self, now_s: float) -> tuple[str, str, dict[str, str]]:
        """(level, message, values) at ``now_s``; the report is the start of a later window."""
        t0, c0 = self.history[0] if self.history else (now_s, self.count)
        self.history.append((now_s, self.count))
        if len(self.history) > self.window_size:
            self.history.pop(0)
        events, window = self.count - c0, now_s - t0
        freq = events / window if window > 0 else 0.0
        values = {"Events in window": f"{events:d}", "Events since startup": f"{self.count:d}",
                  "Duration of window (s)": f"{window:f}", "Actual frequency (Hz)": f"{freq:f}"}
        if self.target_hz is None:
            return OK, "Target frequency not known yet (no stream description)", values
        values["Target frequency (Hz)"] = f"{self.target_hz:f}"
        values["Tolerance (relative)"] = f"{self.tolerance:g}"
        if window <= 0:
            return OK, "Window not filled yet", values
        if events == 0:
            return ERROR, "No events recorded.", values
        if freq < self.target_hz * (1 - self.tolerance):
            return WARN, "Frequency too low.", values
        if freq > self.target_hz * (1 + self.tolerance):
            return WARN, "Frequency too high.", values
        return OK, "Desired frequency met", values
