"""Node processes of the demo, started as a launch file would start them (launch is not needed)."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

#: The demo's nodes: (name, Python module of the executable). launch/demo.launch.py starts the same ones.
NODES = {
    "analysis_node": "carbody_monitor.nodes.analysis_node",
    "recorder_node": "carbody_monitor.nodes.recorder_node",
    "sim_node": "sim_node.node",
}


class Proc:
    """A node process with its log file."""

    def __init__(self, name: str, params: dict[str, Any], log_dir: Path, params_file: Path | None = None) -> None:
        self.name = name
        cmd = [sys.executable, "-m", NODES[name], "--ros-args"]
        if params_file is not None:
            cmd += ["--params-file", str(params_file)]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={v}"]
        self.log = open(log_dir / f"{name}.log", "w")  # noqa: SIM115 - closed in stop()
        self.p = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    def stop(self, timeout: float = 15.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.log.close()
        return int(self.p.returncode or 0)
