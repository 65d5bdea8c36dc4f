"""Parameters of the recorder and player nodes (validated without rclpy)."""

from __future__ import annotations

import dataclasses

from carbody_monitor import contract
from carbody_monitor.schema import param


@dataclasses.dataclass(frozen=True)
class RecorderParams:
    """recorder_node settings."""

    output: str = param("", doc="bag folder to create ('' = rec_<node time>)")
    topics: tuple[str, ...] = param(
        default_factory=lambda: contract.RECORDED_TOPICS, doc="topics to record (relative: in the namespace)"
    )
    compression: str = param("none", choices=("none", "zstd"), doc="MCAP chunk compression")
    split_size_mb: float = param(0.0, unit="MB", ge=0, le=1e6, doc="start a new file above this size (0 = never)")
    split_duration_s: float = param(0.0, unit="s", ge=0, le=1e7, doc="start a new file after this long (0 = never)")
    flush_period_s: float = param(1.0, unit="s", gt=0, le=60, doc="close and flush chunks at least this often")
    sample_rate_hz: float = param(
        contract.SAMPLE_RATE_HZ,
        unit="Hz",
        gt=0,
        le=100000,
        doc="accelerometer rate stored in custom_data when the stream publishes no accel/stream_info",
    )
    vehicle_config: str = param("", doc="vehicle YAML stored in custom_data ('' = packaged)")
    discovery_period_s: float = param(1.0, unit="s", gt=0, le=60, doc="how often to look for new publishers")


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
