"""onboard_set: the onboard set — ``analysis_node`` and ``recorder_node`` — in one process, as a car runs them.

The two nodes keep their own names, parameters (``/**/analysis_node`` and ``/**/recorder_node`` of one file,
``config/onboard.yaml``), lifecycles, services and ``/diagnostics`` statuses; they share one DDS participant and
one executor, and each accelerometer topic is received and taken once for both (their batched subscriptions are
one: :func:`carbody_monitor.nodes.adaptive.subscribe`). At 3 × 2048 Hz per-sample Imu that halves what rclpy and
DDS cost per message, the larger part of the set's CPU (``bench/bench_onboard.py``). The price is one failure
domain: a crash of either restarts both (the launch file respawns the process; the recorder rebuilds its
interrupted bag at start). ``launch/onboard.launch.py`` starts this by default (``one_process:=false``: two).

Each node's parameters are listed by its own ``--help`` (``analysis_node --help``, ``recorder_node --help``).
"""

from __future__ import annotations

import sys

from carbody_monitor.nodes.analysis_node import AnalysisNode
from carbody_monitor.nodes.binding import run_node
from carbody_monitor.nodes.recorder_node import RecorderNode
from carbody_monitor.nodes.recorder_node import close as close_recorder


def main(argv: list[str] | None = None) -> int:
    # the monitor first: its subscriptions exist at start, the recorder's (made as it discovers the topics) join them
    return run_node("onboard_set", __doc__, [AnalysisNode, RecorderNode], argv, closer=close_recorder)


if __name__ == "__main__":
    sys.exit(main())
