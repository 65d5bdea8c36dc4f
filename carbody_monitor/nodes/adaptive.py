"""Subscriptions whose QoS follows what their publishers offer, as ``ros2 bag record`` adapts to its offers.

A node that subscribes before any publisher exists (the monitor at start-up, a recorder started first) cannot
know whether its publishers will be reliable (our simulator, most nodes) or best effort (sensor drivers, the
sensor-data profile). A best-effort subscription matches both, but drops messages under load even when the
publisher would resend them; a reliable one matches no best-effort publisher. :class:`AdaptiveSubscription`
starts with the profile the wire contract expects (reliable for blocks, speed and references, best effort for
per-sample Imu) and, once its topic's publisher is known, remakes itself with what that publisher offers
(reliable when it offers it, transient-local when it latches): the new subscription is created first, the old
one destroyed only once the new one has matched, and the copies both deliver meanwhile are dropped by their
publication sequence number (each number passes once). With several publishers (whose sequence numbers
interleave) it keeps its profile rather than risk a duplicate.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from carbody_monitor import contract


def offered_profile(infos: list[Any], depth: int) -> QoSProfile:
    """The strongest profile every publisher offers (reliable, transient-local only when all offer it)."""
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def contract_profile(msgtype: str, latched: bool, depth: int, adapts: bool = True) -> QoSProfile:
    """Before any publisher is known, the profile the wire contract expects (remade with the offer once the
    publisher shows): best effort for per-sample Imu (sensor drivers), transient-local for a latched topic (the
    stream description), reliable for the rest — and best effort for every topic of a subscription that cannot
    be remade later (``adapts`` False: an executor passing no message info), since it matches every offer."""
    best_effort = msgtype == contract.IMU or not adapts
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class AdaptiveSubscription:
    """A subscription of ``node`` to ``topic`` whose QoS adapts to its publishers (see the module doc).

    ``callback(msg, info)`` receives the message (raw bytes with ``raw``) and the message info, once per
    message; with ``with_info=False`` (an executor that passes no message info, rclpy's events executor)
    ``callback(msg, {})`` and no duplicate can be told, so the profile is kept — unless ``repeats_harmless`` (a
    latest-value topic like the speed, where a copy delivered twice changes nothing). Call :meth:`adapt` now and then
    (a timer): it upgrades the profile when the offers allow it.
    """

    def __init__(
        self, node: Node, msg_type: Any, topic: str, callback: Callable[[Any, dict[str, Any]], None],
        depth: int = 1000, raw: bool = False, initial: QoSProfile | None = None, with_info: bool = True,
        repeats_harmless: bool = False,
    ) -> None:
        self.node, self.msg_type, self.topic, self.callback = node, msg_type, topic, callback
        self.depth, self.raw, self.with_info = depth, raw, with_info
        self.repeats_harmless = repeats_harmless  # a latest-value topic (speed): a copy during a switch changes nothing
        self.old: Any = None  # during a switch: the subscription being replaced, until the new one matched
        self.seen: set[int] | None = None  # during a switch: the sequence numbers delivered (each passes once)
        self.closing = False  # the old one is gone: one more period of dropping its late copies
        self.received = 0  # messages delivered to the callback (each once), for the topic's rate status
        self.errors = 0  # messages whose callback raised (logged, the node keeps running)
        self.qos = initial or offered_profile(node.get_publishers_info_by_topic(topic), depth)
        self.sub = self._make(self.qos)

    def _make(self, qos: QoSProfile) -> Any:
        # rclpy passes the message info only to a callback that cannot be called with the message alone
        cb: Any = self._on if self.with_info else self._on_message
        return self.node.create_subscription(self.msg_type, self.topic, cb, qos, raw=self.raw)

    def _on_message(self, msg: Any) -> None:
        self.received += 1
        self._deliver(msg, {})

    def _deliver(self, msg: Any, info: dict[str, Any]) -> None:
        try:
            self.callback(msg, info)
        except Exception as exc:  # a fault of ours must not stop the node (rclpy's events executor dies of one)
            self.errors += 1
            self.node.get_logger().error(f"{self.topic}: a message was not handled ({type(exc).__name__}: {exc})",
                                         throttle_duration_sec=10.0)

    def _on(self, msg: Any, info: Any) -> None:
        seq = info.get("publication_sequence_number") if isinstance(info, dict) else None
        if self.seen is not None and seq is not None:
            if seq in self.seen:
                return  # the other subscription of the switch delivered this one already
            self.seen.add(seq)
        self.received += 1
        self._deliver(msg, info if isinstance(info, dict) else {})

    def adapt(self) -> bool:
        """Remake the subscription with the profile its publisher offers; True when it started to."""
        if self.old is not None:  # a switch under way: the old one goes once the new one has matched
            if self.sub.get_publisher_count() >= 1:
                self.node.destroy_subscription(self.old)
                self.old, self.closing = None, True
            return False
        if self.closing:  # a period after the old one went: its last copies have been dropped
            self.seen, self.closing = None, False
            return False
        infos = self.node.get_publishers_info_by_topic(self.topic)
        if len(infos) != 1 or not (self.with_info or self.repeats_harmless):
            return False
        want = offered_profile(infos, self.depth)
        if want.reliability == self.qos.reliability and want.durability == self.qos.durability:
            return False
        self.seen = set()
        self.old, self.sub, self.qos = self.sub, self._make(want), want
        return True
