"""Loading a vehicle configuration: the file (or a bag's embedded copy), validated value by value and as a set.

Separate from :mod:`carbody_monitor.model.vehicle` because the check of the set assembles the model
(:mod:`carbody_monitor.model.assembly` depends on the parameters, not the other way round).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from carbody_monitor import yaml_input
from carbody_monitor.errors import ConfigError
from carbody_monitor.kept import keep
from carbody_monitor.model.assembly import assemble_shared
from carbody_monitor.model.statespace import natural_frequencies, undamped_modes
from carbody_monitor.model.vehicle import VehicleConfig
from carbody_monitor.paths import config_path
from carbody_monitor.schema import build, load_yaml
from carbody_monitor.settings import VehicleSelection


def load_vehicle_config(path: str | Path | None = None) -> VehicleConfig:
    """Load and validate a vehicle configuration file.

    Parameters
    ----------
    path : str or Path, optional
        YAML file; the packaged ``config/vehicle.yaml`` when omitted.

    Raises
    ------
    ConfigError
        With a one-line message naming the file, key, value, unit and allowed range.
    """
    p = Path(path) if path is not None else config_path("vehicle.yaml")
    data = resolve_cars(dict(load_yaml(p)), str(p))
    data["source"] = str(p)
    return check_assembles(build(VehicleConfig, data, source=str(p)))


def check_assembles(cfg: VehicleConfig) -> VehicleConfig:
    """``cfg`` if its model can be assembled and has finite, positive natural frequencies; else one line.

    Each value may lie in its range while the set is still no car (a 1e6 kg body on 1 N/m springs): this is
    the check of the set, done once at load so that no study or node fails later with a LinAlgError.
    """
    try:
        with np.errstate(all="raise"):
            model = assemble_shared(cfg.vehicle, tuple(cfg.equipment))
            # a body no spring holds has a zero-frequency mode and no static solution: the undamped
            # eigenvalues of (K, M) must all be positive (a scale-free test, unlike cond(A))
            w2, _ = undamped_modes(model)
            fn, _ = natural_frequencies(model)
        if not float(w2.min()) > 1e-12 * float(w2.max()):
            f0 = math.sqrt(max(float(w2.min()), 0.0)) / (2 * math.pi)
            raise np.linalg.LinAlgError(f"a part of the car is held by no spring (lowest undamped mode {f0:.3g} Hz)")
        ok = bool(len(fn)) and bool(np.all(np.isfinite(fn))) and float(fn.min()) > 0.01
    except (np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError) as exc:
        why = f"{type(exc).__name__}: {exc}"
        raise ConfigError(f"{cfg.source}: the vehicle model cannot be assembled ({why})") from None
    if not ok:
        lowest = f"{fn.min():g} Hz" if len(fn) else "none"
        raise ConfigError(f"{cfg.source}: the vehicle model has no sound natural frequencies (lowest: {lowest})")
    return cfg


#: configurations read from YAML text, by the text (a fleet's bags share one); bounded by kept.keep
_FROM_TEXT: dict[str, VehicleConfig] = {}


def vehicle_config_from_yaml(text: str, source: str = "<embedded vehicle config>") -> VehicleConfig:
    """Parse and validate a vehicle configuration given as YAML text (e.g. from a bag's custom_data).

    A text read before in this process is not parsed again: its configuration is returned with ``source``
    (every bag of a fleet archive embeds the same few texts). A text that fails is never kept, so each source
    gets its own error.
    """
    if not isinstance(text, str):
        raise ConfigError(f"{source}: must be YAML text, got {type(text).__name__}")
    if text in _FROM_TEXT:
        return dataclasses.replace(_FROM_TEXT[text], source=source)
    data = yaml_input.parse(text, source)
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: top level must be a mapping, got {type(data).__name__}")
    data = resolve_cars(data, source)
    data["source"] = source
    cfg = check_assembles(build(VehicleConfig, data, source=source))
    return keep(_FROM_TEXT, text, cfg)


def vehicle_digest(yaml_text: str) -> str:
    """The digest of a vehicle configuration's YAML: 16 hex digits of its SHA-256 (what a stream declares)."""
    import hashlib

    return hashlib.sha256(yaml_text.encode("utf-8")).hexdigest()[:16]


def select_vehicle(
    selection: VehicleSelection,
    vehicle: VehicleConfig | None = None,
    car: str | None = None,
    monitored: str | None = None,
) -> VehicleConfig:
    """The vehicle configuration with its car and monitored item selected.

    What ``selection`` sets (a node's or the command line's non-empty ``vehicle_config``, ``car``,
    ``monitored``) wins; else ``vehicle``, ``car`` and ``monitored`` (what the stream or the bag says of
    itself); else the configuration's own defaults (the packaged file when no configuration is given).
    """
    if selection.vehicle_config:
        cfg = load_vehicle_config(selection.vehicle_config)
    else:
        cfg = vehicle if vehicle is not None else load_vehicle_config()
    chosen_car = selection.car or car or cfg.car
    chosen_item = selection.monitored or monitored or None
    if chosen_car != cfg.car or chosen_item not in (None, cfg.monitored):
        if chosen_item is None and chosen_car == cfg.car:
            chosen_item = cfg.monitored
        cfg = cfg.with_car(chosen_car, chosen_item)
    return cfg


#: Fields of an item a car may set for its own installation (the rest is the item's definition).
INSTALLATION_FIELDS = ("x_m", "unbalance_gm", "phase_deg", "harmonic2_ratio", "harmonic2_phase_deg")


def resolve_cars(data: dict[str, Any], source: str) -> dict[str, Any]:
    """Expand ``equipment`` (items defined once) and ``cars`` (lists of item names) to full items.

    A car entry is an item name, or ``{item: NAME, <installation field>: value, ...}``; a full item
    mapping (with ``mass_kg``, the form of configurations embedded in older bags) is kept as it is.
    """
    defs = data.pop("equipment", None)
    if defs is None:
        return data
    if not isinstance(defs, dict) or not all(isinstance(v, dict) for v in defs.values()):
        raise ConfigError(f"{source}: equipment must map item names to their definitions")
    cars = data.get("cars") or {}
    if not isinstance(cars, dict):
        raise ConfigError(f"{source}: cars must be a mapping of car names to lists of items")
    resolved: dict[str, list[Any]] = {}
    for car, entries in cars.items():
        if not isinstance(entries, list):
            raise ConfigError(f"{source}: cars.{car} must be a list of item names")
        out = []
        for k, entry in enumerate(entries):
            where = f"cars.{car}[{k}]"
            if isinstance(entry, dict) and "mass_kg" in entry:
                out.append(entry)
                continue
            name, extra = (entry, {}) if isinstance(entry, str) else (None, dict(entry or {}))
            if name is None:
                name = extra.pop("item", None) if isinstance(entry, dict) else None
            if name not in defs:
                raise ConfigError(
                    f"{source}: {where} = {name!r} is not an item of equipment (items: {', '.join(defs)})"
                )
            bad = sorted(set(extra) - set(INSTALLATION_FIELDS))
            if bad:
                raise ConfigError(
                    f"{source}: {where}.{bad[0]} cannot be set per car "
                    f"(allowed: {', '.join(INSTALLATION_FIELDS)}; the rest is defined once in equipment.{name})"
                )
            out.append({"name": name, **defs[name], **extra})
        resolved[str(car)] = out
    data["cars"] = resolved
    return data


def vehicle_config_to_yaml(cfg: VehicleConfig) -> str:
    """The configuration as YAML text that :func:`carbody_monitor.model.config.vehicle_config_from_yaml` reads back."""
    import yaml

    def plain(obj: Any) -> Any:
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.name != "source"}
        if isinstance(obj, dict):
            return {k: plain(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [plain(v) for v in obj]
        return obj

    return str(yaml.safe_dump(plain(cfg), sort_keys=False))
