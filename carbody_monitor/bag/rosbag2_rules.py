"""Does rosbag2 (Jazzy) read this bag?  Its decode rules, restated in Python.

``ros2 bag info/play`` parse a bag in two places, and refuse it when either fails:

* ``metadata.yaml`` — rosbag2_storage ``src/rosbag2_storage/metadata_io.cpp``, ``MetadataIo::read_metadata``:
  ``YAML::LoadFile`` then ``yaml_file["rosbag2_bagfile_information"].as<BagMetadata>()``; any YAML exception
  ends in "Exception on parsing info file".
* each MCAP file — rosbag2_storage_mcap ``src/mcap_storage.cpp``, ``MCAPStorage::read_metadata``: every
  metadata record named ``rosbag2`` holds ``serialized_metadata``, decoded with
  ``YAML::convert<BagMetadata>::decode`` (the map itself, ``version`` at the top); the ``Statistics`` record
  is required (``statistics().value()``); every channel needs its schema, and its ``offered_qos_profiles``
  metadata is a YAML *string* decoded by ``to_rclcpp_qos_vector`` (``src/rosbag2_storage/qos.cpp``) with the
  version of that record (8 when there is none).

The per-field rules are those of rosbag2_storage ``include/rosbag2_storage/yaml.hpp`` (``convert<BagMetadata>``,
``convert<TopicInformation>``, ``convert<TopicMetadata>``, ``convert<FileInformation>``, the duration and
time-point converters) and ``src/rosbag2_storage/qos.cpp`` (``convert<rclcpp::QoS>::decode``, the rmw policy
converters, ``convert<std::vector<rclcpp::QoS>>::decode``, which returns false for a non-sequence). The YAML
is inspected as yaml-cpp sees it: untyped scalars, converted by the type the field asks for
(``as<uint64_t>``, ``as<int>``, ``as<bool>``, ``as<std::string>``); a missing key is yaml-cpp's
``InvalidNode``. Written from reading those sources (branch ``jazzy``); no code is taken from them.

The checker reports every problem it finds (a list of one-line strings), so a test can name them all.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.records import Metadata

from carbody_monitor import yaml_input
from carbody_monitor.errors import ConfigError

# rmw/src/qos_string_conversions.c (the names rmw_qos_*_policy_from_str accepts), plus "unknown", which
# rosbag2's own encoder writes for *_UNKNOWN (qos.cpp; the history of a discovered publisher is unknown). Any
# other string silently becomes *_UNKNOWN too, so a typo is a bag rosbag2 cannot replay as recorded.
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "best_available", "unknown")
DURABILITY = ("system_default", "transient_local", "volatile", "best_available", "unknown")
LIVELINESS = ("system_default", "automatic", "manual_by_topic", "best_available", "unknown")

# yaml-cpp's convert<bool> (node/convert.cpp, IsFlexibleCase on these words)
_TRUE = {"y", "yes", "true", "on"}
_FALSE = {"n", "no", "false", "off"}
_NULL = {"", "~", "null", "Null", "NULL"}
_UINT = re.compile(r"^\+?[0-9]+$|^0x[0-9a-fA-F]+$")
_INT = re.compile(r"^[-+]?[0-9]+$|^0x[0-9a-fA-F]+$")

META_KEY = "rosbag2_bagfile_information"
RECORD = "rosbag2"


class _DecodeError(Exception):
    """One decode failure (yaml-cpp would throw; rosbag2 refuses the bag)."""


class _Decoder:
    """Walks a composed YAML node tree with yaml-cpp's conversion rules, collecting failures."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.problems: list[str] = []

    # -------------------------------------------------------------- scalars
    @staticmethod
    def _is_null(node: yaml.Node) -> bool:
        return isinstance(node, yaml.ScalarNode) and node.style is None and node.value in _NULL

    def key(self, node: yaml.Node, key: str, path: str) -> yaml.Node:
        if not isinstance(node, yaml.MappingNode):
            raise _DecodeError(f"{path}: not a map (yaml-cpp InvalidNode for key {key!r})")
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v
        raise _DecodeError(f"{path}.{key}: missing (yaml-cpp InvalidNode)")

    def string(self, node: yaml.Node, path: str) -> str:
        if self._is_null(node):
            return "null"  # yaml-cpp as<std::string>() of a Null node
        if not isinstance(node, yaml.ScalarNode):
            raise _DecodeError(f"{path}: a {_kind(node)} where as<std::string> needs a scalar")
        return str(node.value)

    def integer(self, node: yaml.Node, path: str, lo: int, hi: int, what: str) -> int:
        text = self.string(node, path)
        pattern = _UINT if lo >= 0 else _INT
        if not pattern.match(text):
            raise _DecodeError(f"{path}: {text!r} is not an {what} (yaml-cpp TypedBadConversion)")
        value = int(text, 16) if text.startswith("0x") else int(text)
        if not lo <= value <= hi:
            raise _DecodeError(f"{path}: {value} outside {what} range [{lo}, {hi}]")
        return value

    def uint64(self, node: yaml.Node, path: str) -> int:
        return self.integer(node, path, 0, 2**64 - 1, "uint64")

    def int32(self, node: yaml.Node, path: str) -> int:
        return self.integer(node, path, -(2**31), 2**31 - 1, "int")

    def boolean(self, node: yaml.Node, path: str) -> bool:
        text = self.string(node, path)
        if text.lower() in _TRUE and text in (text.lower(), text.upper(), text.capitalize()):
            return True
        if text.lower() in _FALSE and text in (text.lower(), text.upper(), text.capitalize()):
            return False
        raise _DecodeError(f"{path}: {text!r} is not a bool (yaml-cpp TypedBadConversion)")

    def sequence(self, node: yaml.Node, path: str) -> list[yaml.Node]:
        if not isinstance(node, yaml.SequenceNode):
            raise _DecodeError(f"{path}: a {_kind(node)} where rosbag2 needs a YAML sequence (decode returns false)")
        return list(node.value)

    # -------------------------------------------------------------- rosbag2 types
    def nanoseconds(self, node: yaml.Node, path: str) -> int:  # convert<std::chrono::nanoseconds>
        return self.uint64(self.key(node, "nanoseconds", path), f"{path}.nanoseconds")

    def time_point(self, node: yaml.Node, path: str) -> int:  # convert<time_point<high_resolution_clock>>
        return self.uint64(self.key(node, "nanoseconds_since_epoch", path), f"{path}.nanoseconds_since_epoch")

    def rmw_time(self, node: yaml.Node, path: str) -> None:  # convert<rmw_time_t>
        self.uint64(self.key(node, "sec", path), f"{path}.sec")
        self.uint64(self.key(node, "nsec", path), f"{path}.nsec")

    def qos(self, node: yaml.Node, path: str) -> None:  # convert<rclcpp::QoS>::decode
        history = self.string(self.key(node, "history", path), f"{path}.history")
        numeric = _INT.match(history) is not None and 0 <= int(history, 0) <= 3  # the version-8 auto-detect
        policies = (("reliability", RELIABILITY), ("durability", DURABILITY), ("liveliness", LIVELINESS))
        if numeric:
            for name, _ in policies:
                self.int32(self.key(node, name, path), f"{path}.{name}")
        else:
            if history not in HISTORY:
                raise _DecodeError(f"{path}.history: {history!r} (rmw accepts {', '.join(HISTORY)})")
            for name, allowed in policies:
                value = self.string(self.key(node, name, path), f"{path}.{name}")
                if value not in allowed:
                    raise _DecodeError(f"{path}.{name}: {value!r} (rmw accepts {', '.join(allowed)})")
        if history in ("keep_last", "1"):
            self.int32(self.key(node, "depth", path), f"{path}.depth")
        for name in ("deadline", "lifespan", "liveliness_lease_duration"):
            self.rmw_time(self.key(node, name, path), f"{path}.{name}")
        self.boolean(self.key(node, "avoid_ros_namespace_conventions", path), f"{path}.avoid_ros_namespace_conventions")

    def qos_vector(self, node: yaml.Node, path: str) -> int:  # convert<std::vector<rclcpp::QoS>>::decode
        items = self.sequence(node, path)
        for i, item in enumerate(items):
            self.qos(item, f"{path}[{i}]")
        return len(items)

    def qos_string(self, text: str, path: str) -> int:  # rosbag2_storage::to_rclcpp_qos_vector
        if text == "":
            return 0
        try:
            node = yaml_input.compose(text, path)
        except ConfigError as exc:
            raise _DecodeError(str(exc)) from None
        if node is None:
            raise _DecodeError(f"{path}: empty YAML document where a sequence is needed")
        return self.qos_vector(node, path)

    def topic_metadata(self, node: yaml.Node, path: str, version: int) -> dict[str, str]:
        out = {k: self.string(self.key(node, k, path), f"{path}.{k}") for k in ("name", "type", "serialization_format")}
        qos = self.key(node, "offered_qos_profiles", path) if version >= 4 else None
        if qos is not None and version >= 9:
            self.qos_vector(qos, f"{path}.offered_qos_profiles")
        elif qos is not None:
            self.qos_string(self.string(qos, f"{path}.offered_qos_profiles"), f"{path}.offered_qos_profiles")
        if version >= 7:
            out["type_description_hash"] = self.string(self.key(node, "type_description_hash", path), path)
        return out

    def bag_metadata(self, node: yaml.Node, path: str) -> dict[str, object]:
        """convert<rosbag2_storage::BagMetadata>::decode; returns the fields the cross-checks use."""
        version = self.int32(self.key(node, "version", path), f"{path}.version")
        out: dict[str, object] = {"version": version}
        ident = self.key(node, "storage_identifier", path)
        out["storage_identifier"] = self.string(ident, f"{path}.storage_identifier")
        self.nanoseconds(self.key(node, "duration", path), f"{path}.duration")
        self.time_point(self.key(node, "starting_time", path), f"{path}.starting_time")
        out["message_count"] = self.uint64(self.key(node, "message_count", path), f"{path}.message_count")
        topics = {}
        twmc = self.key(node, "topics_with_message_count", path)
        for i, t in enumerate(self.sequence(twmc, f"{path}.topics_with_message_count")):
            tp = f"{path}.topics_with_message_count[{i}]"
            meta = self.topic_metadata(self.key(t, "topic_metadata", tp), f"{tp}.topic_metadata", version)
            topics[meta["name"]] = (meta, self.uint64(self.key(t, "message_count", tp), f"{tp}.message_count"))
        out["topics"] = topics
        paths = self.sequence(self.key(node, "relative_file_paths", path), f"{path}.relative_file_paths")
        out["relative_file_paths"] = [self.string(p, f"{path}.relative_file_paths[{i}]") for i, p in enumerate(paths)]
        if version >= 3:
            for k in ("compression_format", "compression_mode"):
                self.string(self.key(node, k, path), f"{path}.{k}")
        if version >= 5:
            files = []
            for i, f in enumerate(self.sequence(self.key(node, "files", path), f"{path}.files")):
                fp = f"{path}.files[{i}]"
                files.append(
                    (
                        self.string(self.key(f, "path", fp), f"{fp}.path"),
                        self.uint64(self.key(f, "message_count", fp), f"{fp}.message_count"),
                    )
                )
                self.time_point(self.key(f, "starting_time", fp), f"{fp}.starting_time")
                self.nanoseconds(self.key(f, "duration", fp), f"{fp}.duration")
            out["files"] = files
        if version >= 6:
            custom = self.key(node, "custom_data", path)
            if isinstance(custom, yaml.MappingNode):
                for k, v in custom.value:
                    self.string(k, f"{path}.custom_data (key)")
                    self.string(v, f"{path}.custom_data.{k.value}")
        if version >= 8:
            out["ros_distro"] = self.string(self.key(node, "ros_distro", path), f"{path}.ros_distro")
        return out

    def run(self, fn, *args):  # type: ignore[no-untyped-def]
        try:
            return fn(*args)
        except _DecodeError as exc:
            self.problems.append(f"{self.where}: {exc}")
            return None


def _kind(node: yaml.Node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "map"
    return "sequence" if isinstance(node, yaml.SequenceNode) else "scalar"


def _compose(text: str | bytes, where: str, problems: list[str]) -> yaml.Node | None:
    """The node tree through the project's guarded YAML reading (encoding, nesting, alias expansion)."""
    try:
        node = yaml_input.compose(text, where)
    except ConfigError as exc:
        problems.append(f"refused before decoding: {exc}")
        return None
    if node is None:
        problems.append(f"{where}: empty")
    return node


def check_metadata_yaml(path: Path) -> tuple[list[str], dict[str, object] | None]:
    """``metadata.yaml`` as ``MetadataIo::read_metadata`` decodes it: (problems, decoded fields)."""
    problems: list[str] = []
    try:
        text = path.read_bytes()
    except OSError as exc:
        return [f"{path}: unreadable ({exc.strerror})"], None
    node = _compose(text, str(path), problems)
    if node is None:
        return problems, None
    dec = _Decoder(str(path))
    fields = dec.run(lambda: dec.bag_metadata(dec.key(node, META_KEY, ""), META_KEY))
    return problems + dec.problems, fields


@dataclasses.dataclass
class McapFacts:
    """What one MCAP file holds, for the cross-checks against metadata.yaml."""

    version: int = 8
    channels: dict[str, str] = dataclasses.field(default_factory=dict)  # topic -> schema (message type)
    message_count: int = 0


def check_mcap(path: Path, as_written: bool = True) -> tuple[list[str], McapFacts]:
    """One MCAP file as ``MCAPStorage::read_metadata`` decodes it: (problems, facts).

    ``as_written`` adds what rosbag2's own writer always leaves (``MCAPStorage::create_topic``: one schema per
    type, ``topic_type_hash`` on every channel; ``update_metadata``: a ``rosbag2`` record) — not needed to
    read a bag, but a bag of ours should look like one rosbag2 recorded.
    """
    problems: list[str] = []
    style: list[str] = []
    facts = McapFacts()
    try:
        return _check_mcap(path, as_written, problems, style, facts)
    except Exception as exc:  # the mcap library's own errors on a damaged file: that is the finding
        problems.append(f"{path}: not a readable MCAP file ({type(exc).__name__}: {exc})")
        return problems, facts


def _check_mcap(
    path: Path, as_written: bool, problems: list[str], style: list[str], facts: McapFacts
) -> tuple[list[str], McapFacts]:
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        if header.profile != "ros2":
            style.append(f"{path}: header profile {header.profile!r} (rosbag2 writes 'ros2')")
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            problems.append(f"{path}: no summary Statistics record (MCAPStorage::read_metadata needs it)")
            return problems, facts
        # facts.version starts at 8: read_metadata's workaround when no serialized metadata is present
        records = [m for m in reader.iter_metadata() if isinstance(m, Metadata) and m.name == RECORD]
        if not records:
            style.append(f"{path}: no '{RECORD}' metadata record (rosbag2 writes one, update_metadata)")
        for m in records:
            text = m.metadata.get("serialized_metadata")
            if text is None:
                problems.append(f"{path}: '{RECORD}' record without serialized_metadata")
                continue
            if not text:
                continue
            node = _compose(text, f"{path}: {RECORD}.serialized_metadata", problems)
            if node is None:
                continue
            dec = _Decoder(f"{path}: {RECORD}.serialized_metadata")
            fields = dec.run(dec.bag_metadata, node, "")
            problems += dec.problems
            if fields is not None:
                facts.version = int(fields["version"])  # type: ignore[call-overload]
        names = [s.name for s in summary.schemas.values()]
        for dup in sorted({n for n in names if names.count(n) > 1}):
            style.append(f"{path}: schema {dup} registered {names.count(dup)} times (rosbag2: one per type)")
        for s in summary.schemas.values():
            if s.encoding not in ("ros2msg", "ros2idl"):
                problems.append(f"{path}: schema {s.name} encoding {s.encoding!r} (ros2msg or ros2idl)")
        for cid, ch in summary.channels.items():
            sch = summary.schemas.get(ch.schema_id)
            if sch is None:
                problems.append(f"{path}: channel {ch.topic}: no schema {ch.schema_id} ('Could not find schema')")
                continue
            if ch.message_encoding != "cdr":
                problems.append(f"{path}: channel {ch.topic}: message encoding {ch.message_encoding!r} (cdr)")
            dec = _Decoder(f"{path}: channel {ch.topic}")
            qos_text = ch.metadata.get("offered_qos_profiles", "")
            dec.run(dec.qos_string, qos_text, f"offered_qos_profiles (v{facts.version})")
            problems += dec.problems
            if "topic_type_hash" not in ch.metadata:
                style.append(f"{path}: channel {ch.topic}: no topic_type_hash (create_topic writes it)")
            facts.channels[ch.topic] = sch.name
            facts.message_count += summary.statistics.channel_message_counts.get(cid, 0)
    return problems + (style if as_written else []), facts


def check_bag(path: str | Path, as_written: bool = True) -> list[str]:
    """Every reason rosbag2 Jazzy would refuse (or misread) the bag folder ``path``; empty when it reads it.

    Besides the decode rules, the folder's parts must agree: the files listed exist, the topic list and the
    message counts of ``metadata.yaml`` match the MCAP files' channels and statistics. ``as_written``: see
    :func:`check_mcap`.
    """
    folder = Path(path)
    meta = folder / "metadata.yaml"
    if not meta.is_file():
        return [f"{meta}: missing (ros2 bag info reads it first)"]
    problems, fields = check_metadata_yaml(meta)
    if fields is None:  # nothing to cross-check against; the files still get their own checks
        for f in sorted(folder.glob("*.mcap")):
            problems += check_mcap(f, as_written)[0]
        return problems
    if fields.get("storage_identifier") != "mcap":
        problems.append(f"{meta}: storage_identifier {fields.get('storage_identifier')!r} (this checker: mcap)")
    total = 0
    channels: dict[str, str] = {}
    for rel in fields["relative_file_paths"]:  # type: ignore[attr-defined]
        f = folder / rel
        if not f.is_file():
            problems.append(f"{meta}: relative_file_paths lists {rel}, which does not exist")
            continue
        p, facts = check_mcap(f, as_written)
        problems += p
        total += facts.message_count
        channels.update(facts.channels)
    topics = fields["topics"]
    assert isinstance(topics, dict)
    if set(topics) != set(channels):
        problems.append(f"{meta}: topics {sorted(topics)} but the MCAP channels are {sorted(channels)}")
    for name, (tm, _) in topics.items():
        if name in channels and channels[name] != tm["type"]:
            problems.append(f"{meta}: topic {name} type {tm['type']} but its MCAP schema is {channels[name]}")
    if fields["message_count"] != total:
        problems.append(f"{meta}: message_count {fields['message_count']} but the MCAP statistics count {total}")
    if sum(c for _, c in topics.values()) != fields["message_count"]:
        problems.append(f"{meta}: topic message counts do not add up to message_count")
    files = fields.get("files")
    if isinstance(files, list) and [p for p, _ in files] != fields["relative_file_paths"]:
        problems.append(f"{meta}: files[].path differ from relative_file_paths")
    return problems
