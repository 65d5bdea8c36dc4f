"""Shared fixtures: the packaged vehicle configuration and small models."""

from __future__ import annotations

import pytest

from carbody_monitor.model.parameters import VehicleConfig, load_vehicle_config


@pytest.fixture(scope="session")
def cfg() -> VehicleConfig:
    return load_vehicle_config()
