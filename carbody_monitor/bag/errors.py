"""Errors of the bag layer."""

from __future__ import annotations

from carbody_monitor.errors import CarbodyMonitorError


class BagError(CarbodyMonitorError):
    """A path that is not a readable rosbag2 MCAP bag, or a bag that cannot be written."""
