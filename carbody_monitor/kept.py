"""What is built once and handed out again: objects built from files, kept by key and file version, and the
exact keys of override values.

Why: the fleet builds the same parameters and catalogue, and adds the same values to them, for every bag of an
archive (:func:`built_once`, :func:`~carbody_monitor.schema.with_values`). Each store keeps at most
:data:`KEPT` entries, the oldest dropped first.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

T = TypeVar("T")

KEPT = 64  #: entries a store keeps at most, the oldest dropped first
_BUILT: dict[tuple[Any, ...], Any] = {}  #: what was built from files (:func:`built_once`), by key and file version


def keep(store: dict[Any, Any], key: Any, value: Any) -> Any:
    """``value`` kept in ``store`` under ``key``, the oldest entry dropped when it holds :data:`KEPT`."""
    if len(store) >= KEPT:
        store.pop(next(iter(store)))
    store[key] = value
    return value


def file_key(p: Path) -> tuple[str, int, int] | None:
    """A file's identity and version: (resolved path, modification time ns, size); None when it cannot be
    stat'ed (the reader names the problem)."""
    try:
        st = p.stat()
        return str(p.resolve()), st.st_mtime_ns, st.st_size
    except OSError:
        return None


def values_key(values: dict[str, Any]) -> tuple[tuple[str, Any], ...] | None:
    """An exact, hashable key of override values, by name in any order (:func:`_frozen`); None when one has none."""
    given = tuple((str(k), _frozen(v)) for k, v in sorted(values.items(), key=lambda kv: str(kv[0])))
    return given if all(v is not None for _, v in given) else None


def _frozen(v: Any) -> Any:
    """An exact, hashable stand-in for an override value (type and repr); None for a type it does not cover."""
    if type(v) in (type(None), bool, int, float, str):  # exact types: a subclass may print or compare otherwise
        return type(v).__name__, repr(v)
    if type(v) in (list, tuple):
        items = tuple(_frozen(x) for x in v)
        return None if None in items else (type(v).__name__, items)
    return None


def built_once(key: tuple[Any, ...] | None, path: str | Path, make: Callable[[], T]) -> T:
    """``make()``, kept by ``key`` and the identity of the file ``path`` it reads (:func:`file_key`): built
    from a file read before and not changed since, it is the object built then. Why: the fleet builds the same
    parameters and catalogue for every bag (0.57 ms of each: their checks and a copy of the file's mapping). What
    is kept is handed out as it is: only for immutable objects (frozen dataclasses of scalars and tuples, as every
    parameter class here is), or for a caller that copies it (:func:`~carbody_monitor.schema.load_yaml`'s
    mappings); ``key`` None: built every time. A build that fails is not kept, and fails again with its message."""
    if key is None or (f := file_key(Path(path))) is None:
        return make()
    full = (*key, f)
    got = _BUILT.get(full)
    return cast(T, keep(_BUILT, full, make()) if got is None else got)
