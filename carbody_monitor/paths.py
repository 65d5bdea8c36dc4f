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
#: ``config/`` beside the package, resolved once: the resolution is a system call per component of the path (21 µs
#: here), and the offline analysis looks up its three configuration files at every bag
BESIDE = Path(__file__).resolve().parents[1] / "config"


def config_dirs() -> list[Path]:
    """Candidate configuration folders, most specific first."""
    dirs = [BESIDE]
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
