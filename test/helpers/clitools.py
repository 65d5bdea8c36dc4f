"""Running the ``carbody-monitor`` command as a user would, in a subprocess."""

import subprocess
import sys


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "carbody_monitor.cli", *args], capture_output=True, text=True)
