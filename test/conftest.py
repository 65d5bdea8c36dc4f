"""Shared fixtures and the suite's rules: DDS isolation; the ``ros`` marker on every test that runs rclpy.

Every test session gets its own ROS_DOMAIN_ID (``CARBODY_TEST_DOMAIN_ID`` when set, as CI's two lanes do) and
localhost-only discovery, set before any rclpy context exists, so that CI does not talk to other work on the
same machine; the nodes the tests start as subprocesses inherit them.

``test/`` mirrors the package; the folders of tests that start ROS nodes or DDS participants (nodes,
sim_node, demo, package) mark their tests ``ros``. With ``-m "not ros"`` those folders are not even
collected, so the rest runs where rclpy is not installed.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# CI runs two lanes side by side and names their domains (.ci/run); otherwise one from the process id
os.environ["ROS_DOMAIN_ID"] = os.environ.get("CARBODY_TEST_DOMAIN_ID") or str(100 + os.getpid() % 100)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")

from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.vehicle import VehicleConfig

TEST = Path(__file__).resolve().parent
ROS_FOLDERS = ("nodes", "sim_node", "demo", "package")


def _ros_folder(path: Path) -> bool:
    try:
        return path.resolve().relative_to(TEST).parts[0] in ROS_FOLDERS
    except (ValueError, IndexError):
        return False


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    markexpr = config.getoption("markexpr") or ""
    if "not ros" in markexpr and _ros_folder(collection_path):
        return True
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if _ros_folder(Path(str(item.fspath))):
            item.add_marker(pytest.mark.ros)


@pytest.fixture(scope="session")
def cfg() -> VehicleConfig:
    return load_vehicle_config()
