"""What a bag says of itself: its accelerometer topics, its stream description and whose data it holds.

Read once per bag by the offline analysis (:mod:`carbody_monitor.offline.analyze`), the synchronous
demodulation and the calibration: ``accel/stream_info`` (rate, block size, first-block time, identity) and
``custom_data`` (what the recorder or the dataset writer stored).
"""

from __future__ import annotations

import dataclasses

from carbody_monitor import contract
from carbody_monitor.bag.reader import Bag
from carbody_monitor.contract import BLOCK, DIAG, IMU, CustomKey
from carbody_monitor.model.config import vehicle_config_from_yaml
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.wire.diagnostics import StreamIdentity, StreamInfo, StreamInfoError
from carbody_monitor.wire.messages import decode_stream


def accel_topics(bag: Bag) -> dict[str, str]:
    """channel name → topic for every ``.../accel/<channel>`` topic of a known accelerometer type."""
    out = {}
    for name, t in bag.topics.items():
        ch = contract.channel_of(name)
        if ch is not None and t.msgtype in (BLOCK, IMU):
            out[ch] = name
    return out


def topic_of(bag: Bag, suffix: str, msgtype: str) -> str | None:
    """The first topic of ``bag`` ending in ``suffix`` with type ``msgtype``."""
    return next((n for n, t in bag.topics.items() if n.endswith(suffix) and t.msgtype == msgtype), None)


def stream_description(bag: Bag, warnings: list[str]) -> tuple[dict[str, StreamInfo], StreamIdentity | None]:
    """The bag's ``accel/stream_info`` (its first message): the channels and the identity, empty when absent."""
    topic = topic_of(bag, contract.STREAM_INFO_TOPIC, DIAG)
    if topic is None:
        return {}, None
    for m in bag.messages([topic]):
        try:
            return decode_stream(m.data)
        except StreamInfoError as exc:
            warnings.append(f"{topic}: unreadable stream description ({exc}); using custom_data")
        break
    return {}, None


def stream_info(bag: Bag, warnings: list[str]) -> dict[str, StreamInfo]:
    """The channels the bag's ``accel/stream_info`` describes, {} when it has none or it is unreadable."""
    return stream_description(bag, warnings)[0]


def bag_identity(
    bag: Bag, ident: StreamIdentity | None, warnings: list[str]
) -> tuple[StreamIdentity | None, VehicleConfig | None]:
    """What a bag says of whose data it holds: its identity and the vehicle configuration it carries.

    ``custom_data`` (what the recorder or the dataset writer stored) first, else the identity ``ident`` of the
    bag's ``accel/stream_info``; a configuration whose digest does not match is reported.
    """
    c = bag.custom_data
    text = c.get(CustomKey.VEHICLE_CONFIG) or (ident.vehicle_config if ident else "")
    items = tuple(i for i in c.get(CustomKey.ITEMS, "").split(",") if i)
    merged = StreamIdentity(
        c.get(CustomKey.CAR, "") or (ident.car_id if ident else ""),
        c.get(CustomKey.TRAIN, "") or (ident.train_id if ident else ""),
        c.get(CustomKey.VEHICLE_CAR, "") or (ident.vehicle_car if ident else ""),
        c.get(CustomKey.MONITORED, "") or (ident.monitored if ident else ""),
        items or (ident.items if ident else ()),
        c.get(CustomKey.VEHICLE_DIGEST, "") or (ident.vehicle_digest if ident else ""),
        text,
    )
    if merged == StreamIdentity():
        return None, None
    source = f"{bag.path} custom_data {CustomKey.VEHICLE_CONFIG}"
    try:
        vehicle = merged.vehicle(source) if text else None
    except StreamInfoError as exc:
        warnings.append(f"{exc}; using it anyway")
        vehicle = vehicle_config_from_yaml(text, source=source)
    if vehicle is not None and not merged.vehicle_car and merged.car_id in vehicle.cars:
        merged = dataclasses.replace(merged, vehicle_car=merged.car_id)  # bags of earlier versions: one key for both
    return merged, vehicle
