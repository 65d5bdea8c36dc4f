"""What every command of ``carbody-monitor`` shares: the one-line parser, JSON output, bounded arguments."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import Any, NoReturn

from carbody_monitor.cli.args import number

DURATION = number(0, 86400, lo_open=True)  # simulated seconds: up to a day
MAX_JOBS = max(1, min(64, 4 * (os.cpu_count() or 1)))


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def print_json(doc: Any) -> None:
    """Print one JSON document on stdout (NaN and inf as null)."""
    sys.stdout.write(json.dumps(_json_safe(doc), indent=2) + "\n")


def warn(text: str) -> None:
    print(f"carbody-monitor: warning: {text}", file=sys.stderr)


def error(text: str) -> None:
    print(f"carbody-monitor: error: {text}", file=sys.stderr)


def floats(text: str) -> tuple[float, ...]:
    """A comma-separated list of speeds, km/h (``--speeds 200,300,350``)."""
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None
    if not vals or len(vals) > 20 or any(not (0 < v <= 600) for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r} (allowed: 1 to 20 speeds, 0 < v <= 600 km/h)")
    return vals
