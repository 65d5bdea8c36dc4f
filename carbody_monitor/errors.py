"""Exception classes of carbody_monitor.

Every error a user can cause (a bad configuration, a bad bag, a bad argument) is a
:class:`CarbodyMonitorError`; its ``str()`` is one line that names the file, the field,
the value and the allowed range, so the CLI prints it as it is and exits with code 2.
"""

from __future__ import annotations


class CarbodyMonitorError(Exception):
    """Base class of every error raised for a user mistake."""


class ConfigError(CarbodyMonitorError, ValueError):
    """A configuration file or mapping is malformed or holds a value out of range."""


class ModelError(CarbodyMonitorError, ValueError):
    """A model was asked for something it cannot compute (e.g. an unknown output)."""


class StudyError(CarbodyMonitorError, ValueError):
    """An unknown study name or an impossible study set-up."""
