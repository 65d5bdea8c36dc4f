"""The one way a :class:`~carbody_monitor.analysis.monitor.Monitor` is built, whatever the path.

``analysis_node`` (live or fed by a player), ``carbody-monitor analyze``, the fleet's analysis and the
mismatch harness all call :func:`setup_monitor` with the same inputs — the analysis parameters, the vehicle
configuration, the car and monitored item, the learned baseline, the calibration — so that the same data
meets the same monitor.

Which vehicle, car and monitored item: what the user set explicitly (a non-empty ``vehicle_config``,
``car``, ``monitored`` parameter, or the command line's ``--vehicle/--car/--monitored``, which set them)
wins; else what the stream says of itself (``accel/stream_info``'s identity, or a bag's ``custom_data``);
else the vehicle configuration's own defaults (the packaged ``config/vehicle.yaml``).

A machine file (``machine_config``, ``--machine``) replaces the car: its items are watched on their own
sensors without the vehicle model (:class:`~carbody_monitor.analysis.subjects.MachineSubject`).
"""

from __future__ import annotations

import dataclasses

from carbody_monitor.analysis.calibration import load as load_calibration
from carbody_monitor.analysis.catalogue import Catalogue, load_catalogue
from carbody_monitor.analysis.machine import MachineConfig, load_machine
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.subjects import CarSubject, MachineSubject, Subject
from carbody_monitor.analysis.trend import Baseline, load_baselines
from carbody_monitor.analysis.unbalance import Influence
from carbody_monitor.model.config import select_vehicle
from carbody_monitor.model.vehicle import VehicleConfig


@dataclasses.dataclass(frozen=True)
class MonitorSetup:
    """Everything a Monitor is made of, resolved and loaded once."""

    params: AnalysisParams
    vehicle: VehicleConfig  # car and monitored item selected
    catalogue: Catalogue
    baselines: dict[str, dict[str, Baseline]] | None = None
    calibration: dict[tuple[str, str], Influence] | None = None
    vehicle_source: str = ""  # where the vehicle configuration came from
    machine: MachineConfig | None = None  # machines watched instead of the car

    def subject(self) -> Subject:
        if self.machine is not None:
            return MachineSubject(self.machine, self.params)
        return CarSubject(self.vehicle, self.catalogue, self.calibration)

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels the monitor reads."""
        return self.machine.sensors if self.machine is not None else self.params.channels

    def monitor(self, sample_rate_hz: float | None = None) -> Monitor:
        """A new Monitor of channels at ``sample_rate_hz`` (Hz; default the parameters' rate)."""
        p = self.params
        rate = sample_rate_hz if sample_rate_hz is not None else p.sample_rate_hz
        return Monitor(p, self.subject(), baselines=self.baselines, input_rate_hz=rate)

    def with_params(self, params: AnalysisParams) -> MonitorSetup:
        return dataclasses.replace(self, params=params)


def setup_monitor(
    params: AnalysisParams,
    vehicle: VehicleConfig | None = None,
    car: str | None = None,
    monitored: str | None = None,
    catalogue: Catalogue | None = None,
    calibration: dict[tuple[str, str], Influence] | None = None,
) -> MonitorSetup:
    """Resolve and load what the Monitor is made of (see the module doc for which input wins).

    Parameters
    ----------
    params : AnalysisParams
        Its ``vehicle_config``, ``car``, ``monitored``, ``catalogue``, ``baseline_file`` and
        ``calibration_file`` name the files and choices set explicitly.
    vehicle, car, monitored : optional
        What the stream or the bag says (used where the parameters leave the choice empty).
    catalogue : Catalogue, optional
        Instead of the parameters' catalogue file.
    calibration : dict, optional
        Influence coefficients instead of the parameters' calibration file.

    Raises
    ------
    ConfigError
        For a file that cannot be read or a car or item the configuration does not have.
    """
    cfg = select_vehicle(params, vehicle, car, monitored)
    baselines = load_baselines(params.baseline_file) if params.baseline_file else None
    if calibration is None and params.calibration_file:
        calibration = load_calibration(params.calibration_file, cfg.car)
    cat = catalogue if catalogue is not None else load_catalogue(params.catalogue or None)
    machine = load_machine(params.machine_config) if params.machine_config else None
    return MonitorSetup(params, cfg, cat, baselines, calibration, cfg.source, machine)
