"""rosbag2 Jazzy's YAML decode rules (rosbag2_storage ``yaml.hpp``, ``qos.cpp``) on a composed YAML tree.

yaml-cpp's semantics restated: untyped scalars converted by the type each field asks for (``as<uint64_t>``,
``as<int>``, ``as<bool>``, ``as<std::string>``), a missing key its ``InvalidNode``; the QoS enum names of
metadata version 9 and the numbers of versions 4-8. Used by :mod:`carbody_monitor.bag.rosbag2_rules`.
"""

from __future__ import annotations

import re

import yaml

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


class RuleViolationError(Exception):
    """One decode failure (yaml-cpp would throw; rosbag2 refuses the bag)."""


class Decoder:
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
            raise RuleViolationError(f"{path}: not a map (yaml-cpp InvalidNode for key {key!r})")
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v
        raise RuleViolationError(f"{path}.{key}: missing (yaml-cpp InvalidNode)")

    def string(self, node: yaml.Node, path: str) -> str:
        if self._is_null(node):
            return "null"  # yaml-cpp as<std::string>() of a Null node
        if not isinstance(node, yaml.ScalarNode):
            raise RuleViolationError(f"{path}: a {kind_of(node)} where as<std::string> needs a scalar")
        return str(node.value)

    def integer(self, node: yaml.Node, path: str, lo: int, hi: int, what: str) -> int:
        text = self.string(node, path)
        pattern = _UINT if lo >= 0 else _INT
        if not pattern.match(text):
            raise RuleViolationError(f"{path}: {text!r} is not an {what} (yaml-cpp TypedBadConversion)")
        value = int(text, 16) if text.startswith("0x") else int(text)
        if not lo <= value <= hi:
            raise RuleViolationError(f"{path}: {value} outside {what} range [{lo}, {hi}]")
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
        raise RuleViolationError(f"{path}: {text!r} is not a bool (yaml-cpp TypedBadConversion)")

    def sequence(self, node: yaml.Node, path: str) -> list[yaml.Node]:
        if not isinstance(node, yaml.SequenceNode):
            raise RuleViolationError(
                f"{path}: a {kind_of(node)} where rosbag2 needs a YAML sequence (decode returns false)"
            )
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
                raise RuleViolationError(f"{path}.history: {history!r} (rmw accepts {', '.join(HISTORY)})")
            for name, allowed in policies:
                value = self.string(self.key(node, name, path), f"{path}.{name}")
                if value not in allowed:
                    raise RuleViolationError(f"{path}.{name}: {value!r} (rmw accepts {', '.join(allowed)})")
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
            raise RuleViolationError(str(exc)) from None
        if node is None:
            raise RuleViolationError(f"{path}: empty YAML document where a sequence is needed")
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
        except RuleViolationError as exc:
            self.problems.append(f"{self.where}: {exc}")
            return None


def kind_of(node: yaml.Node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "map"
    return "sequence" if isinstance(node, yaml.SequenceNode) else "scalar"


def compose(text: str | bytes, where: str, problems: list[str]) -> yaml.Node | None:
    """The node tree through the project's guarded YAML reading (encoding, nesting, alias expansion)."""
    try:
        node = yaml_input.compose(text, where)
    except ConfigError as exc:
        problems.append(f"refused before decoding: {exc}")
        return None
    if node is None:
        problems.append(f"{where}: empty")
    return node


