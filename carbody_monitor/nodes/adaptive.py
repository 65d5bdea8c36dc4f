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

With ``batched`` the executor never takes the subscription's messages (its callback group lets no executor run
it): :meth:`AdaptiveSubscription.take` empties its queue, a timer calling it every :data:`TAKE_PERIOD_S`. That is
for the drivers' per-sample Imu: one executor callback per message costs rclpy ~19 µs of dispatch even on its
events executor (the default one also rebuilds its wait set in Python each time), which at 6,144 messages a
second is more than the DDS reception itself: 21 % of a core against 9 % for a process that only takes. A take
from C++ returns the message and its info, so the sequence numbers, the QoS switch and the receive times stay
as they are with callbacks.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from carbody_monitor import contract
from carbody_monitor.nodes.binding import HELD_SIGNALS

#: a batch callback: each take's messages (raw bytes or messages) with their message info, in their order
BatchCallback = Callable[[list[tuple[Any, dict[str, Any]]]], None]
TAKE_PERIOD_S = 0.2  #: steady-clock period of the takes of batched subscriptions (queues hold seconds)
BATCHED_DEPTH = 10_000  #: queue depth of a batched subscription: ~5 s of a 2 kHz sensor, so a late take loses none


class NotByExecutor(CallbackGroup):
    """A callback group no executor may run: its subscriptions are emptied by :meth:`AdaptiveSubscription.take`.

    rclpy's default executors leave such entities out of their wait sets (``Executor.can_execute``); its events
    executor ignores callback groups, so batched subscriptions run only on the default ones.
    """

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        return None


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
        repeats_harmless: bool = False, batched: bool = False, on_batch: BatchCallback | None = None,
    ) -> None:
        self.node, self.msg_type, self.topic = node, msg_type, topic
        # each node's callback and batch callback (a batched subscription may be shared in the process: subscribe)
        self.callbacks: list[tuple[Node, Callable[[Any, dict[str, Any]], None], BatchCallback | None]] = [
            (node, callback, on_batch)]
        self.depth, self.raw, self.with_info = max(depth, BATCHED_DEPTH) if batched else depth, raw, with_info
        self.batched = batched  # taken by take(), not by the executor (one take per period, not a callback each)
        self.repeats_harmless = repeats_harmless  # a latest-value topic (speed): a copy during a switch changes nothing
        self.old: Any = None  # during a switch: the subscription being replaced, until the new one matched
        self.seen: set[int] | None = None  # during a switch: the sequence numbers delivered (each passes once)
        self.closing = False  # the old one is gone: one more period of dropping its late copies
        self.received = 0  # messages delivered to the callback (each once), for the topic's rate status
        self.errors = 0  # messages whose callback raised (logged, the node keeps running)
        if initial is not None and batched:
            initial = QoSProfile(history=initial.history, depth=self.depth, reliability=initial.reliability,
                                 durability=initial.durability)
        self.qos = initial or offered_profile(node.get_publishers_info_by_topic(topic), self.depth)
        self.sub = self._make(self.qos)

    def _make(self, qos: QoSProfile) -> Any:
        # rclpy passes the message info only to a callback that cannot be called with the message alone
        cb: Any = self._on if self.with_info else self._on_message
        group = NotByExecutor() if self.batched else None
        return self.node.create_subscription(self.msg_type, self.topic, cb, qos, raw=self.raw, callback_group=group)

    def take(self) -> int:
        """Batched: deliver every message queued (the replaced subscription's first, during a switch) to each
        node, as one batch where it gave a batch callback; how many. One served by the executor is left to it (0).

        SIGINT and SIGTERM wait for the end of the batch, not each of its bag writes (nodes/binding.py).
        """
        if not self.batched:
            return 0
        with HELD_SIGNALS:
            got: list[tuple[Any, dict[str, Any]]] = []
            for sub in (self.old, self.sub):
                if sub is not None:
                    with sub.handle:  # as rclpy's executor takes: the handle is not destroyed meanwhile
                        while (one := sub.handle.take_message(sub.msg_type, self.raw)) is not None:
                            got.append(one)
            if self.seen is not None:  # a switch: each publication sequence number passes once
                got = [m for m in got if self._first(m[1])]
            self.received += len(got)
            for node, callback, on_batch in self.callbacks if got else ():
                if on_batch is not None:
                    self._call(node, on_batch, got)
                else:
                    for msg, info in got:
                        self._call(node, callback, msg, info)
        return len(got)

    def _first(self, info: dict[str, Any]) -> bool:
        seq = info.get("publication_sequence_number")
        if self.seen is None or seq is None:
            return True
        if seq in self.seen:
            return False
        self.seen.add(seq)
        return True

    def _on_message(self, msg: Any) -> None:
        self.received += 1
        self._deliver(msg, {})

    def _deliver(self, msg: Any, info: dict[str, Any]) -> None:
        for node, callback, _ in self.callbacks:
            self._call(node, callback, msg, info)

    def _call(self, node: Node, fn: Callable[..., None], *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # a fault of ours must not stop the node (rclpy's events executor dies of one)
            self.errors += 1
            node.get_logger().error(f"{self.topic}: a message was not handled ({type(exc).__name__}: {exc})",
                                    throttle_duration_sec=10.0)

    def _on(self, msg: Any, info: Any) -> None:
        info = info if isinstance(info, dict) else {}
        if not self._first(info):
            return  # the other subscription of the switch delivered this one already
        self.received += 1
        self._deliver(msg, info)

    def adapt(self) -> bool:
        """Remake the subscription with the profile its publisher offers; True when it started to."""
        if self.old is not None:  # a switch under way: the old one goes once the new one has matched
            if self.sub.get_publisher_count() >= 1:
                self.take()  # batched: what only the old one holds is delivered before it goes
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


#: the batched subscriptions of this process, by (context, resolved topic, type, raw): see :func:`subscribe`
_SHARED: weakref.WeakValueDictionary[tuple[int, str, Any, bool], AdaptiveSubscription] = weakref.WeakValueDictionary()


def subscribe(
    node: Node, msg_type: Any, topic: str, callback: Callable[[Any, dict[str, Any]], None], depth: int = 1000,
    raw: bool = False, initial: QoSProfile | None = None, with_info: bool = True, repeats_harmless: bool = False,
    batched: bool = False, on_batch: BatchCallback | None = None,
) -> AdaptiveSubscription:
    """An :class:`AdaptiveSubscription`; a batched one joins another node's batched one on the same topic, type and
    form (raw or not) in this process, as the onboard set's two nodes in one process do (``onboard_set``): each
    message is received and taken once and handed to every callback, in the order they joined. ``on_batch``
    (batched only): called with each take's ``[(msg, info), ...]`` instead of ``callback`` once per message."""
    key = (id(node.context), node.resolve_topic_name(topic), msg_type, raw)
    shared = _SHARED.get(key) if batched else None
    if shared is not None:
        shared.callbacks.append((node, callback, on_batch))
        return shared
    sub = AdaptiveSubscription(node, msg_type, topic, callback, depth, raw, initial, with_info, repeats_harmless,
                               batched, on_batch)
    if batched:
        _SHARED[key] = sub
    return sub


def take_timer(node: Node, take: Callable[[], None]) -> Any:
    """A steady-clock timer calling ``take`` (the :meth:`AdaptiveSubscription.take` of batched subscriptions)
    every :data:`TAKE_PERIOD_S`: a transport period; what the messages say, and when, is in their stamps."""
    from rclpy.clock import Clock, ClockType

    return node.create_timer(TAKE_PERIOD_S, take, clock=Clock(clock_type=ClockType.STEADY_TIME))
