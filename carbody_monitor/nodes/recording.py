"""What the recorder writes beside the messages: a topic's offered QoS in rosbag2's form, the bag's identity.

No rclpy import: the QoS of a publisher comes in as rclpy gives it (an object with ``history``,
``reliability``, ... enum members and durations) and goes out as the bag layer's :class:`Qos`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from carbody_monitor import contract
from carbody_monitor.contract import CustomKey
from carbody_monitor.model.config import select_vehicle
from carbody_monitor.nodes.params import RecorderParams
from carbody_monitor.wire.diagnostics import Status, StreamIdentity, identity_of
from carbody_monitor.wire.messages import decode_diagnostics, decode_float64, decode_stream
from carbody_monitor.wire.qos import Qos


def event_inputs(
    topic: str, data: bytes, namespace: str, speed_topic: str
) -> tuple[list[tuple[str, str]], float | None]:
    """What a recorded message tells the event archive: the (name, level) of this car's statuses on /diagnostics
    (those of the node's ``namespace``), or the train's speed (m/s) on ``speed_topic``; garbage raises."""
    if topic == contract.DIAGNOSTICS_TOPIC:
        mine = namespace.strip("/") + "/"
        return [(st.name, st.level) for st in decode_diagnostics(data)[1]
                if namespace == "/" or st.name.startswith(mine)], None  # not another car's monitor
    return [], decode_float64(data) if topic == speed_topic else None


def stream_labels(p: RecorderParams, namespace: str, data: bytes) -> dict[str, str]:
    """The ``custom_data`` a stream's description (``accel/stream_info``, raw CDR) gives a bag: its sample rate,
    block size, format and identity (:func:`stream_custom_data`). A malformed one raises a CarbodyMonitorError."""
    info, identity = decode_stream(data)
    labels = stream_custom_data(p, namespace, identity) if identity is not None else {}
    if info:
        s = next(iter(info.values()))
        labels.update({
            CustomKey.SAMPLE_RATE_HZ: f"{s.sample_rate_hz:g}",
            CustomKey.BLOCK_SIZE: str(s.block_size),
            CustomKey.FORMAT: s.format,
            CustomKey.RATE_SOURCE: "stream_info",
        })
    return labels


def stream_custom_data(p: RecorderParams, namespace: str, identity: StreamIdentity | None) -> dict[str, str]:
    """The identity ``custom_data`` of a bag: what the stream declared, where the parameters leave it open.

    The parameters set explicitly (``vehicle_config``, ``car``, ``monitored``, ``car_id``, ``train_id``) win;
    else the stream's identity (``accel/stream_info``: the simulated or declared vehicle, verbatim); else the
    vehicle configuration's defaults; the car's identity is the node's namespace when nothing names it.
    """
    explicit = bool(p.vehicle_config or p.car or p.monitored)
    if identity is not None and identity.vehicle_config and not explicit:
        ident = identity
    else:
        declared = identity.vehicle() if identity is not None else None
        cfg = select_vehicle(p, declared, identity.vehicle_car if identity else None,
                             identity.monitored if identity else None)
        ident = identity_of(cfg)
    car_id = p.car_id or (identity.car_id if identity is not None else "") or namespace
    train_id = p.train_id or (identity.train_id if identity is not None else "")
    return dataclasses.replace(ident, car_id=car_id, train_id=train_id).custom_data()


def to_bag_qos(q: Any) -> Qos:
    def ns(d: Any) -> int:
        return int(d.nanoseconds) if d is not None and d.nanoseconds < 2**62 else 0

    return Qos(
        history=q.history.name.lower(),
        depth=int(q.depth),
        reliability=q.reliability.name.lower(),
        durability=q.durability.name.lower(),
        deadline_ns=ns(q.deadline),
        lifespan_ns=ns(q.lifespan),
        liveliness=q.liveliness.name.lower(),
        liveliness_lease_ns=ns(q.liveliness_lease_duration),
    )


def initial_custom_data(p: RecorderParams, namespace: str) -> dict[str, str]:
    """A new bag's ``custom_data`` before the stream describes itself (the parameters' labels)."""
    return {
        CustomKey.SAMPLE_RATE_HZ: f"{p.sample_rate_hz:g}",
        CustomKey.RATE_SOURCE: "parameter",
        CustomKey.RECORDED_BY: "recorder_node",
        **stream_custom_data(p, namespace, None),
        CustomKey.OPERATING_HOURS: f"{p.operating_hours:.4f}",
    }


def recorder_status(namespace: str, state: str, failure: str | None, path: str, counts: dict[str, int],
                    archive: dict[str, Any] | None) -> Status:
    """The recorder's ``<ns>/recorder_node: bag`` status: ERROR with the reason after a failure to write, else
    OK saying what it does in its lifecycle ``state`` (active, inactive, unconfigured) and how much."""
    level = contract.ERROR if failure is not None else contract.OK
    message = failure or (f"recording ({counts['messages']} messages)" if state == "active" else
                          f"not active (lifecycle state {state}): nothing recorded")
    values = {"path": path, **{k: str(counts[k]) for k in ("messages", "dropped", "inactive")}}
    if archive is not None:
        values.update({k: str(v) for k, v in archive.items()})
        values["bad_inputs"] = str(counts["bad_inputs"])
        if failure is None and state == "active":
            message = f"event mode: {values['alarm_bags']} alarm, {values['snapshot_bags']} snapshot bags, " \
                f"{values['archive_mb']} of {values['quota_mb']} MB" + (
                    f", recording {values['recording']}" if values["recording"] else "")
    name = f"{namespace}/recorder_node: bag" if namespace else "recorder_node: bag"
    return Status(name, level, message, f"{namespace}/bag" if namespace else "bag", values)
