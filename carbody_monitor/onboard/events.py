"""The car's event archive: bags around state changes and routine snapshots, under a disk quota.

A car records 3 channels × 2048 Hz continuously (≈ 2 GB a day raw); what matters is the minute
before and after the monitor changed its mind, and a short routine sample now and then. The
:class:`EventArchive` receives every message (``write``), the monitor's states (``state``) and the
speed (``speed``), in message time:

- a **ring buffer** keeps the last ``pre_trigger_s`` of every topic; on a change of level of a watched
  ``/diagnostics`` status an *alarm* bag opens holding the buffer (messages with time
  ``>= t_change − pre_trigger_s``) and everything until ``t_change + post_trigger_s`` (a later change extends it);
- a **snapshot** bag of ``snapshot_duration_s`` opens when ``snapshot_period_s`` has passed since the last one
  and the speed is inside ``snapshot_speed_kmh``;
- the **quota**: before any byte is written the archive's size on disk plus what the open bag may
  still add (its unflushed chunk, a reserve for its summary and ``metadata.yaml``) is kept under
  ``quota_bytes``: the oldest routine snapshots go first, alarm bags only when no snapshot is left,
  the open bag is closed early when nothing else can go;
- **restart** after ``kill -9``: a bag folder without ``metadata.yaml`` is the interrupted one; it
  is rebuilt from its flushed chunks (:func:`carbody_monitor.bag.recover.recover`) or, with nothing
  readable, removed and counted. The archive's state (operating hours, last snapshot) is a small
  YAML written atomically.

Latched topics (``accel/stream_info``) are kept aside and written at the start of each bag,
stamped with the window's first time, so every bag can be analysed on its own.
Every bag carries car, train, item list, operating hours, its kind and triggers in ``custom_data``.
"""

from __future__ import annotations

import collections
import dataclasses
import itertools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import KMH, CustomKey
from carbody_monitor.onboard.archive_disk import ArchiveFolder, size_of
from carbody_monitor.schema import param
from carbody_monitor.wire.qos import Qos

ALARM, SNAPSHOT = "alarm", "snapshot"
#: room kept for a bag's summary section, footer and metadata.yaml (schemas, indexes, statistics)
SUMMARY_RESERVE_BYTES = 256 * 1024
#: message record (31 B) + its message-index entry (16 B), over the payload
RECORD_OVERHEAD_BYTES = 47


@dataclasses.dataclass(frozen=True)
class EventSettings:
    """What the car keeps: windows around state changes, routine snapshots, the disk quota.

    Declared once: ``recorder_node``'s parameters (:class:`carbody_monitor.nodes.params.RecorderParams`)
    inherit these fields under the same names.
    """

    pre_trigger_s: float = param(60.0, unit="s", ge=0, le=3600, doc="kept before a state change")
    post_trigger_s: float = param(60.0, unit="s", ge=0, le=3600, doc="kept after a state change")
    snapshot_period_s: float = param(86400.0, unit="s", ge=0, le=1e7, doc="routine snapshot period (0 = none)")
    snapshot_duration_s: float = param(120.0, unit="s", gt=0, le=3600, doc="routine snapshot length")
    snapshot_speed_kmh: tuple[float, ...] = param(
        default_factory=lambda: (250.0, 320.0), unit="km/h", ge=0, le=600, min_items=2, max_items=2,
        doc="speed band a snapshot is taken in",
    )
    quota_mb: float = param(2000.0, unit="MB", gt=0.5, le=1e7, doc="disk quota of the archive")
    trigger: str = param("analysis_node", doc="a /diagnostics status whose name contains this triggers")
    compression: str = param("none", choices=("none", "zstd"), doc="MCAP chunk compression (zstd: opt-in)")
    flush_period_s: float = param(1.0, unit="s", gt=0, le=60, doc="close and flush chunks at least this often")

    @property
    def quota_bytes(self) -> int:
        return int(self.quota_mb * 1e6)


@dataclasses.dataclass
class _Topic:
    msgtype: str
    qos: list[Qos]
    definition: tuple[str, str] | None
    latched: bool


@dataclasses.dataclass
class _Open:
    writer: BagWriter
    kind: str
    start_ns: int
    end_ns: int
    triggers: list[str]


class EventArchive:
    """The archive folder ``root`` of one car (see the module doc).

    Parameters
    ----------
    root : Path
        Archive folder (created; an existing one is checked and continued).
    settings : EventSettings
    custom_data : dict
        ``custom_data`` of every bag (car, train, items, vehicle configuration, ...).
    log : callable, optional
        Receives one line per bag opened, closed, deleted or recovered.
    """

    def __init__(
        self,
        root: str | Path,
        settings: EventSettings,
        custom_data: dict[str, str] | None = None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.s = settings
        self.custom = dict(custom_data or {})
        self.log = log or (lambda _msg: None)
        self.disk = ArchiveFolder(root, self.log)
        self.root = self.disk.root
        self.topics: dict[str, _Topic] = {}
        self.ring: collections.deque[tuple[str, int, bytes, int]] = collections.deque()
        self.latched: dict[str, tuple[bytes, int]] = {}
        self.levels: dict[str, str] = {}
        self.open: _Open | None = None
        self.counter = 0
        self.deleted: dict[str, int] = {ALARM: 0, SNAPSHOT: 0}
        self.quota_stops = 0
        self.last_ns: int | None = None
        state = self.disk.load_state()
        self.hours = float(state.get("operating_hours", 0.0))
        self.last_snapshot_ns = state.get("last_snapshot_ns")
        self.disk.repair(self.s.compression)
        self.closed_bytes = sum(size_of(b) for b in self.bags())
        self._enforce(0)

    def bags(self, kind: str | None = None) -> list[Path]:
        """Closed bags, oldest first."""
        return self.disk.bags(kind)

    def _save_state(self) -> None:
        self.disk.save_state({"operating_hours": round(self.hours, 6), "last_snapshot_ns": self.last_snapshot_ns})

    # ------------------------------------------------------------------ inputs
    def add_topic(
        self, topic: str, msgtype: str, qos: list[Qos] | None = None, definition: tuple[str, str] | None = None,
        latched: bool = False,
    ) -> None:
        """Declare a topic (before its first ``write``); latched ones are repeated at the start of each bag."""
        if topic in self.topics:
            return
        self.topics[topic] = _Topic(msgtype, list(qos or []), definition, latched)
        if self.open is not None:
            self._declare(self.open.writer, topic)

    def set_custom_data(self, key: str, value: str) -> None:
        """Change one ``custom_data`` entry of every bag from now on (the open one too)."""
        self.custom[str(key)] = str(value)
        if self.open is not None:
            self.open.writer.set_custom_data(key, value)

    def write(self, topic: str, t_ns: int, data: bytes, sequence: int = 0) -> None:
        """One message received at ``t_ns``: into the ring, and into the open bag while its window lasts."""
        if topic not in self.topics:
            raise BagError(f"{self.root}: topic {topic} was not added before writing")
        self._clock(t_ns)
        if self.topics[topic].latched:
            self.latched[topic] = (bytes(data), sequence)
        self.ring.append((topic, t_ns, bytes(data), sequence))
        self._trim(t_ns)
        if self.open is not None:
            self._put(topic, t_ns, data, sequence)

    def write_batch(self, topic: str, times_ns: list[int], datas: list[bytes], sequences: list[int]) -> None:
        """A take of one topic's messages, as :meth:`write` one by one would store them; in one bag write when they
        are in time order, span less than the pre-trigger window and end inside the open bag's window."""
        o, n, ts = self.open, len(datas), times_ns
        if (topic not in self.topics or self.topics[topic].latched or n < 2 or sorted(ts) != ts
                or (o is not None and ts[-1] > o.end_ns) or ts[-1] - ts[0] >= self.s.pre_trigger_s * 1e9):
            for t, d, q in zip(times_ns, datas, sequences, strict=True):
                self.write(topic, t, d, q)
            return
        for t in times_ns:  # the operating hours as one by one (no bag closes: every message is inside its window)
            self._clock(t)
        self.ring.extend(zip(itertools.repeat(topic, n), times_ns, datas, sequences, strict=True))
        self._trim(times_ns[-1])  # the batch's own messages are newer than the horizon (it spans less)
        if o is None:
            return
        if self._enforce(sum(map(len, datas)) + n * RECORD_OVERHEAD_BYTES):
            o.writer.write_batch(topic, times_ns, datas, sequences)
        else:  # the quota is reached inside the batch: the cut where one by one would make it
            for t, d, q in zip(times_ns, datas, sequences, strict=True):
                self._put(topic, t, d, q)

    def _trim(self, t_ns: int) -> None:
        """The ring keeps the messages of the last ``pre_trigger_s`` before ``t_ns``."""
        horizon = t_ns - int(self.s.pre_trigger_s * 1e9)
        while self.ring and self.ring[0][1] < horizon:
            self.ring.popleft()

    def state(self, name: str, level: str, t_ns: int) -> bool:
        """A ``/diagnostics`` status; a change of level of a watched one opens or extends an alarm bag."""
        if self.s.trigger not in name:
            return False
        if name not in self.levels and level == "STALE":  # a monitor starting up, no data yet: not a change
            return False
        old = self.levels.get(name, "OK")
        self.levels[name] = level
        if level == old:
            return False
        self._clock(t_ns)
        why = f"{name}: {old} -> {level} at {t_ns * 1e-9:.3f} s"
        end = t_ns + int(self.s.post_trigger_s * 1e9)
        if self.open is not None and self.open.kind == ALARM:
            self.open.end_ns = max(self.open.end_ns, end)
            self.open.triggers.append(why)
            self.open.writer.set_custom_data(CustomKey.EVENT_TRIGGERS, "; ".join(self.open.triggers))
            return True
        if self.open is not None:  # a routine snapshot gives way to the alarm
            self._close()
        self._start(ALARM, t_ns - int(self.s.pre_trigger_s * 1e9), end, [why])
        return True

    def speed(self, v_mps: float, t_ns: int) -> bool:
        """The train speed; opens a routine snapshot when one is due (True when it did)."""
        self._clock(t_ns)
        if self.s.snapshot_period_s <= 0 or self.open is not None or not math.isfinite(v_mps):
            return False
        lo, hi = self.s.snapshot_speed_kmh
        due = self.last_snapshot_ns is None or t_ns - self.last_snapshot_ns >= self.s.snapshot_period_s * 1e9
        if not due or not (lo * KMH <= v_mps <= hi * KMH):
            return False
        self.last_snapshot_ns = t_ns
        end = t_ns + int(self.s.snapshot_duration_s * 1e9)
        self._start(SNAPSHOT, t_ns, end, [f"routine at {v_mps / KMH:.0f} km/h"])
        return True

    def tick(self, t_ns: int) -> None:
        """Time passes without messages: close a bag whose window ended, flush, keep the state."""
        self._clock(t_ns)
        if self.open is not None and t_ns > self.open.end_ns:
            self._close()
        elif self.open is not None:
            self.open.writer.flush()
        self._save_state()

    def close(self) -> None:
        """Close the open bag (a normal stop) and save the state."""
        if self.open is not None:
            self._close()
        self._save_state()

    # ------------------------------------------------------------------ internals
    def _clock(self, t_ns: int) -> None:
        if self.last_ns is not None and 0 < t_ns - self.last_ns < 5e9:  # running: count operating time
            self.hours += (t_ns - self.last_ns) * 1e-9 / 3600
        self.last_ns = t_ns if self.last_ns is None else max(self.last_ns, t_ns)
        if self.open is not None and t_ns > self.open.end_ns:
            self._close()

    def _declare(self, w: BagWriter, topic: str) -> None:
        t = self.topics[topic]
        w.add_topic(topic, t.msgtype, t.qos, t.definition)

    def _start(self, kind: str, start_ns: int, end_ns: int, triggers: list[str]) -> None:
        self.counter += 1
        name = f"{kind}_{max(start_ns, 0) // 1_000_000_000:012d}_{self.counter:04d}"
        while (self.root / name).exists():
            self.counter += 1
            name = f"{kind}_{max(start_ns, 0) // 1_000_000_000:012d}_{self.counter:04d}"
        custom = dict(self.custom)
        custom.update(
            {
                CustomKey.EVENT_KIND: kind,
                CustomKey.EVENT_TRIGGERS: "; ".join(triggers),
                CustomKey.OPERATING_HOURS: f"{self.hours:.4f}",
                CustomKey.EVENT_WINDOW: f"{start_ns * 1e-9:.6f} {end_ns * 1e-9:.6f}",
            }
        )
        self._enforce(SUMMARY_RESERVE_BYTES)
        w = BagWriter(self.root / name, compression=self.s.compression, flush_period_s=self.s.flush_period_s,
                      custom_data=custom)
        for topic in self.topics:
            self._declare(w, topic)
        self.open = _Open(w, kind, start_ns, end_ns, list(triggers))
        self.log(f"{kind} bag {name} opened: {triggers[0]}")
        first = start_ns
        for topic, (data, seq) in self.latched.items():
            self._put(topic, first, data, seq)
        for topic, t, data, seq in list(self.ring):  # the pre-trigger window (a snapshot: its own instant)
            if t >= start_ns and not self.topics[topic].latched:
                self._put(topic, t, data, seq)

    def _put(self, topic: str, t_ns: int, data: bytes, seq: int) -> None:
        o = self.open
        if o is None or t_ns > o.end_ns:
            return
        need = len(data) + RECORD_OVERHEAD_BYTES
        if not self._enforce(need):
            self.quota_stops += 1
            self.log(f"quota {self.s.quota_mb:g} MB reached with nothing left to delete: {o.writer.path.name} closed")
            self._close()
            return
        o.writer.write(topic, t_ns, data, seq)

    def _open_bytes(self) -> int:
        """What the open bag holds on disk and may still add: its file, the open chunk, the summary reserve."""
        o = self.open
        if o is None:
            return 0
        return o.writer.bytes_pending + SUMMARY_RESERVE_BYTES  # event bags are one file (no split)

    def _enforce(self, extra: int) -> bool:
        """Delete oldest bags (snapshots first) until ``extra`` more bytes fit; False when they cannot."""
        quota = self.s.quota_bytes
        while self.closed_bytes + self._open_bytes() + extra > quota:
            victims = self.bags(SNAPSHOT) or self.bags(ALARM)
            if not victims:
                return False
            v = victims[0]
            size = self.disk.delete(v)
            self.closed_bytes -= size
            self.deleted[v.name.split("_", 1)[0]] += 1
            self.log(f"quota: deleted {v.name} ({size / 1e6:.2f} MB)")
        return True

    def _close(self) -> None:
        o = self.open
        if o is None:
            return
        self.open = None
        o.writer.set_custom_data(CustomKey.EVENT_TRIGGERS, "; ".join(o.triggers))
        o.writer.close()
        size = size_of(o.writer.path)
        self.closed_bytes += size
        self.log(f"{o.kind} bag {o.writer.path.name} closed: {o.writer.message_count} messages, {size / 1e6:.2f} MB")
        self._save_state()

    def report(self) -> dict[str, Any]:
        """Counts for ``/diagnostics``: bags kept and deleted per kind, bytes against the quota."""
        return {
            "alarm_bags": len(self.bags(ALARM)), "snapshot_bags": len(self.bags(SNAPSHOT)),
            "deleted_alarm": self.deleted[ALARM], "deleted_snapshot": self.deleted[SNAPSHOT],
            "archive_mb": round((self.closed_bytes + (self._open_bytes() if self.open else 0)) / 1e6, 3),
            "quota_mb": self.s.quota_mb,
            "recording": self.open.kind if self.open else "",
            "recovered": self.disk.recovered, "unrecoverable": self.disk.unrecoverable,
            "quota_stops": self.quota_stops,
            "operating_hours": round(self.hours, 4),
        }
