"""Typed, validated parameter objects built from YAML mappings.

A parameter dataclass declares each field's unit and allowed range in the field's
metadata with :func:`param`. :func:`build` turns a mapping into the dataclass,
rejecting unknown keys, wrong types and values out of range with a
:class:`~carbody_monitor.errors.ConfigError` whose message is one line::

    config/vehicle.yaml: vehicle.m_c = -5.0 kg is out of range (allowed: > 0)
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

from carbody_monitor import yaml_input
from carbody_monitor.errors import ConfigError
from carbody_monitor.kept import built_once, keep, values_key

T = TypeVar("T")


def param(
    default: Any = dataclasses.MISSING,
    *,
    unit: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
    doc: str = "",
    default_factory: Any = dataclasses.MISSING,
    live: bool = False,
    min_items: int | None = None,
    max_items: int | None = None,
) -> Any:
    """Declare a dataclass field with its unit, range and description.

    ``live`` marks a setting a running node may change (a ROS parameter that is not read-only);
    ``min_items``/``max_items`` bound the length of a list field.
    """
    meta = {"unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices, "doc": doc, "live": live,
            "min_items": min_items, "max_items": max_items}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def live_fields(cls: type) -> tuple[str, ...]:
    """Names of the fields of a parameter dataclass declared ``live``."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("live"))  # type: ignore[arg-type]


def range_text(meta: typing.Mapping[str, Any]) -> str:
    """Human-readable allowed range of a field, e.g. ``>= 0 and < 1``."""
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        v = meta.get(key)
        if v is not None:
            parts.append(f"{sym} {v}" if isinstance(v, int) else f"{sym} {v:g}")
    if meta.get("choices"):
        parts.append("one of " + ", ".join(c or '""' for c in meta["choices"]))
    return " and ".join(parts) if parts else "any"


def check_range(value: float, meta: typing.Mapping[str, Any]) -> bool:
    """True when ``value`` lies in the range the metadata allows."""
    if not math.isfinite(value):
        return False
    if meta.get("gt") is not None and not value > meta["gt"]:
        return False
    if meta.get("ge") is not None and not value >= meta["ge"]:
        return False
    if meta.get("lt") is not None and not value < meta["lt"]:
        return False
    return not (meta.get("le") is not None and not value <= meta["le"])


def _fail(source: str, path: str, value: Any, unit: str, why: str) -> ConfigError:
    shown = f"{value!r}" if not isinstance(value, (int, float)) else f"{value:g}"
    unit_txt = f" {unit}" if unit else ""
    return ConfigError(f"{source}: {path} = {shown}{unit_txt} {why}")


def _convert(tp: Any, value: Any, source: str, path: str, meta: typing.Mapping[str, Any]) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    unit = meta.get("unit", "")
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(inner[0], value, source, path, meta)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return build(tp, value, source, path)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise _fail(source, path, value, unit, "must be a list")
        lo, hi = meta.get("min_items"), meta.get("max_items")
        if (lo is not None and len(value) < lo) or (hi is not None and len(value) > hi):
            raise ConfigError(f"{source}: {path} has {len(value)} items (allowed: {lo or 0} to {hi or 'any'})")
        item_tp = args[0]
        return tuple(_convert(item_tp, v, source, f"{path}[{i}]", meta) for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise _fail(source, path, value, unit, "must be a mapping")
        return {str(k): _convert(args[1], v, source, f"{path}.{k}", meta) for k, v in value.items()}
    if tp is float:
        # (yaml_input reads 2.7e6 as a number, as YAML 1.2 does: a quoted '2.7e6' is a string, refused here)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(source, path, value, unit, f"must be a number (allowed: {range_text(meta)})")
        try:
            fval = float(value)
        except OverflowError:  # an integer beyond any float (10**400)
            raise _fail(source, path, f"{str(value)[:12]}... ({len(str(value))} digits)", unit,
                        f"is out of range (allowed: {range_text(meta)})") from None
        if not check_range(fval, meta):
            raise _fail(source, path, fval, unit, f"is out of range (allowed: {range_text(meta)})")
        return fval
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _fail(source, path, value, unit, f"must be an integer (allowed: {range_text(meta)})")
        if not check_range(float(value), meta):
            raise _fail(source, path, value, unit, f"is out of range (allowed: {range_text(meta)})")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise _fail(source, path, value, unit, "must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise _fail(source, path, value, unit, "must be a string")
        if meta.get("choices") and value not in meta["choices"]:
            raise _fail(source, path, value, unit, f"is not allowed (allowed: {range_text(meta)})")
        return value
    raise TypeError(f"unsupported parameter type {tp!r} at {path}")  # programming error


def build(cls: type[T], data: Any, source: str = "<mapping>", path: str = "") -> T:
    """Build the parameter dataclass ``cls`` from ``data``.

    Parameters
    ----------
    cls : type
        A dataclass whose fields are declared with :func:`param`.
    data : mapping
        The values, e.g. one section of a YAML file. Missing keys take the field
        defaults; unknown keys are rejected.
    source : str
        Name of the file (or other origin) quoted in error messages.
    path : str
        Dotted key path of ``data`` inside the file, quoted in error messages.

    Raises
    ------
    ConfigError
        For an unknown key, a missing required key, a wrong type or a value out of range.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {path or '<top>'} must be a mapping, got {type(data).__name__}")
    fields, hints = _known(cls, data, source, path), _hints(cast(type, cls))
    kwargs = {}
    for name, f in fields.items():
        sub = f"{path}.{name}" if path else name
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], source, sub, f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{source}: missing required key {sub}")
    return _made(lambda: cls(**kwargs), source, path)


def with_values(params: T, values: dict[str, Any], source: str = "<mapping>", path: str = "") -> T:
    """``params`` with ``values`` in place of its own, each checked as :func:`build` checks it, and the
    cross-field checks made again: :func:`build`'s answer on the mapping ``params`` came from with ``values``
    added, without converting every other field again (the offline analysis adds what the bag says).

    The same ``params`` object, values (:func:`~carbody_monitor.kept.values_key`), source and path give the answer
    made before, immutable (see :func:`~carbody_monitor.kept.built_once`): the fleet adds the same values to the
    same parameters at every bag (52 µs to make the answer, 6 µs to fetch it). Kept by the object's identity, not
    its value: hashing ~60 fields costs half of making it again."""
    given = values_key(values)
    key = (id(params), given, source, path) if given is not None else None
    kept = _WITH.get(key)  # None is never a key
    if kept is not None and kept[0] is params:  # the entry holds its params: their id is not reused while kept
        return cast(T, kept[1])
    got = _with_values(params, values, source, path)
    if key is not None:
        keep(_WITH, key, (params, got))
    return got


def _with_values(params: T, values: dict[str, Any], source: str, path: str) -> T:
    cls = type(params)
    fields = _known(cls, values, source, path)
    hints = _hints(cast(type, cls))
    kwargs = {n: _convert(hints[n], v, source, f"{path}.{n}" if path else n, fields[n].metadata)
              for n, v in values.items()}
    return _made(lambda: dataclasses.replace(params, **kwargs), source, path)  # type: ignore[type-var]


def _known(cls: Any, data: dict[str, Any], source: str, path: str) -> dict[str, dataclasses.Field[Any]]:
    """The fields of ``cls``, by name; a key of ``data`` that is none of them is a ConfigError."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        where = f"{path}." if path else ""
        raise ConfigError(f"{source}: unknown key {where}{unknown[0]} (allowed keys: {', '.join(sorted(fields))})")
    return fields


def _made(make: Callable[[], T], source: str, path: str) -> T:
    """``make()``, its ``__post_init__`` cross-field checks' ValueError a ConfigError naming the file."""
    try:
        return make()
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(f"{source}: {path or '<top>'}: {exc}") from exc


_WITH: dict[tuple[Any, ...] | None, tuple[Any, Any]] = {}  #: what :func:`with_values` made: (params, answer)


@functools.lru_cache(maxsize=256)
def _hints(cls: type) -> dict[str, Any]:
    """The resolved annotations of a settings class (resolving them compiles each one: once per class)."""
    return typing.get_type_hints(cls)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML file into a mapping, with one-line errors (see :mod:`carbody_monitor.yaml_input`).

    A file read before and not changed since (same modification time and size) is not parsed again: a copy of
    its mapping is returned (the fleet reads the same parameter files for every bag;
    :func:`~carbody_monitor.kept.built_once`)."""
    p = Path(path)
    return copy.deepcopy(built_once(("mapping",), p, lambda: _mapping(p)))


def _mapping(p: Path) -> dict[str, Any]:
    data = yaml_input.read(p)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: top level must be a mapping, got {type(data).__name__}")
    return data


def ros_section(data: dict[str, Any], source: str, node: str) -> dict[str, Any]:
    """The ``ros__parameters`` mapping of ``node`` in a ROS 2 parameter file.

    Accepted keys, as rcl's parameter-file parser matches them for a node of any namespace:
    ``/**/<node>``, ``/**``, ``<node>`` and ``/<node>`` (the last two match only a node without a
    namespace in ROS itself; the shipped files use ``/**/<node>``). Sections that match are merged
    in that order of increasing precedence: ``/**`` first, then the node's own.
    """
    keys = ("/**", f"/**/{node}", node, f"/{node}")
    found = [k for k in keys if k in data]
    if not found:
        raise ConfigError(
            f"{source}: no '/**/{node}: ros__parameters:' section (found: {', '.join(map(str, data)) or 'nothing'})"
        )
    merged: dict[str, Any] = {}
    for key in found:
        sec = data[key]
        if not isinstance(sec, dict) or "ros__parameters" not in sec:
            raise ConfigError(f"{source}: {key} must hold a ros__parameters mapping")
        params = sec["ros__parameters"]
        if params is not None and not isinstance(params, dict):
            raise ConfigError(f"{source}: {key}.ros__parameters must be a mapping, got {type(params).__name__}")
        merged.update(params or {})
    return merged


def load_node_params(cls: type[T], path: str | Path, node: str, overrides: dict[str, Any] | None = None) -> T:
    """A node's parameter dataclass from a ROS 2 parameter file, validated (one-line errors); the one built before
    for the same file, section and overrides while the file is unchanged
    (:func:`~carbody_monitor.kept.built_once`)."""

    def make() -> T:
        data = ros_section(load_yaml(path), str(path), node)
        data.update(overrides or {})
        return build(cls, data, source=str(path), path=f"/**/{node}.ros__parameters")

    given = values_key(overrides or {})
    return built_once((cls, str(path), node, given) if given is not None else None, path, make)


def node_params_yaml(node: str, params: Any) -> str:
    """A ROS 2 parameter file (``/**/<node>: ros__parameters:``) holding every field of a parameter dataclass.

    Read back by :func:`load_node_params` and by rcl (``--ros-args --params-file``) alike.
    """
    import yaml

    values = {}
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        values[f.name] = list(v) if isinstance(v, tuple) else ("" if v is None else v)
    return str(yaml.safe_dump({f"/**/{node}": {"ros__parameters": values}}, sort_keys=False))
