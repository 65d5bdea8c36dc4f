"""Shared fixtures: the packaged vehicle configuration; DDS isolation for the ROS tests.

Every test session gets its own ROS_DOMAIN_ID and localhost-only discovery, set before any
rclpy context exists, so that CI does not talk to other work on the same machine; the nodes
the tests start as subprocesses inherit them.
"""

from __future__ import annotations

import os

import pytest

os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")

from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.vehicle import VehicleConfig


@pytest.fixture(scope="session")
def cfg() -> VehicleConfig:
    return load_vehicle_config()
