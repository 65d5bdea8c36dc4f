"""Errors of the wire room: messages that do not decode, types that are not known."""

from __future__ import annotations

from carbody_monitor.errors import CarbodyMonitorError


class WireError(CarbodyMonitorError):
    """Base of the wire room's errors."""


class DecodeError(WireError, ValueError):
    """Bytes that are not the message they should be (a malformed CDR, an unusable description)."""


class UnknownTypeError(WireError):
    """A message type that is not in the ROS 2 Jazzy type store (and no definition came with it)."""
