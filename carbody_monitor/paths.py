"""Where the packaged configuration files are found.

In a source checkout (``pip install -e``) they are in ``config/`` beside the package; in an
ament or pip install they are in ``<prefix>/share/carbody_monitor/config``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from carbody_monitor.errors import ConfigError

PACKAGE = "carbody_monitor"


def config_dirs() -> list[Path]:
    """Candidate configuration folders, most specific first."""
    dirs = [Path(__file__).resolve().parents[1] / "config"]
    prefixes = [sys.prefix] + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs += [Path(p) / "share" / PACKAGE / "config" for p in prefixes]
    return dirs


def config_path(name: str) -> Path:
    """The packaged configuration file ``name`` (e.g. ``vehicle.yaml``)."""
    for d in config_dirs():
        cand = d / name
        if cand.is_file():
            return cand
    searched = ", ".join(str(d) for d in config_dirs())
    raise ConfigError(f"{name}: packaged configuration file not found (searched {searched})")
