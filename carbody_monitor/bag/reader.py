"""Reading rosbag2 MCAP bags: ours, rosbag2's own, split bags, folders without metadata.yaml.

The MCAP files are read record by record by :mod:`carbody_monitor.bag.mcap_scan`, which needs no
summary section, checks every CRC and resynchronises past damage: a truncated file (a recorder
killed with ``kill -9``), a zeroed or corrupt chunk loses only what it held, and every loss is
counted per topic in :attr:`Bag.losses` and summarised in :attr:`Bag.warnings`, never raised.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import mmap
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from mcap.records import Channel, Message, Metadata, Schema

from carbody_monitor import yaml_input
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.losses import FileLoss, LossReport
from carbody_monitor.bag.mcap_scan import Loss, NotMcapError, scan
from carbody_monitor.bag.mcap_summary import Summary, SummaryOf, metadata_records, read_summary
from carbody_monitor.bag.writer import META_RECORD
from carbody_monitor.contract import CustomKey
from carbody_monitor.errors import ConfigError
from carbody_monitor.wire.qos import Qos, parse_profiles


@dataclasses.dataclass
class TopicMeta:
    name: str
    msgtype: str
    count: int = 0
    qos: list[Qos] = dataclasses.field(default_factory=list)
    schema_encoding: str = ""
    schema_data: bytes = b""


@dataclasses.dataclass(frozen=True)
class RawMessage:
    """One stored message: topic, type, times (ns), publication sequence number, CDR bytes."""

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


def _natural_key(p: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name)]


class Bag:
    """An opened bag (folder or single ``.mcap`` file); iterate :meth:`messages`.

    Raises
    ------
    BagError
        When the path does not exist or holds no MCAP file.
    """

    def __init__(self, path: str | Path, check_crcs: bool = True) -> None:
        self.path = Path(path)
        self.check_crcs = check_crcs
        self.warnings: list[str] = []
        self._losses: dict[tuple[str, int], FileLoss] = {}
        self.metadata: dict[str, Any] = {}
        self._summaries: dict[Path, Summary | None] = {}
        if not self.path.exists():
            raise BagError(f"{self.path}: no such file or folder")
        if self.path.is_file():
            if self.path.suffix != ".mcap":
                raise BagError(f"{self.path}: not a bag (expected a rosbag2 folder or an .mcap file)")
            self.files = [self.path]
        else:
            try:
                files = self._files_from_metadata() or sorted(self.path.glob("*.mcap"), key=_natural_key)
            except OSError as exc:  # a folder that cannot be listed (mode 000), a name too long
                raise BagError(f"{self.path}: cannot be read ({exc.strerror or exc})") from None
            self.files = self._once(files)
            if not self.files:
                raise BagError(f"{self.path}: not a bag (no .mcap file and no usable metadata.yaml)")
        self.topics: dict[str, TopicMeta] = {}
        self.custom_data: dict[str, str] = dict(self._info().get("custom_data") or {})
        self._custom_from_yaml = bool(self.custom_data)  # metadata.yaml is final; else the records, last wins
        self._scan_done = False

    def summary_of(self, f: Path) -> SummaryOf:
        """The summary of the bag's file ``f`` from its map, read once (its topics, its stream description and
        its chunks each ask for it: a fleet bag's set-up read it three times)."""
        def read(mm: mmap.mmap) -> Summary | None:
            if f not in self._summaries:
                self._summaries[f] = read_summary(mm)
            return self._summaries[f]
        return read

    def _once(self, files: list[Path]) -> list[Path]:
        """Each file once: metadata.yaml listing a file twice, or a symlink beside the file it points to,
        would read every message twice. A file that cannot be opened is a BagError naming it."""
        seen: dict[tuple[int, int], Path] = {}
        out = []
        for f in files:
            try:
                st = f.stat()
            except OSError as exc:
                raise BagError(f"{f}: cannot be read ({exc.strerror or exc})") from None
            key = (st.st_dev, st.st_ino)
            if key in seen:
                self.warnings.append(f"{f}: the same file as {seen[key].name} (listed twice or a link); read once")
                continue
            seen[key] = f
            out.append(f)
        return out

    def declared_counts(self) -> dict[str, int]:
        """Messages per topic that metadata.yaml says the bag holds ({} without a usable metadata.yaml)."""
        out: dict[str, int] = {}
        for t in self._info().get("topics_with_message_count") or []:
            try:
                out[str(t["topic_metadata"]["name"])] = int(t["message_count"])
            except (KeyError, TypeError, ValueError):
                continue
        return out

    def _check_counts(self, counts: dict[str, int], want: set[str] | None) -> None:
        """What was read against what metadata.yaml declares: a shortfall that no damaged region explains is a
        loss (a file truncated at a chunk boundary reads cleanly, and only the count tells)."""
        lost = self.lost_by_topic()
        for k, (topic, declared) in enumerate(sorted(self.declared_counts().items())):
            if want is not None and topic not in want:
                continue
            missing = declared - counts.get(topic, 0) - lost.get(topic, 0)
            if missing > 0:
                reason = f"metadata.yaml counts {declared} messages of {topic}, the files hold {counts.get(topic, 0)}"
                self._loss(Path("metadata.yaml"), Loss(-1 - k, 0, reason, topics={topic: missing}))

    # ------------------------------------------------------------------ metadata
    def _info(self) -> dict[str, Any]:
        return dict(self.metadata.get("rosbag2_bagfile_information") or {})

    def _files_from_metadata(self) -> list[Path]:
        meta = self.path / "metadata.yaml"
        if not meta.is_file():
            self.warnings.append(f"{meta}: missing; reading the .mcap files of the folder")
            return []
        try:
            data = yaml_input.read(meta)
        except ConfigError as exc:
            self.warnings.append(f"{exc}; reading the .mcap files of the folder")
            return []
        info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
        if not isinstance(info, dict):
            self.warnings.append(f"{meta}: malformed (no rosbag2_bagfile_information mapping); reading the .mcap files")
            return []
        paths = info.get("relative_file_paths")
        if not isinstance(paths, list) or not all(isinstance(f, str) and f for f in paths):
            shown = f"{paths!r:.60}"
            self.warnings.append(f"{meta}: relative_file_paths = {shown} is no list of names; reading the .mcap files")
            return []
        files = [self.path / f for f in paths]
        if any(Path(f).is_absolute() or ".." in Path(f).parts for f in paths):
            self.warnings.append(f"{meta}: relative_file_paths leave the bag folder; reading the .mcap files")
            return []
        info["custom_data"] = self._typed_custom_data(meta, info.get("custom_data"))
        self.metadata = data
        if info.get("storage_identifier", "mcap") != "mcap":
            raise BagError(f"{self.path}: storage_identifier = {info.get('storage_identifier')!r} (allowed: mcap)")
        missing = [f.name for f in files if not f.is_file()]
        if missing:
            self.warnings.append(f"{meta}: lists missing files {', '.join(missing)}; reading the .mcap files present")
            return []
        return files

    def _typed_custom_data(self, source: Path | str, value: Any) -> dict[str, str]:
        """custom_data as rosbag2 stores it, a string-to-string map; what is not is reported, not used."""
        if value is None:
            return {}
        if not isinstance(value, dict):
            self.warnings.append(f"{source}: custom_data = {value!r:.40} is not a mapping; ignored")
            return {}
        out = {}
        for k, v in value.items():
            if isinstance(v, (str, int, float, bool)) and isinstance(k, (str, int, float, bool)):
                out[str(k)] = str(v)
            else:
                self.warnings.append(f"{source}: custom_data.{k} is a {type(v).__name__}, not a string; ignored")
        return out

    @property
    def version(self) -> int | None:
        v = self._info().get("version")
        return int(v) if isinstance(v, int) else None

    # ------------------------------------------------------------------ records
    @property
    def losses(self) -> list[FileLoss]:
        """Every damaged region met so far, in file order."""
        return list(self._losses.values())

    def lost_by_topic(self) -> dict[str, int]:
        """Messages lost per topic (counted regions only); see :attr:`losses` for the uncounted ones."""
        out: dict[str, int] = {}
        for loss in self._losses.values():
            for t, n in loss.topics.items():
                out[t] = out.get(t, 0) + n
        return out

    def loss_report(self) -> LossReport:
        """What could not be read so far (see :class:`LossReport`)."""
        regions = self.losses
        return LossReport(
            sum(r.total for r in regions if r.counted),
            self.lost_by_topic(),
            sum(1 for r in regions if not r.counted),
            tuple(regions),
        )

    def _loss(self, f: Path, loss: Loss) -> None:
        key = (f.name, loss.offset)
        if key in self._losses:
            return
        fl = FileLoss(f.name, loss.offset, loss.length, loss.reason, dict(loss.topics), loss.counted)
        self._losses[key] = fl
        self.warnings.append(fl.describe())

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Every readable message, file by file, in stored order (optionally only ``topics``)."""
        want = set(topics) if topics is not None else None
        counts: dict[str, int] = {}
        not_mcap: list[str] = []
        for f in self.files:
            schemas: dict[int, Schema] = {}
            channels: dict[int, Channel] = {}
            records = scan(f, self.check_crcs, self.summary_of(f))
            try:  # the magic is checked before the first record: a non-MCAP file fails here
                first = next(records, None)
            except NotMcapError as exc:
                not_mcap.append(str(exc))
                self._loss(f, Loss(0, f.stat().st_size, "not an MCAP file (no MCAP magic)", counted=False))
                continue
            for rec in itertools.chain([first] if first is not None else [], records):
                if isinstance(rec, Message):
                    ch = channels[rec.channel_id]  # the scanner passes no message without its channel
                    if want is not None and ch.topic not in want:
                        continue
                    sch = schemas.get(ch.schema_id)
                    counts[ch.topic] = counts.get(ch.topic, 0) + 1
                    yield RawMessage(
                        ch.topic, sch.name if sch else "", rec.log_time, rec.publish_time, rec.sequence, rec.data
                    )
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                    self._add_topic(rec, schemas.get(rec.schema_id))
                elif isinstance(rec, Metadata):
                    self._metadata_record(rec)
                elif isinstance(rec, Loss):
                    self._loss(f, rec)
        if not_mcap and len(not_mcap) == len(self.files):
            why = not_mcap[0]
            raise BagError(why if len(not_mcap) == 1 else f"{self.path}: no file is an MCAP file ({why})")
        self._check_counts(counts, want)
        if want is None:
            for name, n in counts.items():
                self.topics[name].count = n
            self._scan_done = True

    def _add_topic(self, ch: Channel, sch: Schema | None) -> None:
        if ch.topic in self.topics:
            return
        qos = parse_profiles(ch.metadata.get("offered_qos_profiles", "")) if ch.metadata else []
        self.topics[ch.topic] = TopicMeta(
            ch.topic, sch.name if sch else "", 0, qos, sch.encoding if sch else "", sch.data if sch else b""
        )

    def _metadata_record(self, rec: Metadata) -> None:
        if rec.name == META_RECORD and not self._custom_from_yaml:
            try:
                value = json.loads(rec.metadata.get("custom_data", "{}"))
            except ValueError:
                self.warnings.append(f"{self.path}: unreadable {META_RECORD} metadata record")
                return
            self.custom_data.update(self._typed_custom_data(f"{self.path} ({META_RECORD} record)", value))

    def _topics_from_summaries(self) -> bool:
        """Topics and counts from the files' summary sections, without reading the messages.

        False when a file has no usable summary (a truncated or summary-less file).
        """
        topics: dict[str, TopicMeta] = {}
        for f in self.files:
            try:
                with open(f, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                    summary = self.summary_of(f)(mm)
                    for rec in metadata_records(mm, summary) if summary is not None else ():
                        self._metadata_record(rec)  # custom_data of files without metadata.yaml
            except Exception:  # truncated or corrupt: only a full read can tell what is there
                return False
            if summary is None or summary.statistics is None:
                return False
            for cid, ch in summary.channels.items():
                sch = summary.schemas.get(ch.schema_id)
                if ch.topic not in topics:
                    qos = parse_profiles(ch.metadata.get("offered_qos_profiles", "")) if ch.metadata else []
                    topics[ch.topic] = TopicMeta(
                        ch.topic, sch.name if sch else "", 0, qos, sch.encoding if sch else "", sch.data if sch else b""
                    )
                topics[ch.topic].count += summary.statistics.channel_message_counts.get(cid, 0)
        self.topics = topics
        return True

    def scan(self) -> dict[str, TopicMeta]:
        """Every topic and its message count: from the summaries, else by reading the bag once."""
        if not self._scan_done and not self._topics_from_summaries():
            for _ in self.messages():
                pass
        self._scan_done = True
        return self.topics

    def sample_rate_hz(self) -> float | None:
        """The rate label of ``custom_data`` (Hz), None when absent; a label that is no rate is reported."""
        v = self.custom_data.get(CustomKey.SAMPLE_RATE_HZ)
        if v is None:
            return None
        try:
            fs = float(v)
        except ValueError:
            fs = math.nan
        if not (math.isfinite(fs) and 1.0 <= fs <= 1e6):
            note = f"custom_data {CustomKey.SAMPLE_RATE_HZ} = {v!r:.30} is not a rate (allowed: 1 to 1e6 Hz); ignored"
            if note not in self.warnings:
                self.warnings.append(note)
            return None
        return fs


def open_bag(path: str | Path) -> Bag:
    """Open a bag folder or an ``.mcap`` file."""
    return Bag(path)
