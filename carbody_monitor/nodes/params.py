"""Parameters of the recorder and player nodes (validated without rclpy)."""

from __future__ import annotations

import dataclasses

from carbody_monitor import contract
from carbody_monitor.schema import param
from carbody_monitor.settings import IdentityParams, StreamFallback, VehicleSelection


@dataclasses.dataclass(frozen=True)
class RecorderParams(StreamFallback, VehicleSelection, IdentityParams):
    """recorder_node settings (the vehicle, identity and rate fallback shared with the other nodes)."""

    output: str = param("", doc="bag folder to create ('' = rec_<node time>)")
    topics: tuple[str, ...] = param(
        default_factory=lambda: contract.RECORDED_TOPICS, doc="topics to record (relative: in the namespace)"
    )
    compression: str = param("none", choices=("none", "zstd"), doc="MCAP chunk compression")
    split_size_mb: float = param(0.0, unit="MB", ge=0, le=1e6, doc="start a new file above this size (0 = never)")
    split_duration_s: float = param(0.0, unit="s", ge=0, le=1e7, doc="start a new file after this long (0 = never)")
    flush_period_s: float = param(1.0, unit="s", gt=0, le=60, doc="close and flush chunks at least this often")
    discovery_period_s: float = param(1.0, unit="s", gt=0, le=60, doc="how often to look for new publishers")
    mode: str = param("continuous", choices=("continuous", "event"), doc="record everything, or events on a car")
    archive: str = param("archive", doc="event mode: the archive folder of the car's bags")
    pre_trigger_s: float = param(60.0, unit="s", ge=0, le=3600, doc="event mode: kept before a state change")
    post_trigger_s: float = param(60.0, unit="s", ge=0, le=3600, doc="event mode: kept after a state change")
    snapshot_period_s: float = param(
        86400.0, unit="s", ge=0, le=1e7, doc="event mode: one routine snapshot this often (0 = none)"
    )
    snapshot_duration_s: float = param(120.0, unit="s", gt=0, le=3600, doc="event mode: routine snapshot length")
    snapshot_speed_kmh: tuple[float, ...] = param(
        default_factory=lambda: (250.0, 320.0), unit="km/h", ge=0, le=600, min_items=2, max_items=2,
        doc="event mode: speed band of the routine snapshots",
    )
    quota_mb: float = param(2000.0, unit="MB", gt=0.5, le=1e7, doc="event mode: disk quota of the archive")
    trigger: str = param("analysis_node", doc="event mode: /diagnostics statuses whose name contains this trigger")
    operating_hours: float = param(
        0.0, unit="h", ge=0, le=1e6, doc="operating hours at start (event mode continues the archive's count)"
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
    start_delay_s: float = param(1.0, unit="s", ge=0, le=60, doc="wait for subscribers before playing")
