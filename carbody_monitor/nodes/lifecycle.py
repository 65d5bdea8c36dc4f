"""Managed nodes: rclpy's lifecycle (``rclpy.lifecycle``) for the recorder and the monitor.

A :class:`ManagedNode` is an ``rclpy.lifecycle.LifecycleNode`` (the ``<node>/change_state``,
``get_state``, ``get_available_transitions`` services and the ``transition_event`` topic of the ROS 2
lifecycle design) whose subclasses give four hooks: :meth:`configure` (allocate: open a bag, build a
monitor), :meth:`activated` / :meth:`deactivated` (work starts / stops: :attr:`active`), :meth:`cleanup`
(release), and :meth:`take_queued` (messages received before a change of state are handled in that state).
A configuration mistake in :meth:`configure` is one line on the log and the transition FAILS (the node stays
unconfigured), never a traceback.

``autostart`` (a parameter of both nodes, default true) configures and activates the node at start, for
``ros2 run`` and the demo; the launch files set it false and drive the transitions themselves with
launch_ros's ``LifecycleNode`` and ``ChangeState`` events (Jazzy's launch_ros has no autostart of its own).
"""

from __future__ import annotations

from typing import Any

from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn

from carbody_monitor.errors import CarbodyMonitorError


class ManagedNode(LifecycleNode):
    """A lifecycle node with configure/activated/deactivated/cleanup hooks (see the module doc)."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.active = False
        self.configured = False

    def start(self, autostart: bool) -> None:
        """Configure and activate now when ``autostart``; else wait for the transitions."""
        if autostart and self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    # hooks ----------------------------------------------------------------------------------------------
    def configure(self) -> None:
        """Allocate what the node works with (raise a CarbodyMonitorError for a user's mistake)."""

    def activated(self) -> None:
        """Work starts."""

    def deactivated(self) -> None:
        """Work stops (data arriving now is not used)."""

    def cleanup(self) -> None:
        """Release what :meth:`configure` allocated."""

    def take_queued(self) -> None:
        """Handle the messages already received but still queued (batched subscriptions) in the state they came
        in: called before each change of :attr:`active`."""

    # rclpy.lifecycle callbacks ----------------------------------------------------------------------------
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        try:
            self.configure()
        except (CarbodyMonitorError, OSError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.configured = True
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        self.take_queued()
        self.active = True
        self.activated()
        return super().on_activate(state)  # activates the managed entities (lifecycle publishers)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self.take_queued()
        self.active = False
        self.deactivated()
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self.take_queued()
        self.active = False
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        if self.configured:
            self.configured = False
            self.cleanup()
