"""The wire contract: topic names, channel roles, message types, keys, status levels and defaults.

Every node, the bag layer, the CLI and the tests take these names from here; nothing else spells
a topic or a key. Topic names are relative (a car is a namespace, ``-r __ns:=/car05``) except
``/diagnostics`` and ``/clock``, which ROS fixes globally. Units are SI on the wire (REP 103); a
key carries its unit where it is not SI (``unbalance_gm``, ``speed_kmh``).

This module imports nothing but the standard library, so that the numerical core, the bag layer
and the ROS layer can all depend on it.
"""

from __future__ import annotations

import dataclasses
import math

# ---------------------------------------------------------------- channels (sensor roles)
FLOOR = "floor"  #: car-body floor above the monitored item (x = x_e)
CENTER = "center"  #: car-body floor at the centre (x = 0)
EQUIPMENT = "equipment"  #: on the monitored rotating item
CHANNELS = (FLOOR, CENTER, EQUIPMENT)
#: Sensors an item's 1x line is read on, best evidence first (the equipment sensor sees its own item only).
ITEM_SENSORS = (EQUIPMENT, FLOOR)

# ---------------------------------------------------------------- topics
ACCEL_NS = "accel"
SPEED_TOPIC = "vehicle/speed"
TRUTH_TOPIC = "sim/truth"
STREAM_INFO_TOPIC = "accel/stream_info"
DIAGNOSTICS_TOPIC = "/diagnostics"
CLOCK_TOPIC = "/clock"


def accel_topic(channel: str) -> str:
    """``accel/<channel>``: the accelerometer topic of a channel (relative)."""
    return f"{ACCEL_NS}/{channel}"


ROTOR_NS = "rotor"


def rotor_topic(item: str) -> str:
    """``rotor/<item>``: the item's tachometer reference (relative).

    A ``std_msgs/Float64MultiArray`` (:data:`FLOAT64_ARRAY`) per accelerometer block:
    ``[t_s, f_hz, angle_rad]``, the time of the block's first sample (s, the stream's clock), the rotor
    frequency and the rotor's angle at that time (0 at the once-per-rev mark). A real tachometer's pulses
    become this through a small bridge.
    """
    return f"{ROTOR_NS}/{item}"


def item_of_rotor_topic(topic: str) -> str | None:
    """The item of a ``[/ns]/rotor/<item>`` topic, None for any other."""
    parts = topic.strip("/").split("/")
    return parts[-1] if len(parts) >= 2 and parts[-2] == ROTOR_NS else None


def psd_topic(channel: str) -> str:
    """``psd/<channel>``: the averaged PSD the analysis node publishes (relative)."""
    return f"psd/{channel}"


def channel_of(topic: str) -> str | None:
    """The channel of a ``[/ns]/accel/<channel>`` topic, None for any other topic."""
    parts = topic.strip("/").split("/")
    if len(parts) >= 2 and parts[-2] == ACCEL_NS and parts[-1] != STREAM_INFO_TOPIC.rsplit("/", 1)[1]:
        return parts[-1]
    return None


AXES = ("x", "y", "z")  #: sensor_msgs/Imu linear_acceleration components


@dataclasses.dataclass(frozen=True)
class TopicRole:
    """A channel read from a topic of any name: ``ROLE=TOPIC[:AXIS]`` (``floor=/imu_floor/data:z``).

    The role is one of :data:`CHANNELS`; the axis the ``sensor_msgs/Imu`` linear_acceleration component
    (default ``z``, vertical in REP 103's body frame; ignored for block topics).
    """

    role: str
    topic: str
    axis: str = "z"


def parse_topic_role(text: str) -> TopicRole:
    """``ROLE=TOPIC[:AXIS]`` → :class:`TopicRole`; ValueError naming the entry and what is allowed."""
    role, sep, rest = text.partition("=")
    role = role.strip()
    if not sep or not rest.strip():
        raise ValueError(f"topic mapping {text!r}: expected ROLE=TOPIC[:AXIS], e.g. floor=/imu/data:z")
    if role not in CHANNELS:
        raise ValueError(f"topic mapping {text!r}: role {role!r} (allowed: {', '.join(CHANNELS)})")
    topic, _, axis = rest.strip().partition(":")
    axis = axis.strip() or "z"
    if axis not in AXES:
        raise ValueError(f"topic mapping {text!r}: axis {axis!r} (allowed: {', '.join(AXES)})")
    if not topic or any(c.isspace() for c in topic):
        raise ValueError(f"topic mapping {text!r}: topic {topic!r} is not a topic name")
    return TopicRole(role, topic, axis)


def parse_topic_map(entries: tuple[str, ...] | list[str]) -> dict[str, TopicRole]:
    """Role → :class:`TopicRole` of every entry; a role given twice is a ValueError."""
    out: dict[str, TopicRole] = {}
    for e in entries:
        tr = parse_topic_role(e)
        if tr.role in out:
            raise ValueError(f"topic mapping {e!r}: role {tr.role!r} is mapped twice")
        out[tr.role] = tr
    return out


def frame_id(channel: str, prefix: str = "") -> str:
    """Sensor frame of a channel, e.g. ``car05/floor_accel``."""
    return f"{prefix}{channel}_accel"


#: Topics the recorder records by default.
RECORDED_TOPICS = (
    *(accel_topic(c) for c in CHANNELS),
    STREAM_INFO_TOPIC,
    SPEED_TOPIC,
    DIAGNOSTICS_TOPIC,
    TRUTH_TOPIC,
    f"{ROTOR_NS}/*",  # every item's tachometer reference
)

# ---------------------------------------------------------------- message types
BLOCK = "std_msgs/msg/Float32MultiArray"
IMU = "sensor_msgs/msg/Imu"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"  #: the rotor reference
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"  #: a speed source: |twist.linear|
ODOMETRY = "nav_msgs/msg/Odometry"  #: a speed source: |twist.twist.linear|
SPEED_TYPES = (FLOAT64, TWIST_STAMPED, ODOMETRY)
DIAG = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK = "rosgraph_msgs/msg/Clock"
SAMPLES_LABEL = "samples"  #: the one dimension of a block
FREQUENCY_LABEL = "frequency"  #: the one dimension of a PSD message

FORMATS = ("block", "imu")

# ---------------------------------------------------------------- status levels (diagnostic_msgs)
OK, WARN, ERROR, STALE = "OK", "WARN", "ERROR", "STALE"
LEVEL_BYTES = {OK: 0, WARN: 1, ERROR: 2, STALE: 3}
LEVEL_NAMES = {v: k for k, v in LEVEL_BYTES.items()}
SEVERITY = {OK: 0, WARN: 1, ERROR: 2, STALE: 3}


def worst(*levels: str) -> str:
    """The most severe of some status levels (STALE above ERROR, as diagnostic_aggregator ranks it)."""
    return max(levels, key=lambda s: SEVERITY[s], default=OK)


# ---------------------------------------------------------------- diagnostic status names
CHANNEL_STATUS = "accel/"  #: + channel
FREQUENCY_STATUS = " frequency"  #: after CHANNEL_STATUS + channel: the topic's message rate (FrequencyStatus)
ITEM_STATUS = "equipment/"  #: + item
MOUNT_STATUS = "/mount"  #: after ITEM_STATUS + item: the item's mount
SPEED_STATUS = "vehicle/speed"
MODEL_STATUS = "vehicle/model"  #: the vehicle model the data are judged with, and the stream's time base
TRUTH_STATUS = "sim/truth/"  #: + item


# ---------------------------------------------------------------- keys
class TruthKey:
    """Keys of a ``sim/truth`` status (one per item)."""

    UNBALANCE_GM = "unbalance_gm"
    ROTOR_HZ = "rotor_hz"
    SPEED_KMH = "speed_kmh"
    SIM_TIME_S = "sim_time_s"
    MONITORED = "monitored"


class StreamKey:
    """Keys of an ``accel/stream_info`` status (one per channel; the status name is ``accel/<channel>``)."""

    SAMPLE_RATE_HZ = "sample_rate_hz"
    BLOCK_SIZE = "block_size"
    FORMAT = "format"
    START_TIME_NS = "start_time_ns"  #: time of the first sample of the block with publication sequence 1
    FIRST_SEQUENCE = "first_sequence"  #: publication sequence number of the first block (1 for DDS)
    FRAME_ID = "frame_id"
    GRAVITY_MS2 = "gravity_ms2"  #: added to imu z, m/s²


#: Name of the ``accel/stream_info`` status that says whose stream it is (beside the ``accel/<channel>`` ones).
IDENTITY_STATUS = "identity"


class IdentityKey:
    """Keys of the ``identity`` status of ``accel/stream_info``: whose data these are, judged on which model."""

    CAR_ID = "car_id"  #: the car's identity (fleet number, namespace)
    TRAIN_ID = "train_id"
    VEHICLE_CAR = "vehicle_car"  #: the car of the vehicle configuration the data come from
    MONITORED = "monitored"  #: the item carrying the equipment sensor
    ITEMS = "items"  #: comma-separated equipment fitted to that car
    VEHICLE_DIGEST = "vehicle_digest"  #: sha256 (16 hex digits) of the vehicle configuration's YAML
    VEHICLE_CONFIG = "vehicle_config"  #: the vehicle configuration itself (YAML)


class ItemKey:
    """Values of an item's state: the same names on ``/diagnostics``, in ``analyze``'s JSON and the fleet store."""

    STATUS = "status"  #: the state (OK, WARN, ERROR, STALE)
    CONFIRMED = "confirmed"  #: the state is what the evidence supports, held long enough
    EVIDENCE = "evidence_status"  #: the state the latest evidence supports
    PENDING = "pending"  #: what is still needed to confirm it
    FREQUENCY_HZ = "frequency_hz"
    SENSOR = "sensor"  #: the sensor the item is judged on
    UNBALANCE_GM = "unbalance_gm"
    UNBALANCE_STD_GM = "unbalance_std_gm"
    UNBALANCE_BOUND_GM = "unbalance_bound_gm"  #: upper bound when no sensor detects the line
    FIRST_WARN_S = "first_warn_s"  #: data time from the stream start
    FIRST_ERROR_S = "first_error_s"
    DATA_TIME_S = "data_time_s"
    STREAM_START_NS = "stream_start_ns"


class ChannelKey:
    """Values of an accelerometer channel's state, the same on ``/diagnostics`` and in the JSON."""

    STATUS = "status"
    WEIGHTED_RMS = "weighted_rms_ms2"  #: ISO 2631-1 Wk-weighted RMS
    VELOCITY_RMS = "velocity_rms_mm_s"  #: 10-1000 Hz
    ZONE = "iso10816_zone"
    SEGMENTS = "segments"


class CustomKey:
    """Keys of a bag's ``custom_data`` (metadata.yaml and the MCAP metadata record)."""

    SAMPLE_RATE_HZ = "carbody_monitor.sample_rate_hz"
    FORMAT = "carbody_monitor.format"
    BLOCK_SIZE = "carbody_monitor.block_size"
    SCENARIO = "carbody_monitor.scenario"
    SEED = "carbody_monitor.seed"
    MONITORED = "carbody_monitor.monitored"
    VEHICLE_CONFIG = "carbody_monitor.vehicle_config"
    RECORDED_BY = "carbody_monitor.recorded_by"
    RATE_SOURCE = "carbody_monitor.sample_rate_source"  #: "stream_info" or "parameter"
    CHUNK_COMPRESSION = "carbody_monitor.chunk_compression"
    CAR = "carbody_monitor.car"  #: the car's identity (e.g. its namespace or fleet number)
    TRAIN = "carbody_monitor.train"
    VEHICLE_CAR = "carbody_monitor.vehicle_car"  #: the car of the vehicle configuration (its model, not its identity)
    VEHICLE_DIGEST = "carbody_monitor.vehicle_digest"  #: digest of the vehicle configuration the stream declared
    ITEMS = "carbody_monitor.items"  #: comma-separated monitored equipment
    OPERATING_HOURS = "carbody_monitor.operating_hours"  #: h, at the bag's start
    EVENT_KIND = "carbody_monitor.event_kind"  #: alarm, snapshot or continuous
    EVENT_TRIGGERS = "carbody_monitor.event_triggers"
    EVENT_WINDOW = "carbody_monitor.event_window"  #: "start end" in s of message time


# ---------------------------------------------------------------- defaults and constants
SAMPLE_RATE_HZ = 2048.0  #: accelerometer sample rate, Hz
BLOCK_SIZE = 2048  #: samples per block message (1 s at 2048 Hz: stored as few messages as a second allows)
SPEED_RATE_HZ = 10.0  #: vehicle/speed rate, Hz
TRUTH_RATE_HZ = 1.0  #: sim/truth rate, Hz
STREAM_INFO_PERIOD_S = 1.0  #: stream_info is republished this often (and latched)
GRAVITY_MS2 = 9.80665  #: standard gravity (ISO 80000-3), what an accelerometer's z reads at rest
KMH = 1 / 3.6  #: 1 km/h in m/s
GM_TO_KGM = 1e-3  #: 1 g·m in kg·m


def kmh(speed_mps: float) -> float:
    """m/s → km/h."""
    return speed_mps / KMH


def split_time(t_s: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds, nanoseconds rounded and never 1e9 (builtin_interfaces/Time)."""
    sec = math.floor(t_s)
    ns = round((t_s - sec) * 1e9)
    if ns >= 1_000_000_000:
        sec, ns = sec + 1, ns - 1_000_000_000
    return int(sec), int(ns)
