"""Parameters of the simulation engine and of ``sim_node`` (``config/sim.yaml``, section ``/**/sim_node``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from carbody_monitor import contract
from carbody_monitor.model.bearing import DEFECTS
from carbody_monitor.model.scenarios import SCENARIOS
from carbody_monitor.model.spectra import SPECTRA
from carbody_monitor.paths import config_path
from carbody_monitor.schema import live_fields, load_node_params, param
from carbody_monitor.settings import IdentityParams
from carbody_monitor.sim.car import DEFAULT_NOISE_DENSITY, DEFAULT_OFFSETS_MS2

NODE = "sim_node"
SCENARIO_NAMES = ("", *SCENARIOS)


@dataclasses.dataclass(frozen=True)
class SimParams(IdentityParams):
    """Every simulator setting, with unit and range (``car_id``, ``train_id``: the stream's identity)."""

    vehicle_config: str = param("", doc="vehicle YAML ('' = packaged config/vehicle.yaml)")
    scenario: str = param("", choices=SCENARIO_NAMES, doc="named preset ('' = manual speed and unbalance)")
    scenario_duration_s: float = param(
        0.0, unit="s", ge=0, le=1e7, doc="stretch the scenario to this long (0 = its own)"
    )
    car: str = param("", doc="car of the vehicle config ('' = the scenario's or the config's)")
    monitored: str = param("", doc="item carrying the equipment sensor ('' = the scenario's or the config's)")
    format: str = param("block", choices=contract.FORMATS, doc="accelerometer message format")
    sample_rate_hz: float = param(contract.SAMPLE_RATE_HZ, unit="Hz", ge=64, le=25000, doc="accelerometer sample rate")
    block_size: int = param(contract.BLOCK_SIZE, ge=1, le=65536, doc="samples per block message")
    seed: int = param(1, ge=0, le=2**31 - 1, doc="seed of track and sensor noise")
    track_spectrum: str = param("", choices=("", *SPECTRA), doc="track spectrum ('' = the vehicle config's)")
    track_points: int = param(1 << 22, ge=1 << 12, le=1 << 25, doc="points of the periodic track realisation")
    speed_kmh: float = param(300.0, unit="km/h", ge=0, le=500, doc="train speed (manual mode)", live=True)
    unbalance_gm: float = param(
        -1.0, unit="g*m", ge=-1, le=1000, doc="monitored item's unbalance (-1 = config's)", live=True
    )
    growth_gm_per_h: float = param(
        0.0, unit="g*m/h", ge=-1000, le=1000, doc="unbalance growth per simulated hour", live=True
    )
    rotor_hz: float = param(0.0, unit="Hz", ge=0, le=1000, doc="monitored rotor frequency (0 = config's)", live=True)
    harmonic2_ratio: float = param(-1.0, unit="-", ge=-1, le=10, doc="2x force / 1x force (-1 = config's)")
    noise_density: float = param(
        DEFAULT_NOISE_DENSITY, unit="m/s^2/sqrt(Hz)", ge=0, le=1, doc="accelerometer noise density"
    )
    dc_offsets_ms2: tuple[float, ...] = param(
        default_factory=lambda: DEFAULT_OFFSETS_MS2,
        unit="m/s^2",
        ge=-1,
        le=1,
        doc="DC offset of floor, center, equipment",
    )
    gravity_ms2: float = param(
        contract.GRAVITY_MS2, unit="m/s^2", ge=0, le=20, doc="gravity added to imu z (as real sensors read)"
    )
    frame_prefix: str = param("", doc="prefix of the sensor frame ids (e.g. car05/)")
    bearing_defect: str = param(
        "", choices=("", *DEFECTS), doc="a defect of the monitored item's bearing ('' = the scenario's or none)"
    )
    bearing_amplitude_ms2: float = param(
        0.0, unit="m/s^2", ge=0, le=1000, doc="bearing defect: peak of each impact's response (manual mode)", live=True
    )
    bearing_resonance_hz: float = param(
        3000.0, unit="Hz", gt=0, le=12000, doc="housing resonance the impacts ring (at most 0.4 x the sample rate used)"
    )
    wait_for_subscribers: int = param(
        0, ge=0, le=100, doc="start the stream once this many subscribers matched every accelerometer topic (0 = now)"
    )
    stop_after_s: float = param(
        0.0, unit="s", ge=0, le=1e7, doc="stop publishing after this much simulated time (0 = run until stopped)"
    )
    time_scale: float = param(
        1.0, unit="-", gt=0, le=1000, doc="simulated seconds per wall second (!= 1: publish /clock)"
    )
    speed_rate_hz: float = param(contract.SPEED_RATE_HZ, unit="Hz", gt=0, le=1000, doc="vehicle/speed rate")
    truth_rate_hz: float = param(contract.TRUTH_RATE_HZ, unit="Hz", gt=0, le=100, doc="sim/truth rate")


#: Parameters that change live, at the next block, with a continuous response.
LIVE = live_fields(SimParams)


def load_sim_params(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> SimParams:
    """Load ``config/sim.yaml`` (or ``path``), validated."""
    return load_node_params(SimParams, path or config_path("sim.yaml"), NODE, overrides)
