"""Parameters of the recorder and player nodes (validated without rclpy; defaults in config/*.yaml, generated
from these declarations by :mod:`carbody_monitor.nodes.param_files`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from carbody_monitor import contract
from carbody_monitor.onboard.events import EventSettings
from carbody_monitor.paths import config_path
from carbody_monitor.schema import load_node_params, param
from carbody_monitor.settings import IdentityParams, ManagedParams, StreamFallback, VehicleSelection


@dataclasses.dataclass(frozen=True)
class RecorderParams(ManagedParams, EventSettings, StreamFallback, VehicleSelection, IdentityParams):
    """recorder_node settings: its own, the event archive's (event mode) and those shared with the other nodes."""

    output: str = param("", doc="bag folder to create ('' = rec_<node time>)")
    topics: tuple[str, ...] = param(
        default_factory=lambda: contract.RECORDED_TOPICS, doc="topics to record (relative: in the namespace)"
    )
    split_size_mb: float = param(0.0, unit="MB", ge=0, le=1e6, doc="start a new file above this size (0 = never)")
    split_duration_s: float = param(0.0, unit="s", ge=0, le=1e7, doc="start a new file after this long (0 = never)")
    discovery_period_s: float = param(1.0, unit="s", gt=0, le=60, doc="how often to look for new publishers")
    mode: str = param("continuous", choices=("continuous", "event"), doc="record everything, or events on a car")
    archive: str = param("archive", doc="event mode: the archive folder of the car's bags")
    operating_hours: float = param(
        0.0, unit="h", ge=0, le=1e6, doc="operating hours at start (event mode continues the archive's count)"
    )
    executor: str = param(
        "batched", choices=("batched", "events", "single"),
        doc="rclpy's SingleThreadedExecutor with every topic's queue taken every 0.2 s (batched: no callback per "
            "message; with use_sim_time one per message, for the ROS time at arrival), one callback per message "
            "(single), or its EventsExecutor (C++ dispatch: no publication sequence numbers, the QoS kept as first "
            "matched)",
    )


@dataclasses.dataclass(frozen=True)
class PlayerParams:
    """player_node settings."""

    bag: str = param("", doc="bag folder or .mcap file to play")
    rate: float = param(1.0, unit="-", gt=0, le=1000, doc="playback speed factor")
    loop: bool = param(False, doc="start again at the end")
    topics: tuple[str, ...] = param(default_factory=tuple, doc="topics to play (empty = all)")
    exclude: tuple[str, ...] = param(default_factory=tuple, doc="topics not to play")
    prefix: str = param("", doc="namespace prefix, e.g. /car05 to replay as another car")
    clock: bool = param(False, doc="publish /clock with the bag time")
    start_delay_s: float = param(
        5.0, unit="s", ge=0, le=60, doc="wait at most this long for the graph's subscribers to match before playing"
    )


RECORDER, PLAYER = "recorder_node", "player_node"


def load_recorder_params(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> RecorderParams:
    """``config/recorder.yaml`` (or ``path``), section ``/**/recorder_node``, validated."""
    return load_node_params(RecorderParams, path or config_path("recorder.yaml"), RECORDER, overrides)


def load_player_params(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> PlayerParams:
    """``config/player.yaml`` (or ``path``), section ``/**/player_node``, validated."""
    return load_node_params(PlayerParams, path or config_path("player.yaml"), PLAYER, overrides)
