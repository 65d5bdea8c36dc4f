"""Unbalance estimate from a measured 1× amplitude through the vertical model's FRF, with its uncertainty.

For an item of unbalance ``U`` (kg·m) turning at ``Ω``, the 1× force is ``U·Ω²`` and the acceleration
amplitude at a sensor is ``A = |H(Ω)|·U·Ω²``, with ``H`` the FRF from the item's force to that sensor's
acceleration. Hence ``U = A / (|H(Ω)|·Ω²)``; reported in g·m.

The standard uncertainty combines, in quadrature of relative terms:

* the PSD statistics of the measured amplitude;
* the car's tolerances (:class:`~carbody_monitor.model.vehicle.Tolerances`) propagated through ``|H|``:
  each uncertain parameter is moved by ±1σ (the item's mass, mount stiffness, mount damping, location;
  the car's first bending frequency) and the model re-assembled, ``u_i = (ln|H⁺| − ln|H⁻|)/2`` — a
  first-order propagation evaluated with finite steps, which also captures the asymmetry near a mount or
  bending resonance better than a derivative (GUM, JCGM 100:2008, 5.1.2 and its note on non-linearity);
* the sensor's sensitivity tolerance;
* the model's form error (``model_form_rel``): a real car is not built as this beam model.

A calibration (:mod:`carbody_monitor.analysis.calibration`) replaces ``|H|`` of an item and sensor by the
influence coefficient measured on the car, with the calibration's own uncertainty: the model's tolerances
then no longer apply. The coefficient is carried to another rotor frequency, and — when the calibration
recorded the mount it was measured on — to today's identified mount, by the model's FRF shape. A coefficient
measured on another car of the series (``Influence.series``) carries the car-to-car tolerances and the
model's form error on top (the sensors' installation differs car to car: the harness's car B shows it). An
identified mount (mount health) replaces the nominal mount and its tolerance.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from carbody_monitor.kept import keep
from carbody_monitor.model.assembly import Output, StructuralModel, assemble_shared, carbody, equipment
from carbody_monitor.model.frf import ModelStack, force_frf, force_frf_stack, stack_models
from carbody_monitor.model.vehicle import Equipment, VehicleConfig


@dataclasses.dataclass(frozen=True)
class UnbalanceEstimate:
    """Unbalance estimate (g·m) with its standard uncertainty and where that comes from."""

    unbalance_gm: float
    std_gm: float
    sensor: str  # "equipment" or "floor"
    frequency_hz: float
    rel_std_psd: float = 0.0  # the measurement's share (relative)
    rel_std_model: float = 0.0  # the model's (tolerances or calibration, relative)
    calibrated: bool = False

    def interval(self, k: float = 2.0) -> tuple[float, float]:
        """``U ± k·u``, lower end at 0."""
        return max(self.unbalance_gm - k * self.std_gm, 0.0), self.unbalance_gm + k * self.std_gm

    def text(self) -> str:
        """``5.6 ± 0.7 g*m`` (the standard uncertainty)."""
        return f"{self.unbalance_gm:.1f} ± {self.std_gm:.1f} g*m"


@dataclasses.dataclass(frozen=True)
class Influence:
    """A measured influence coefficient of one item on one sensor: acceleration per unit force, (m/s²)/N."""

    gain: float
    rel_std: float
    frequency_hz: float  # where it was measured (the FRF is scaled to other speeds by the model's shape)
    mount_n_per_m: float | None = None  # the item's mount stiffness when it was measured (identified), if known
    series: bool = False  # measured on another car of the series: the car-to-car tolerances apply on top


#: The model parameters whose tolerance is propagated, and how each is moved by ``k`` standard deviations.
def _perturbed(cfg: VehicleConfig, item: str, which: str, k: float, mount: tuple[float, float] | None) -> VehicleConfig:
    tol = cfg.tolerances
    e = cfg.item(item)
    if mount is not None:
        e = e.with_(k_mount_n_per_m=mount[0])
    if which == "mass":
        e = dataclasses.replace(e, mass_kg=e.mass_kg * (1 + k * tol.equipment_mass_rel))
        if e.k_mount_n_per_m is None and e.f_mount_hz is not None:  # the mount is stiffness, not frequency
            e = e.with_(k_mount_n_per_m=cfg.item(item).stiffness)
    elif which == "stiffness" and not e.rigid:
        e = e.with_(k_mount_n_per_m=e.stiffness * (1 + k * (mount[1] if mount else tol.mount_stiffness_rel)))
    elif which == "damping" and not e.rigid:
        e = dataclasses.replace(e, xi_mount=min(max(e.xi_mount * (1 + k * tol.mount_damping_rel), 1e-4), 0.99))
    elif which == "position":
        lim = cfg.vehicle.L / 2 - 0.01
        e = dataclasses.replace(e, x_m=max(-lim, min(lim, e.x_m + k * tol.position_m)))
    cfg = cfg.replace_item(e)
    if which == "bending" and cfg.vehicle.f_1 is not None:
        cfg = dataclasses.replace(
            cfg, vehicle=dataclasses.replace(cfg.vehicle, f_1=cfg.vehicle.f_1 * (1 + k * tol.first_bending_rel))
        )
    return cfg


PARAMETERS = ("mass", "stiffness", "damping", "position", "bending")
_Variants = dict[tuple[str, int], StructuralModel]
_Stack = tuple[list[tuple[str, int]], ModelStack | None]  # the stacked variants' keys, and their stack
_SHARED: dict[tuple[object, ...], tuple[_Variants, _Stack]] = {}  # see _variant_set; bounded by kept.keep


def _build_variants(cfg: VehicleConfig, item: str, mount: tuple[float, float] | None) -> tuple[_Variants, _Stack]:
    nominal = _perturbed(cfg, item, "", 0.0, mount)
    models = {("", 0): assemble_shared(nominal.vehicle, tuple(nominal.equipment))}
    for which in PARAMETERS:
        for k in (-1, 1):
            v = _perturbed(cfg, item, which, float(k), mount)
            models[(which, k)] = assemble_shared(v.vehicle, tuple(v.equipment))
    keys = list(models)  # the nominal and the perturbations
    return models, (keys, stack_models([models[k] for k in keys]))


def _variant_set(cfg: VehicleConfig, item: str, mount: tuple[float, float] | None) -> tuple[_Variants, _Stack]:
    """The nominal model of ``item`` on ``cfg`` and its ±1σ perturbations (with ``mount``: an identified
    stiffness and its std), and their :class:`ModelStack`, once per process for each distinct car.

    They are a function of the car's vehicle, fitted equipment and tolerances, the item and the mount (what
    :func:`_perturbed` and the assembly read), so that is the key: the fleet analyses hundreds of bags of one
    series, each with its own estimator, and building the eleven variants and their stack took 0.55 ms a bag (of
    15-25, timed alone). The models are :func:`assemble_shared`'s, read-only; the stack's arrays are made
    read-only too. A car that cannot be a key is built anew each time, as :func:`assemble_shared` does."""
    try:
        key: tuple[object, ...] | None = (cfg.vehicle, cfg.equipment, cfg.tolerances, item, mount)
        hash(key)
    except TypeError:
        key = None
    if key is not None and key in _SHARED:
        return _SHARED[key]
    built = _build_variants(cfg, item, mount)
    stack = built[1][1]
    if stack is not None:
        for a in (stack.K, stack.M, stack.C, stack.c, stack.k_s, stack.G):
            a.flags.writeable = False
    if key is not None:
        keep(_SHARED, key, built)
    return built


class UnbalanceEstimator:
    """|H(Ω)| of each fitted item to the equipment sensor (its own) and the floor sensor, with uncertainty.

    Parameters
    ----------
    vehicle : VehicleConfig
        The car as configured; ``monitored`` carries the equipment accelerometer and the floor sensor is
        above it.
    calibration : dict, optional
        (item, sensor) → :class:`Influence` measured on the car.
    """

    def __init__(self, vehicle: VehicleConfig, calibration: dict[tuple[str, str], Influence] | None = None) -> None:
        self.vehicle = vehicle
        self.model = assemble_shared(vehicle.vehicle, tuple(vehicle.equipment))
        self.x_floor = vehicle.monitored_item.x_m
        self.calibration = dict(calibration or {})
        self._mounts: dict[str, tuple[float, float]] = {}  # item -> identified (stiffness N/m, rel std)
        self._models: dict[str, _Variants] = {}
        self._stacks: dict[str, _Stack] = {}  # item -> the variants' stack
        self._cache: dict[tuple[str, str, float], tuple[float, float]] = {}

    def knows(self, item: str) -> bool:
        return any(e.name == item for e in self.vehicle.equipment)

    def item(self, item: str) -> Equipment:
        return self.vehicle.item(item)

    def use_mount(self, item: str, stiffness_n_per_m: float, rel_std: float) -> None:
        """Use an identified mount stiffness (and its uncertainty) instead of the configured one."""
        old = self._mounts.get(item)
        if old is not None and abs(old[0] / stiffness_n_per_m - 1) < 0.01 and abs(old[1] - rel_std) < 0.01:
            return
        self._mounts[item] = (stiffness_n_per_m, rel_std)
        self._models.pop(item, None)
        self._stacks.pop(item, None)
        self._cache = {k: v for k, v in self._cache.items() if k[0] != item}

    def _output(self, item: str, sensor: str) -> Output:
        if sensor == "equipment":
            return equipment(item)
        return carbody(self.x_floor)

    def _variants(self, item: str) -> _Variants:
        if item not in self._models:
            models, stack = _variant_set(self.vehicle, item, self._mounts.get(item))
            self._models[item] = dict(models)  # its own: a calibration's mount model is added to it
            self._stacks[item] = stack
        return self._models[item]

    def _mount_model(self, item: str, stiffness_n_per_m: float) -> StructuralModel:
        key = (f"mount:{stiffness_n_per_m:.6g}", 0)
        models = self._variants(item)
        if key not in models:
            cfg = _perturbed(self.vehicle, item, "", 0.0, (stiffness_n_per_m, 0.0))
            models[key] = assemble_shared(cfg.vehicle, tuple(cfg.equipment))
        return models[key]

    def _variant_gains(self, item: str, out: list[Output], f_hz: float) -> dict[tuple[str, int], float]:
        """|H(f)| of the nominal model and of each perturbed one, solved as one stack."""
        models = self._variants(item)  # (and its stack)
        keys, stack = self._stacks[item]
        if stack is None:
            return {k: float(np.abs(force_frf(models[k], out, item, [f_hz])[0, 0])) for k in keys}
        return {k: float(v) for k, v in zip(keys, np.abs(force_frf_stack(stack, out, item, f_hz)[:, 0]), strict=True)}

    def gain(self, item: str, sensor: str, f_hz: float) -> tuple[float, float]:
        """(|H(f)| from the item's force to the sensor's acceleration in (m/s²)/N, its relative std)."""
        key = (item, sensor, round(f_hz, 2))
        if key in self._cache:
            return self._cache[key]
        cal = self.calibration.get((item, sensor))
        out = [self._output(item, sensor)]
        models = self._variants(item)
        h = self._variant_gains(item, out, f_hz)
        g0 = h[("", 0)]
        tol = self.vehicle.tolerances
        terms = [(math.log(h[(w, 1)]) - math.log(h[(w, -1)])) / 2
                 for w in PARAMETERS if h[(w, 1)] > 0 and h[(w, -1)] > 0]
        car_to_car = math.sqrt(sum(t * t for t in terms) + tol.sensor_gain_rel**2)
        if cal is not None:
            # the measured coefficient, carried to this frequency and to today's mount by the model's shape:
            # |H(f; mount now)| / |H(f_cal; mount at calibration)|
            at_cal = models[("", 0)] if cal.mount_n_per_m is None else self._mount_model(item, cal.mount_n_per_m)
            g_cal = float(np.abs(force_frf(at_cal, out, item, [cal.frequency_hz])[0, 0]))
            g = cal.gain * (g0 / g_cal if g_cal > 0 else 1.0)
            # another car of the series: its parameters and the sensors' installation differ from car A's, so the
            # car-to-car tolerances and the model's form error (where the sensors sit) apply on top
            u = math.sqrt(cal.rel_std**2 + car_to_car**2 + tol.model_form_rel**2) if cal.series else cal.rel_std
        else:
            g = g0
            u = math.hypot(car_to_car, tol.model_form_rel)
        self._cache[key] = (g, u)
        return g, u

    def estimate(self, item: str, sensor: str, f_hz: float, amplitude: float, rel_std: float) -> UnbalanceEstimate:
        """Unbalance from a 1× amplitude (m/s², 0-pk) at ``f_hz`` measured by ``sensor``, with its uncertainty."""
        omega2 = (2 * math.pi * f_hz) ** 2
        g, u_model = self.gain(item, sensor, f_hz)
        u_gm = amplitude / (g * omega2) * 1e3 if g > 0 else math.nan
        u_rel = math.sqrt(rel_std**2 + u_model**2)
        cal = (item, sensor) in self.calibration
        return UnbalanceEstimate(u_gm, abs(u_gm) * u_rel, sensor, f_hz, rel_std, u_model, cal)

    def bound(self, item: str, sensor: str, f_hz: float, amplitude_bound: float) -> float:
        """Upper bound (g·m) of the unbalance from an amplitude bound: the model's gain taken 2σ low."""
        omega2 = (2 * math.pi * f_hz) ** 2
        g, u_model = self.gain(item, sensor, f_hz)
        if g <= 0:
            return math.inf
        return amplitude_bound / (g * math.exp(-2 * u_model) * omega2) * 1e3
