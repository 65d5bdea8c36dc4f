"""Helpers of the ROS tests: start a node executable as a process, probe the graph with rclpy."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

BIN = Path(sys.executable).parent


def start(exe: str, *params: str, args: tuple[str, ...] = (), params_file: str | None = None) -> subprocess.Popen[str]:
    """Start ``exe`` with ``-p name:=value`` parameters (and a parameter file); stdout/stderr captured."""
    cmd = [str(BIN / exe), *args, "--ros-args"]
    if params_file is not None:
        cmd += ["--params-file", str(params_file)]
    for p in params:
        cmd += ["-p", p]
    # faulthandler on: a process that hangs at stop() prints every thread's stack when it is aborted
    env = dict(os.environ, PYTHONFAULTHANDLER="1")
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def stop(proc: subprocess.Popen[str], timeout: float = 10.0) -> tuple[int, str, str]:
    """SIGINT the process and collect its exit code and output. One that has not exited within ``timeout`` is
    aborted (SIGABRT: its threads' stacks on stderr, from faulthandler), then killed."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        try:
            out, err = proc.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        err = f"(no exit {timeout:g} s after SIGINT: aborted)\n{err}"
    return proc.returncode, out, err


class Probe:
    """A node in its own rclpy context, spun on demand."""

    def __init__(self, name: str = "probe") -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return cond()

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def change_state(probe: Probe, node: str, transition: int) -> bool:
    """Request a lifecycle ``transition`` (lifecycle_msgs/Transition id) of ``node``; True when it succeeded."""
    from lifecycle_msgs.srv import ChangeState

    client = probe.node.create_client(ChangeState, f"/{node}/change_state")
    assert probe.spin_until(client.service_is_ready, 30.0), f"/{node}/change_state not offered"
    req = ChangeState.Request()
    req.transition.id = transition
    fut = client.call_async(req)
    assert probe.spin_until(fut.done, 30.0)
    return bool(fut.result().success)


def lifecycle_state(probe: Probe, node: str) -> str:
    """The lifecycle state label of ``node`` (unconfigured, inactive, active, finalized)."""
    from lifecycle_msgs.srv import GetState

    client = probe.node.create_client(GetState, f"/{node}/get_state")
    assert probe.spin_until(client.service_is_ready, 30.0)
    for _ in range(3):  # a request sent as the service's reader matches can be lost on a loaded machine: ask again
        fut = client.call_async(GetState.Request())
        if probe.spin_until(fut.done, 10.0):
            return str(fut.result().current_state.label)
    raise AssertionError(f"/{node}/get_state did not answer 3 requests in 10 s each")
