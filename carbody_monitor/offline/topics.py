"""Which topics of a bag the offline analysis reads, and the rate of stamped samples without a description.

- the accelerometer channels: the ``--topic ROLE=TOPIC[:AXIS]`` mapping (``topics`` parameter) when given,
  else every ``.../accel/<channel>`` topic (:func:`channel_topics`);
- the speed: ``--speed-topic`` (``std_msgs/Float64``, ``geometry_msgs/TwistStamped`` or ``nav_msgs/Odometry``),
  else ``.../vehicle/speed`` (:func:`speed_topic`);
- the rotor references: ``rotor/<item>`` of the car's items, or the machine file's ``rotor_topic`` /
  ``rotor_column`` (:func:`rotor_topics`);
- without ``accel/stream_info``, stamped samples (``sensor_msgs/Imu`` per sample, as a driver and
  ``ros2 bag record`` leave them) have their rate fitted to their stamps (:func:`stamped_rate`): a line of
  stamp against sample count, robust to jitter, repeated stamps and dropouts
  (:func:`~carbody_monitor.analysis.timebase.fit_rate`) — not the median interval, which a logger that
  stamps in whole milliseconds rounds (a 203.4 Hz washer reads 200 Hz).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from carbody_monitor import contract
from carbody_monitor.analysis.machine import MachineConfig
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.timebase import HEAD_SAMPLES, RateError, RateFit, fit_rate
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import Bag
from carbody_monitor.contract import BLOCK, FLOAT64, FLOAT64_ARRAY, IMU, SPEED_TYPES, TopicRole
from carbody_monitor.offline.bag_stream import accel_topics, topic_of
from carbody_monitor.wire.imu_cdr import decode_batch


def _listing(bag: Bag, types: Iterable[str]) -> str:
    wanted = set(types)
    names = [f"{n} ({t.msgtype})" for n, t in sorted(bag.topics.items()) if t.msgtype in wanted]
    return ", ".join(names) if names else "none"


def channel_topics(bag: Bag, p: AnalysisParams) -> dict[str, TopicRole]:
    """Role → the topic (and axis) it is read from; a one-line :class:`BagError` when none is usable."""
    mapping = contract.parse_topic_map(p.topics)
    if not mapping:
        found = {ch: TopicRole(ch, t) for ch, t in accel_topics(bag).items()}
        if not found:
            raise BagError(
                f"{bag.path}: no usable topic: no .../accel/<channel> topic of {BLOCK} or {IMU}; map a topic "
                f"with --topic ROLE=TOPIC[:AXIS] (accelerometer topics here: {_listing(bag, (BLOCK, IMU))})"
            )
        return found
    for role, tr in mapping.items():
        info = bag.topics.get(tr.topic)
        if info is None:
            raise BagError(
                f"{bag.path}: --topic {role}={tr.topic}: no such topic (accelerometer topics here: "
                f"{_listing(bag, (BLOCK, IMU))})"
            )
        if info.msgtype not in (BLOCK, IMU):
            raise BagError(f"{bag.path}: --topic {role}={tr.topic}: type {info.msgtype} (allowed: {BLOCK}, {IMU})")
        if info.msgtype == BLOCK and tr.axis != "z":
            raise BagError(f"{bag.path}: --topic {role}={tr.topic}:{tr.axis}: a block topic has one axis (no :AXIS)")
    return mapping


def speed_topic(bag: Bag, p: AnalysisParams) -> str | None:
    """The topic the speed is read from (None: none in the bag); a wrong ``speed_topic`` is a BagError."""
    if not p.speed_topic:
        return topic_of(bag, contract.SPEED_TOPIC, FLOAT64)
    info = bag.topics.get(p.speed_topic)
    if info is None:
        raise BagError(f"{bag.path}: --speed-topic {p.speed_topic}: no such topic "
                       f"(speed-like topics here: {_listing(bag, SPEED_TYPES)})")
    if info.msgtype not in SPEED_TYPES:
        raise BagError(f"{bag.path}: --speed-topic {p.speed_topic}: type {info.msgtype} "
                       f"(allowed: {', '.join(SPEED_TYPES)})")
    return p.speed_topic


def rotor_topics(bag: Bag, items: Iterable[str], machine: MachineConfig | None) -> dict[str, str]:
    """Topic → item of every speed reference in the bag: ``rotor/<item>`` for the car's items, the machine
    file's ``rotor_topic`` or imported ``rotor_column`` for its items (relative names match any namespace)."""
    types = (FLOAT64_ARRAY, FLOAT64)
    if machine is None:
        wanted = set(items)
        return {
            t: i for t, info in bag.topics.items()
            if (i := contract.item_of_rotor_topic(t)) in wanted and info.msgtype in types
        }
    out = {}
    for name, it in machine.items.items():
        ref = it.reference_topic
        if not ref:
            continue
        for t, info in bag.topics.items():
            if info.msgtype in types and (t == ref or t.endswith("/" + ref.lstrip("/"))):
                out[t] = name
    return out


def stamped_rate(bag: Bag, topic: str) -> RateFit:
    """The rate of a per-sample Imu topic fitted to its first ``HEAD_SAMPLES`` stamps (the whole of a short
    record; ``import`` fits a logger's clock the same way, so both ways in give one rate).

    Raises
    ------
    BagError
        When the stamps give no rate (too few, all equal, not increasing): "rate unknown" with what to give.
    """
    chunk: list[bytes] = []
    stamps: list[np.ndarray] = []
    for n, m in enumerate(bag.messages([topic]), start=1):
        chunk.append(m.data)
        if len(chunk) >= 4096:
            stamps.append(decode_batch(chunk)[0])
            chunk = []
        if n >= HEAD_SAMPLES:
            break
    if chunk:
        stamps.append(decode_batch(chunk)[0])
    t = np.concatenate(stamps) if stamps else np.empty(0)
    try:
        return fit_rate(t)
    except RateError as exc:
        raise BagError(
            f"{bag.path}: {topic}: rate unknown: the stamps give none ({exc}); give sample_rate_hz in --config"
        ) from None
