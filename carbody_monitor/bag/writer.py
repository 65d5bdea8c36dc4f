"""Writing rosbag2 bags: MCAP storage, metadata version 9 (ROS 2 Jazzy).

A bag is a folder holding ``<name>_<i>.mcap`` files and ``metadata.yaml``. Each MCAP file is
written the way rosbag2's MCAP storage plugin writes it — profile ``ros2``, schemas in
``ros2msg`` encoding, channels with ``cdr`` encoding and the ``offered_qos_profiles`` channel
metadata — so ``ros2 bag info/play``, Foxglove and PlotJuggler open it. The raw CDR bytes are
stored as given (no re-encoding), by :class:`~carbody_monitor.bag.mcap_writer.McapFileWriter` (the mcap
library's records and layout, messages one by one or a recorder's take at once: :meth:`BagWriter.write_batch`).

Chunks are closed by size as rosbag2's MCAP storage closes them (768 KiB of records,
:data:`~carbody_monitor.bag.mcap_writer.ROSBAG2_CHUNK_SIZE`). Crash safety: a writer that runs on a car (the
recorder, the event archive) also closes and flushes the open chunk at least every ``flush_period_s`` of message
time (and on :meth:`BagWriter.flush`), so a killed writer loses at most that; the
bag's ``custom_data`` and topic list are also stored in an MCAP metadata record at the start of
every file, so :func:`carbody_monitor.bag.recover.recover` can rebuild a bag from the files alone.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml

from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.mcap_writer import ROSBAG2_CHUNK_SIZE, McapFileWriter
from carbody_monitor.contract import CustomKey
from carbody_monitor.wire.qos import Qos, dump_profiles
from carbody_monitor.wire.types import msgdef

ROS_DISTRO = "jazzy"
META_RECORD = "carbody_monitor"  # MCAP metadata record name holding custom_data and topics


@dataclasses.dataclass
class TopicInfo:
    """A topic of the bag being written."""

    name: str
    msgtype: str
    qos: list[Qos]
    definition: str
    type_hash: str
    count: int = 0


@dataclasses.dataclass
class FileInfo:
    path: str
    start_ns: int | None = None
    end_ns: int | None = None
    count: int = 0


class BagWriter:
    """Writes a rosbag2 MCAP bag; use as a context manager.

    Parameters
    ----------
    path : str or Path
        Bag folder to create (must not exist, or be empty).
    compression : {"none", "zstd"}
        Chunk compression (MCAP-level, as rosbag2's ``--storage-preset-profile zstd_fast``).
    split_size_bytes, split_duration_s : int, float
        Start a new file when the current one exceeds this size / duration (0 = never).
    flush_period_s : float
        Close and flush the open chunk at least this often, in message time (s); 0 (default): by ``chunk_size``
        only, as ``ros2 bag record`` does (a batch writer: ``dataset``, ``import``, ``recover``).
    chunk_size : int
        Close a chunk when it holds this many bytes (default rosbag2's, 768 KiB).
    custom_data : dict
        Key–value strings stored in ``metadata.yaml`` (``custom_data``).
    """

    def __init__(
        self,
        path: str | Path,
        compression: str = "none",
        split_size_bytes: int = 0,
        split_duration_s: float = 0.0,
        flush_period_s: float = 0.0,
        chunk_size: int = ROSBAG2_CHUNK_SIZE,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        if compression not in ("none", "zstd"):
            raise BagError(f"compression = {compression!r} (allowed: none, zstd)")
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"{self.path}: output bag folder already exists and is not empty")
        self.path.mkdir(parents=True, exist_ok=True)
        self.compression = "zstd" if compression == "zstd" else ""  # the MCAP chunks' compression
        self.split_size = split_size_bytes
        self.split_ns = int(split_duration_s * 1e9)
        self.flush_ns = int(flush_period_s * 1e9)
        self.chunk_size = chunk_size
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.topics: dict[str, TopicInfo] = {}
        self.files: list[FileInfo] = []
        self._writer: McapFileWriter | None = None
        self._stream: Any = None
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._last_flush_ns: int | None = None
        self.closed = False
        self._open_file()

    # ------------------------------------------------------------------ files
    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self.files)}.mcap"
        self._stream = open(self.path / name, "wb")  # noqa: SIM115 - closed in _close_file
        self._writer = McapFileWriter(self._stream, chunk_size=self.chunk_size, compression=self.compression)
        self._writer.start(profile="ros2", library="carbody_monitor")
        self.files.append(FileInfo(name))
        self._channels = {}
        self._schemas = {}
        self._writer.add_metadata(META_RECORD, self._meta_record())
        for t in self.topics.values():
            self._register(t)

    def _meta_record(self) -> dict[str, str]:
        topics = [{"name": t.name, "type": t.msgtype} for t in self.topics.values()]
        return {"custom_data": json.dumps(self.custom_data), "topics": json.dumps(topics)}

    def _register(self, t: TopicInfo) -> None:
        assert self._writer is not None
        sid = self._schemas.get(t.msgtype)
        if sid is None:  # one schema per message type, as rosbag2's create_topic
            sid = self._writer.add_schema(name=t.msgtype, encoding="ros2msg", data=t.definition.encode())
            self._schemas[t.msgtype] = sid
        # as rosbag2_storage_mcap MCAPStorage::create_topic: the QoS as a YAML *string*, and the type hash
        meta = {"offered_qos_profiles": dump_profiles(t.qos), "topic_type_hash": t.type_hash}
        self._channels[t.name] = self._writer.add_channel(
            topic=t.name, message_encoding="cdr", schema_id=sid, metadata=meta
        )

    def _close_file(self) -> None:
        if self._writer is None:
            return
        # rosbag2_storage_mcap (jazzy) mcap_storage.cpp, MCAPStorage::update_metadata: the record holds the YAML of
        # the BagMetadata map itself (read back by read_metadata through convert<BagMetadata>::decode).
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _dump(self._metadata())})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._writer = None

    # ------------------------------------------------------------------ public
    def set_custom_data(self, key: str, value: str) -> None:
        """Change one ``custom_data`` entry; also recorded at once in the open file (for recovery)."""
        if self.custom_data.get(str(key)) == str(value):
            return
        self.custom_data[str(key)] = str(value)
        if self._writer is not None:
            self._writer.add_metadata(META_RECORD, self._meta_record())

    def add_topic(
        self, topic: str, msgtype: str, qos: list[Qos] | None = None, definition: tuple[str, str] | None = None
    ) -> None:
        """Declare a topic; ``definition`` = (ros2msg text, type hash), default from the Jazzy type store."""
        if topic in self.topics:
            return
        text, digest = definition if definition is not None else msgdef(msgtype)
        info = TopicInfo(topic, msgtype, list(qos or []), text, digest)
        self.topics[topic] = info
        self._register(info)

    def write(self, topic: str, log_time_ns: int, data: bytes | memoryview, sequence: int = 0) -> None:
        """Store one serialized (CDR) message received at ``log_time_ns``."""
        f = self._file_for(topic, log_time_ns)
        assert self._writer is not None
        self._writer.add_message(self._channels[topic], log_time_ns, bytes(data), sequence)
        self._written(topic, f, 1, log_time_ns, log_time_ns)

    def write_batch(self, topic: str, log_times_ns: list[int], datas: list[bytes], sequences: list[int]) -> None:
        """Store a batch of one topic's messages, as :meth:`write` would one by one, but in one call to the MCAP
        writer (a recorder's take). The chunk the batch ends in is closed when the flush period has passed by its
        last message (one by one: by the message that passes it). With a split configured, the messages go one by
        one (each may start a file)."""
        if not datas:
            return
        if self.split_size or self.split_ns:
            for t, d, q in zip(log_times_ns, datas, sequences, strict=True):
                self.write(topic, t, d, q)
            return
        f = self._file_for(topic, log_times_ns[0])
        assert self._writer is not None
        self._writer.add_messages(self._channels[topic], log_times_ns, datas, sequences)
        self._written(topic, f, len(datas), log_times_ns[0], log_times_ns[-1])

    def _file_for(self, topic: str, log_time_ns: int) -> FileInfo:
        """The file the next message goes to (a new one when the split size or duration is reached)."""
        if self.closed:
            raise BagError(f"{self.path}: bag already closed")
        if topic not in self.topics:
            raise BagError(f"{self.path}: topic {topic} was not added before writing")
        f = self.files[-1]
        if f.count and (
            (self.split_size and self.bytes_pending >= self.split_size)
            or (self.split_ns and f.start_ns is not None and log_time_ns - f.start_ns >= self.split_ns)
        ):
            self._close_file()
            self._open_file()
            f = self.files[-1]
        return f

    def _written(self, topic: str, f: FileInfo, n: int, first_ns: int, last_ns: int) -> None:
        """Counts and times after ``n`` messages of ``topic`` (the first written at ``first_ns``, the last at
        ``last_ns``) went to ``f``, the current file; the flush when its period passed."""
        assert self._writer is not None
        self.topics[topic].count += n
        # the file's count and time span are its MCAP writer's statistics
        f.count, f.start_ns, f.end_ns = self._writer.message_count, self._writer.start_ns, self._writer.end_ns
        if self._last_flush_ns is None:  # the period counts from the bag's first message
            self._last_flush_ns = first_ns
        if self.flush_ns and last_ns - self._last_flush_ns >= self.flush_ns:
            self.flush()
            self._last_flush_ns = last_ns

    def flush(self) -> None:
        """Close the open chunk and push it to the disk."""
        if self._writer is not None:
            self._writer.flush()
            self._stream.flush()

    @property
    def bytes_pending(self) -> int:
        """Bytes of the current file so far plus the open chunk's records (an upper bound: before compression)."""
        if self._writer is None or self._stream is None or self._stream.closed:
            return 0
        return self._writer.position + self._writer.pending_bytes

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def _metadata(self) -> dict[str, Any]:
        starts = [f.start_ns for f in self.files if f.start_ns is not None]
        ends = [f.end_ns for f in self.files if f.end_ns is not None]
        start = min(starts) if starts else 0
        end = max(ends) if ends else 0
        comp = self.compression
        return {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.msgtype,
                        "serialization_format": "cdr",
                        # version >= 9: a YAML sequence of QoS maps (rosbag2_storage yaml.hpp,
                        # convert<TopicMetadata>::decode -> convert<std::vector<rclcpp::QoS>>::decode)
                        "offered_qos_profiles": [q.to_dict() for q in t.qos],
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self.topics.values()
            ],
            # MCAP chunk compression is storage-internal: rosbag2 records no bag-level compression
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in self.files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.start_ns or 0},
                    "duration": {"nanoseconds": (f.end_ns or 0) - (f.start_ns or 0)},
                    "message_count": f.count,
                }
                for f in self.files
            ],
            "custom_data": dict(self.custom_data, **({CustomKey.CHUNK_COMPRESSION: comp} if comp else {})),
            "ros_distro": ROS_DISTRO,
        }

    def abandon(self) -> None:
        """Stop after a write failed (a full disk, a vanished folder): release the file, write nothing more.

        The chunks flushed before the failure stay readable on disk (``carbody-monitor bag recover`` makes a
        complete bag of them); finishing the file would need the very writes that just failed.
        """
        if self.closed:
            return
        self.closed = True
        self._writer = None
        with contextlib.suppress(OSError):  # what cannot be written is the open chunk, lost either way
            self._stream.close()

    def close(self) -> None:
        """Finish the current file and write ``metadata.yaml``."""
        if self.closed:
            return
        self._close_file()
        tmp = self.path / "metadata.yaml.tmp"
        # rosbag2_storage metadata_io.cpp, MetadataIo::read_metadata: the file wraps the map in this key
        tmp.write_text(_dump({"rosbag2_bagfile_information": self._metadata()}))
        tmp.replace(self.path / "metadata.yaml")
        self.closed = True

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def _dump(data: dict[str, Any]) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)
