"""ROS 2 parameter declaration from the project's typed parameter dataclasses.

Each field declared with :func:`carbody_monitor.schema.param` becomes a ROS parameter whose
descriptor carries the description with its unit, the allowed range and the read-only flag.
Validation of a set request rebuilds the dataclass, so the node refuses exactly what the YAML
loader refuses, with the same one-line reason.
"""

from __future__ import annotations

import dataclasses
import signal
import sys
import typing
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from carbody_monitor.errors import CarbodyMonitorError
from carbody_monitor.schema import build, range_text


def _ros_type(tp: Any) -> Parameter.Type:
    origin = typing.get_origin(tp)
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)) and args:
        return _ros_type(args[0])
    if origin is tuple:
        inner = args[0] if args else str
        return {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY}.get(
            inner, Parameter.Type.STRING_ARRAY
        )
    return {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER, bool: Parameter.Type.BOOL}.get(
        tp, Parameter.Type.STRING
    )


def descriptor(f: dataclasses.Field[Any], tp: Any, read_only: bool) -> ParameterDescriptor:
    """The descriptor of one field: description with unit, range, read-only."""
    meta = f.metadata
    unit = meta.get("unit", "")
    desc = meta.get("doc", f.name) + (f" [{unit}]" if unit else "")
    rng = range_text(meta)
    if rng != "any":
        desc += f" (allowed: {rng})"
    d = ParameterDescriptor(name=f.name, description=desc, read_only=read_only)
    rtype = _ros_type(tp)
    d.type = rtype.value
    lo = meta.get("ge", meta.get("gt"))
    hi = meta.get("le", meta.get("lt"))
    if rtype == Parameter.Type.DOUBLE and lo is not None and hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if rtype == Parameter.Type.INTEGER and lo is not None and hi is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
    return d


def _to_ros(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, tuple):
        return list(value)
    return value


def _from_ros(value: Any, tp: Any) -> Any:
    origin = typing.get_origin(tp)
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if type(None) in typing.get_args(tp) and value == "":
        return None
    if origin is tuple:
        return list(value) if value is not None else []
    if args and origin is not tuple and float in args and isinstance(value, int):
        return float(value)
    return value


def _value(node: Node, name: str) -> Any:
    """A parameter's value; None for one declared with a type only and never set."""
    from rclpy.exceptions import ParameterUninitializedException

    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return None


class ParameterBinding:
    """A node's ROS parameters bound to a parameter dataclass (``rclpy`` convention of ros2/demos).

    Every field is declared with its descriptor (read-only unless the field is declared ``live``);
    a set request is *validated* in an on-set callback, which rebuilds the dataclass and refuses
    bad values with the loader's one-line reason, and *applied* in a post-set callback, once the
    parameters are committed — so a request another on-set callback refuses changes nothing.

    Parameters
    ----------
    node : Node
    cls : type
        Parameter dataclass (fields declared with :func:`carbody_monitor.schema.param`).
    defaults : object
        An instance of ``cls`` whose values are the declared defaults (e.g. from the shipped file).
    """

    def __init__(self, node: Node, cls: type, defaults: Any) -> None:
        self.node = node
        self.cls = cls
        self.source = f"{node.get_name()} parameters"
        self.hints = typing.get_type_hints(cls)
        self._listeners: list[Callable[[Any], None]] = []
        for f in dataclasses.fields(cls):
            value = _to_ros(getattr(defaults, f.name))
            d = descriptor(f, self.hints[f.name], read_only=not f.metadata.get("live"))
            if value == []:  # an empty list has no element type: declare the type itself
                value = Parameter.Type(d.type)
            node.declare_parameter(f.name, value, d)
        self.value: Any = self._build({})
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def on_change(self, listener: Callable[[Any], None]) -> None:
        """Call ``listener(new_value)`` after every committed change."""
        self._listeners.append(listener)

    def _current(self) -> dict[str, Any]:
        return {
            f.name: _from_ros(_value(self.node, f.name), self.hints[f.name])
            for f in dataclasses.fields(self.cls)
            if self.node.has_parameter(f.name)
        }

    def _build(self, changes: dict[str, Any]) -> Any:
        return build(self.cls, {**self._current(), **changes}, source=self.source)

    def _changes(self, params: list[Parameter]) -> dict[str, Any]:
        return {p.name: _from_ros(p.value, self.hints[p.name]) for p in params if p.name in self.hints}

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self._build(self._changes(params))
        except CarbodyMonitorError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if not any(p.name in self.hints for p in params):
            return
        self.value = self._build({})
        for listener in self._listeners:
            listener(self.value)


def parameters_help(node: str) -> str:
    """The node's parameters for ``--help``: name, default, unit, allowed range, live, description (from the
    declarations, as config/<node>.yaml and the README are), then how to set them."""
    import dataclasses

    from carbody_monitor.nodes.param_files import NODES, _value
    from carbody_monitor.schema import range_text

    lines = []
    if node in NODES:
        cls = NODES[node][0]
        defaults = cls()
        lines.append(f"parameters (config/{NODES[node][1]}; live: settable while running):")
        for f in dataclasses.fields(cls):
            meta = f.metadata
            unit = f" [{meta['unit']}]" if meta.get("unit") and meta["unit"] != "-" else ""
            rng = range_text(meta)
            extra = ", ".join(x for x in ((f"allowed {rng}" if rng != "any" else ""), "live" if meta.get("live")
                                          else "") if x)
            lines.append(f"  {f.name} = {_value(getattr(defaults, f.name))}{unit}"
                         f"{f' ({extra})' if extra else ''}: {meta.get('doc', '')}")
        lines.append("")
    file = f"config/{NODES[node][1]}" if node in NODES else "FILE"
    lines.append(f"ROS arguments: --ros-args -p name:=value --params-file {file} -r __ns:=/car05   "
                 "(ROS_DOMAIN_ID selects the DDS domain)")
    return "\n".join(lines)


def help_requested(prog: str, description: str, argv: Sequence[str] | None = None) -> bool:
    """Handle ``--help`` before rclpy starts (``ros2 run pkg exe --help``)."""
    import argparse

    from rclpy.utilities import remove_ros_args

    args = remove_ros_args(list(sys.argv if argv is None else argv))[1:]
    parser = argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog=parameters_help(prog),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    if "-h" in args or "--help" in args:
        parser.print_help()
        return True
    return False


class HeldSignals:
    """``with held:`` SIGINT and SIGTERM are held back at the OS level for the block and delivered as it ends.

    Re-entrant: the outermost block holds and releases them (a batch of writes holds them once, not once per
    message: two system calls each). A Ctrl-C raising KeyboardInterrupt in the middle of the mcap writer adding
    a record would leave a half record in a chunk whose CRC is then computed over it.
    """

    def __init__(self) -> None:
        self.depth = 0
        self.saved: set[int | signal.Signals] = set()

    def __enter__(self) -> HeldSignals:
        if self.depth == 0:
            self.saved = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        self.depth += 1
        return self

    def __exit__(self, *exc: object) -> None:
        self.depth -= 1
        if self.depth == 0:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.saved)


SPIN_SLICE_S = 0.2  #: the longest a node's executor waits before it looks whether the context was shut down
HELD_SIGNALS = HeldSignals()  #: the process's: a batch taken (nodes/adaptive.py) and each bag write hold it


def _hold_signals() -> None:
    """From here on a second Ctrl-C or SIGTERM cannot interrupt the closing of a bag half-way (kill -9 can).

    The signals are blocked at the OS level; a KeyboardInterrupt from a signal that arrived just before
    (its Python handler runs at the next bytecode) is absorbed by trying again.
    """
    while True:
        try:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            return
        except KeyboardInterrupt:
            continue


def events_executor() -> Any:
    """rclpy's C++ ``EventsExecutor`` (rclpy.experimental, in the Jazzy rclpy) when present, else None.

    The default executor rebuilds its wait set in Python for every callback: at 6,000 IMU messages a
    second that alone costs most of a core; the events executor dispatches from C++.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return None
    return EventsExecutor()


def run_node(
    name: str,
    doc: str | None,
    factory: Callable[[], Node] | Sequence[Callable[[], Node]],
    argv: list[str] | None = None,
    closer: Callable[[Node], None] | None = None,
    executor: Callable[[Node], Any] | None = None,
) -> int:
    """The ``main()`` of every node: --help, init, spin, clean shutdown, one-line errors (exit 2).

    A configuration mistake (a bad parameter value or type, a bad file) ends in one line on
    stderr, never a traceback; SIGINT and SIGTERM end with exit code 0. ``executor`` makes the
    executor to spin the node with (default: rclpy's). Several factories: their nodes in this one process,
    made in that order, on rclpy's default executor (``closer`` is called for each, in the same order).
    """
    from rclpy.clock import Clock, ClockType
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation

    try:
        if help_requested(name, doc.splitlines()[0] if doc else "", argv):
            return 0
        rclpy.init(args=argv)
    except rclpy_implementation.RCLError as exc:  # e.g. RCLInvalidROSArgsError: a user's --ros-args
        print(f"{name}: error: {str(exc).splitlines()[0]} (quote list items holding ':' or '=', e.g. "
              "-p 'topics:=[\"floor=/imu/data:z\"]')", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    code = 0
    try:
        # rclpy's default executor is built before the node exists: a signal that lands while an Executor is
        # being constructed leaves a half-made object whose __del__ prints a traceback ('_sigint_gc'); once
        # the node's publishers are up, a supervisor may signal at any moment
        default = SingleThreadedExecutor()
        for make in [factory] if callable(factory) else factory:
            nodes.append(make())
        node = nodes[0]
        ex = executor(node) if executor is not None and len(nodes) == 1 else None
        if ex is None:
            for n in nodes:
                default.add_node(n)
            # a steady timer that does nothing wakes the wait set every SPIN_SLICE_S: spin() waits without end
            # between callbacks, and player_node once waited there 10 s after a SIGINT whose wake-up was lost,
            # its context shut down and its playing thread gone; woken, spin() sees the context shut down (or
            # the KeyboardInterrupt is raised). One timer, not spin_once(timeout): that makes a timer every wait
            node.create_timer(SPIN_SLICE_S, lambda: None, clock=Clock(clock_type=ClockType.STEADY_TIME))
            default.spin()
        else:  # the events executor's spin() does not see the context shut down by a signal: spin in slices of
            # 0.2 s, each in C++ (a future never done; spin_once would come back to Python after every message)
            from rclpy.task import Future

            ex.add_node(node)
            never = Future()
            while rclpy.ok():
                ex.spin_until_future_complete(never, timeout_sec=SPIN_SLICE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except rclpy_implementation.RCLError:
        # SIGTERM shuts the context down from rclpy's signal handler; the executor may then fail to build
        # its wait set instead of raising ExternalShutdownException. Only that case is a normal stop.
        if rclpy.ok():
            raise
    except (CarbodyMonitorError, ParameterException) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    finally:
        _hold_signals()
        for n in nodes:
            if closer is not None:
                closer(n)
        for n in nodes:  # destroy publishers, timers and subscriptions while the context still exists, as
            n.destroy_node()  # ros2/examples do, rather than leave them to the garbage collector at interpreter exit
        try:
            rclpy.try_shutdown()
        except rclpy_implementation.RCLError:  # rclpy's signal handler shut the context down between try_shutdown's
            if rclpy.ok():  # check and its call ("rcl_shutdown already called"): stopped, as asked
                raise
    return code
