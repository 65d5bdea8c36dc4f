"""The car's own modes, named, with the frequency band the configured tolerances allow.

A peak of the floor PSD that is no rotor line is often a mode of the car excited by the track: the body's
bounce and pitch, its bendings, an item bouncing on its mount. The modes come from the configured model
(undamped eigenproblem ``K φ = ω² M φ``, :func:`~carbody_monitor.model.statespace.undamped_modes`); each is
named by the degree of freedom that carries most of its kinetic energy ``φ_i (M φ)_i``, and its band is
``f ± 2σ_f`` with ``σ_f`` from the tolerances (``f ∝ √(k/m)``: half the relative stiffness and mass
uncertainties; the bendings follow the first bending's tolerance), and never narrower than two PSD bins.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np

from carbody_monitor.model.assembly import assemble_shared
from carbody_monitor.model.statespace import undamped_modes
from carbody_monitor.model.vehicle import Equipment, Tolerances, VehicleConfig, VehicleParams

ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth")


@dataclasses.dataclass(frozen=True)
class Mode:
    """A named natural mode of the car and its tolerance band (Hz)."""

    name: str
    frequency_hz: float
    low_hz: float
    high_hz: float

    @property
    def source(self) -> str:
        """The source name of a peak attributed to this mode."""
        return f"mode: {self.name}"

    def contains(self, f_hz: float) -> bool:
        return self.low_hz <= f_hz <= self.high_hz


def dof_names(items: tuple[Equipment, ...], n_modes: int) -> list[str]:
    """Names of the model's degrees of freedom, in the assembly's order (``items``: the fitted equipment)."""
    names = ["car-body bounce", "car-body pitch"]
    names += [f"{ORDINALS[i] if i < len(ORDINALS) else str(i + 1) + 'th'} bending" for i in range(n_modes)]
    names += ["front bogie bounce", "front bogie pitch", "rear bogie bounce", "rear bogie pitch"]
    names += [f"{e.name} on its mount" for e in items if not e.rigid]
    return names


def car_modes(cfg: VehicleConfig, resolution_hz: float = 0.25, f_max_hz: float = 200.0) -> list[Mode]:
    """The car's modes below ``f_max_hz``, named, with their bands.

    Once per process for each car (its vehicle, fitted equipment and tolerances, which are all they depend
    on): the fleet builds a monitor a bag, and the eigenproblem and its naming took 0.1 ms of each (timed
    alone). A car that cannot be a key (an item with a mapping inside) is computed anew each time."""
    key = (cfg.vehicle, tuple(cfg.equipment), cfg.tolerances, float(resolution_hz), float(f_max_hz))
    try:
        hash(key)
    except TypeError:
        return _modes(*key)
    return list(_modes_once(*key))


@functools.lru_cache(maxsize=64)
def _modes_once(*key: Any) -> tuple[Mode, ...]:
    return tuple(_modes(*key))


def _modes(vehicle: VehicleParams, items: tuple[Equipment, ...], tol: Tolerances, resolution_hz: float,
           f_max_hz: float) -> list[Mode]:
    model = assemble_shared(vehicle, items)  # a fleet's bags of one series: assembled once
    w2, phi = undamped_modes(model)
    names = dof_names(items, len(model.bending_hz))
    mount_rel = 0.5 * math.hypot(tol.mount_stiffness_rel, tol.equipment_mass_rel)
    out: list[Mode] = []
    for j in range(w2.size):
        if w2[j] <= 0:
            continue
        f = math.sqrt(w2[j]) / (2 * math.pi)
        if f > f_max_hz:
            continue
        energy = phi[:, j] * (model.M @ phi[:, j])
        i = int(np.argmax(np.abs(energy)))
        name = names[i] if i < len(names) else f"mode {j + 1}"
        if "bending" in name:
            rel = tol.first_bending_rel
        elif "mount" in name:
            rel = mount_rel
        else:
            rel = 0.10  # suspension modes: primary/secondary stiffness tolerances are not configured
        half = max(2 * rel * f, 2 * resolution_hz)
        out.append(Mode(name, f, f - half, f + half))
    return out


def label(f_hz: float, modes: list[Mode]) -> Mode | None:
    """The mode whose band holds ``f_hz`` (the nearest when bands overlap), None if none does."""
    hits = [m for m in modes if m.contains(f_hz)]
    return min(hits, key=lambda m: abs(m.frequency_hz - f_hz)) if hits else None
