"""YAML from users and from bags, read so that no input can crash, hang or mislead the reader.

Every YAML the project reads from outside — configuration files, ``metadata.yaml``, the QoS strings of
MCAP channels, the vehicle configuration embedded in a bag — goes through :func:`parse`, which

* decodes UTF-8 with a one-line error naming the first bad byte (a Latin-1 or binary file);
* refuses nesting deeper than :data:`MAX_DEPTH` before building anything (PyYAML's composer recurses, so a
  5000-deep file would end in RecursionError);
* refuses documents whose aliases expand to more than :data:`MAX_NODES` nodes (the "billion laughs");
* reads ``1e3`` as a number as YAML 1.2 does (PyYAML's YAML 1.1 rules read it as a string), so that a
  quoted ``'1e3'`` can be refused as the string it is.

Errors are :class:`~carbody_monitor.errors.ConfigError` with the source named.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from carbody_monitor.errors import ConfigError

MAX_DEPTH = 64
MAX_NODES = 200_000
MAX_BYTES = 16 * 1024 * 1024  #: a configuration file larger than this is refused before it is read


class Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 exponent floats (``1e3``, ``-2E-5``)."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9]+(\.[0-9]*)?[eE][-+]?[0-9]+$"), list("-+0123456789")
)

_TAGS: dict[tuple[str, Any], str] = {}  #: resolved tags of short plain scalars, by (text, implicit)
_TAG_TEXT, _TAGS_KEPT = 64, 4096  #: the longest text whose tag is kept, and how many are kept at most

#: The scanner and parser of libyaml when PyYAML has it (the same events and nodes, and the same resolver
#: as :class:`Loader`): the pure-Python scanner was most of the time of analysing a short bag, which
#: holds its vehicle configuration as YAML (fleet analysis: ~60 % of a 20 s bag).
if getattr(yaml, "__with_libyaml__", False):

    class FastLoader(yaml.CSafeLoader):  # type: ignore[misc,name-defined]
        """libyaml's parser with :class:`Loader`'s YAML 1.2 floats, and the tags of short plain scalars kept.

        Why kept: libyaml hands every scalar to the resolver, PyYAML's Python code (a regex per candidate tag),
        and the words of a bag's ``metadata.yaml`` and QoS strings repeat (``sec``, ``0``, ``keep_last``): a
        fifth of composing a fleet bag's ``metadata.yaml`` (0.55-0.68 ms, 0.45-0.56 ms with them kept). A
        scalar's tag is a function of its text and implicitness alone while no path resolver is added, as none
        is here.
        """

        def resolve(self, kind: Any, value: Any, implicit: Any) -> Any:
            if kind is not yaml.ScalarNode or len(value) > _TAG_TEXT or self.yaml_path_resolvers:
                return super().resolve(kind, value, implicit)
            key = (value, implicit)
            tag = _TAGS.get(key)
            if tag is None:
                if len(_TAGS) >= _TAGS_KEPT:
                    _TAGS.clear()
                tag = _TAGS[key] = super().resolve(kind, value, implicit)
            return tag

    FastLoader.yaml_implicit_resolvers = Loader.yaml_implicit_resolvers
    PARSER: Any = FastLoader
else:  # pragma: no cover - PyYAML without libyaml
    PARSER = Loader


def _expanded(node: yaml.Node, memo: dict[int, int], source: str) -> int:
    key = id(node)
    if key in memo:
        return memo[key]
    n = 1
    if isinstance(node, yaml.SequenceNode):
        n += sum(_expanded(v, memo, source) for v in node.value)
    elif isinstance(node, yaml.MappingNode):
        n += sum(_expanded(k, memo, source) + _expanded(v, memo, source) for k, v in node.value)
    if n > MAX_NODES:
        raise _too_many(source)
    memo[key] = n
    return n


def compose(text: str | bytes, source: str) -> yaml.Node | None:
    """The checked node tree of one YAML document (None when empty), before any value is built.

    For readers that need YAML as its nodes (untyped scalars), like the rosbag2 rules; :func:`parse`
    builds the values from it.
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(
                f"{source}: not UTF-8 text (byte 0x{text[exc.start]:02x} at offset {exc.start}); "
                "save the file as UTF-8"
            ) from None
    if "\x00" in text:
        raise ConfigError(f"{source}: not a text file (NUL byte at offset {text.index(chr(0))})")
    try:
        if PARSER is Loader:  # PyYAML's own composer recurses: the depth is counted on the events first
            _check_event_depth(text, source)
        node = yaml.compose(text, Loader=PARSER)
    except yaml.YAMLError as exc:
        if "maximum nesting depth" in str(exc):  # libyaml's own limit (1000) stops it before our count
            mark = getattr(exc, "problem_mark", None)
            line = mark.line + 1 if mark is not None else "?"
            raise ConfigError(f"{source}: nesting deeper than {MAX_DEPTH} levels at line {line}; refused") from None
        raise _malformed(exc, source) from None
    # libyaml composes up to its own limit (1000 levels): the depth counted on the nodes, which also counts them
    # (a tree's expanded size); with an alias the expansion is counted as such
    if node is not None and (PARSER is Loader or _check_node_depth(node, source)):
        _expanded(node, {}, source)
    return node


def _too_many(source: str) -> ConfigError:
    return ConfigError(f"{source}: the YAML expands to more than {MAX_NODES} nodes (aliases); refused")


def _deep(line: object, source: str) -> ConfigError:
    return ConfigError(f"{source}: nesting deeper than {MAX_DEPTH} levels at line {line}; refused")


def _check_event_depth(text: str, source: str) -> None:
    """Refuse nesting deeper than :data:`MAX_DEPTH`, counted on the parser's events."""
    depth = 0
    for event in yaml.parse(text, Loader=PARSER):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise _deep(event.start_mark.line + 1 if event.start_mark is not None else "?", source)
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def _check_node_depth(root: yaml.Node, source: str) -> bool:
    """The same refusal on a composed tree, walked in document order without recursion (the first collection
    too deep is the one the events would name). Also refuses a tree of more than :data:`MAX_NODES` nodes as
    :func:`_expanded` does; returns whether a collection repeats (an alias), whose expansion this does not
    count."""
    stack: list[tuple[yaml.Node, int]] = [(root, 1)]
    seen: set[int] = set()
    nodes, repeats = 0, False
    while stack:
        node, depth = stack.pop()
        nodes += 1
        if not isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            continue
        if id(node) in seen:  # an alias repeats a collection already walked (and counted where it first appeared)
            repeats = True
            continue
        seen.add(id(node))
        if depth > MAX_DEPTH:
            raise _deep(node.start_mark.line + 1 if node.start_mark is not None else "?", source)
        children = [c for kv in node.value for c in kv] if isinstance(node, yaml.MappingNode) else node.value
        stack.extend((c, depth + 1) for c in reversed(children))
    if nodes > MAX_NODES and not repeats:
        raise _too_many(source)
    return repeats


_STR, _MAP, _SEQ = "tag:yaml.org,2002:str", "tag:yaml.org,2002:map", "tag:yaml.org,2002:seq"
_SAFE = yaml.constructor.SafeConstructor()  #: only its scalar methods are called (they keep no state)
#: the scalar tags built here, by PyYAML's own SafeConstructor methods; any other tag (timestamp, binary, set,
#: omap, a local tag) leaves the document to PyYAML's constructor
_SCALAR = {
    "tag:yaml.org,2002:int": _SAFE.construct_yaml_int, "tag:yaml.org,2002:float": _SAFE.construct_yaml_float,
    "tag:yaml.org,2002:bool": _SAFE.construct_yaml_bool, "tag:yaml.org,2002:null": _SAFE.construct_yaml_null,
}


class _NotPlainError(Exception):
    """A node :func:`_plain` leaves to PyYAML's constructor."""


def _plain(node: yaml.Node, seen: set[int]) -> Any:
    """The value of a tree of plain nodes (strings, numbers, booleans, nulls, maps with scalar keys, lists),
    as PyYAML's SafeConstructor builds it (a later duplicate key wins, as there).

    Why not PyYAML's constructor: it builds every collection through a generator, a recursion guard and a
    memo of constructed objects: 0.57-0.63 ms of a fleet bag's ``metadata.yaml``, against 0.14-0.23 ms here
    (read whole: 1.6-2.1 ms before, 1.0-1.5 ms now, with the one walk of :func:`_check_node_depth`). A node
    met twice (an alias), a merge key, a key that is not a scalar or any other tag raises
    :class:`_NotPlainError`, and :func:`parse` gives the document to PyYAML's constructor instead."""
    if id(node) in seen:
        raise _NotPlainError
    seen.add(id(node))
    tag = node.tag
    if isinstance(node, yaml.ScalarNode):
        if tag == _STR:
            return node.value
        build = _SCALAR.get(tag)
        if build is None:
            raise _NotPlainError
        return build(node)
    if isinstance(node, yaml.MappingNode) and tag == _MAP:
        out = {}
        for k, v in node.value:
            if not isinstance(k, yaml.ScalarNode) or k.tag == "tag:yaml.org,2002:merge":
                raise _NotPlainError
            out[_plain(k, seen)] = _plain(v, seen)
        return out
    if isinstance(node, yaml.SequenceNode) and tag == _SEQ:
        return [_plain(v, seen) for v in node.value]
    raise _NotPlainError


def parse(text: str | bytes, source: str) -> Any:
    """The value of one YAML document, checked as the module says; ``None`` for an empty document."""
    node = compose(text, source)
    if node is None:
        return None
    try:
        return _plain(node, set())
    except (_NotPlainError, yaml.YAMLError, ValueError, KeyError):  # PyYAML's constructor decides (and names errors)
        pass
    loader = Loader("")
    try:
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise _malformed(exc, source) from None
    finally:
        loader.dispose()


def _malformed(exc: yaml.YAMLError, source: str) -> ConfigError:
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = getattr(exc, "problem", None) or type(exc).__name__
    return ConfigError(f"{source}: malformed YAML{where}: {problem}")


def read_bytes(path: str | Path, limit: int | None = None) -> bytes:
    """The bytes of a user's file, bounded: a regular file of at most ``limit`` bytes (:data:`MAX_BYTES`);
    a device (``/dev/zero``), a FIFO or a socket is refused before anything is read (they never end).

    Raises
    ------
    ConfigError
        One line naming the file and why.
    """
    import os
    import stat

    p = Path(path)
    cap = MAX_BYTES if limit is None else limit
    try:
        st = os.stat(p)
        if stat.S_ISDIR(st.st_mode):
            raise ConfigError(f"{p}: is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{p}: not a regular file (a device, FIFO or socket); give a file")
        if st.st_size > cap:
            raise ConfigError(f"{p}: {st.st_size} bytes (allowed: at most {cap})")
        with open(p, "rb") as f:
            data = f.read(cap + 1)
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if len(data) > cap:
        raise ConfigError(f"{p}: more than {cap} bytes; refused")
    return data


def read(path: str | Path) -> Any:
    """:func:`parse` of a file, with one-line errors for a missing, unreadable or unbounded file."""
    return parse(read_bytes(path), str(path))
