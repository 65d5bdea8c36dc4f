"""A monitor :class:`Report` as ``/diagnostics`` statuses, and those statuses read back.

Encoder and decoder sit together so that the keys cannot drift: the node publishes
:func:`report_statuses`; the demo, the tests and any tool reading ``/diagnostics`` (or a bag of it)
use :func:`read_item` and :func:`read_channel`.

Names follow diagnostic_updater's ``"<node>: <task>"`` form with the namespace of the car:
``car05/analysis_node: equipment/ventilator_980``; ``hardware_id`` names car and sensor or item
(``car05/accel/floor``), so that a diagnostic_aggregator sees which car a status belongs to.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from carbody_monitor import contract
from carbody_monitor.analysis.report import ChannelReport, ItemReport, Report
from carbody_monitor.contract import ChannelKey, ItemKey
from carbody_monitor.wire.diagnostics import Status, fmt


def _value(x: Any) -> str:
    """A verdict value as text: none as '', a band as 'lo-hi', numbers as fmt."""
    if x is None:
        return ""
    if isinstance(x, (list, tuple)):
        return "-".join(fmt(v) for v in x)
    return x if isinstance(x, str) else fmt(x)

def status_prefix(namespace: str, node: str = "analysis_node") -> str:
    """``car05/analysis_node: `` for namespace ``/car05`` (``analysis_node: `` in the root namespace)."""
    ns = namespace.strip("/")
    return f"{ns}/{node}: " if ns else f"{node}: "


def _hw(namespace: str, what: str) -> str:
    ns = namespace.strip("/")
    return f"{ns}/{what}" if ns else what


def report_statuses(rep: Report, namespace: str = "", node: str = "analysis_node") -> list[Status]:
    """Diagnostic statuses of a monitor report: one per channel, one (or two, with its mount) per item, the
    vehicle model with the stream's time base, and the speed."""
    prefix = status_prefix(namespace, node)
    out = [channel_status(prefix, namespace, name, ch, rep.sample_rate_hz) for name, ch in rep.channels.items()]
    for name, it in rep.items.items():
        out += item_statuses(prefix, namespace, name, it, rep)
    model = {
        "vehicle_car": rep.vehicle_car,
        "monitored": rep.monitored,
        ItemKey.STREAM_START_NS: fmt(rep.stream_start_ns),
        ItemKey.DATA_TIME_S: fmt(rep.data_time_s),
        "sample_rate_hz": fmt(rep.sample_rate_hz),
    }
    text = f"car {rep.vehicle_car}, monitored {rep.monitored}; {rep.data_time_s:.1f} s of data from the stream start"
    out.append(Status(prefix + contract.MODEL_STATUS, contract.OK, text, _hw(namespace, contract.MODEL_STATUS), model))
    msg = "ok" if rep.speed_status == contract.OK else "no vehicle/speed (floor baseline not judged)"
    speed = {"speed_mps": fmt(rep.speed_mps)}
    hw = _hw(namespace, contract.SPEED_TOPIC)
    out.append(Status(prefix + contract.SPEED_STATUS, rep.speed_status, msg, hw, speed))
    return out


def channel_status(prefix: str, namespace: str, name: str, ch: ChannelReport, sample_rate_hz: float) -> Status:
    vals = {
        ChannelKey.SEGMENTS: fmt(ch.segments),
        ChannelKey.WEIGHTED_RMS: fmt(ch.weighted_rms),
        ChannelKey.VELOCITY_RMS: fmt(ch.velocity_rms_mm_s),
        ChannelKey.ZONE: ch.zone,
        "sample_rate_hz": fmt(sample_rate_hz),
    }
    vals.update({f"count_{k}": fmt(v) for k, v in ch.counts.items()})
    for i, a in enumerate(ch.peaks):
        vals.update(
            {
                f"peak{i}_hz": fmt(a.peak.frequency_hz),
                f"peak{i}_amplitude_ms2": fmt(a.peak.amplitude),
                f"peak{i}_source": a.source,
                f"peak{i}_harmonic": fmt(a.harmonic),
            }
        )
    topic = contract.accel_topic(name)
    return Status(prefix + contract.CHANNEL_STATUS + name, ch.status, ch.message, _hw(namespace, topic), vals)


def item_statuses(prefix: str, namespace: str, name: str, it: ItemReport, rep: Report) -> list[Status]:
    vals = {
        ItemKey.FREQUENCY_HZ: fmt(it.frequency_hz),
        ItemKey.STATUS: it.status,
        ItemKey.CONFIRMED: fmt(it.confirmed),
        ItemKey.EVIDENCE: it.evidence_status or it.status,
        ItemKey.PENDING: it.pending,
        ItemKey.SENSOR: it.sensor,
        ItemKey.FIRST_WARN_S: fmt(it.first_warn_s),
        ItemKey.FIRST_ERROR_S: fmt(it.first_error_s),
        ItemKey.DATA_TIME_S: fmt(rep.data_time_s),
        ItemKey.STREAM_START_NS: fmt(rep.stream_start_ns),
    }
    for det, v in it.verdicts.items():
        vals[f"{det}_level"] = v.level
        if det == "bearing":  # its own namespace: its frequency_hz is the defect line's, not the item's 1x
            vals.update({f"bearing_{k}": _value(x) for k, x in v.values.items()})
            vals["bearing_reason"] = v.reason
        else:
            vals.update({k: fmt(x) for k, x in v.values.items()})
    vals.update({f"amplitude_{s}_ms2": fmt(a) for s, a in it.amplitude.items()})
    if it.estimate is not None:
        vals.update(
            {
                ItemKey.UNBALANCE_GM: fmt(it.estimate.unbalance_gm),
                ItemKey.UNBALANCE_STD_GM: fmt(it.estimate.std_gm),
                "estimate_sensor": it.estimate.sensor,
                "calibrated": str(it.estimate.calibrated).lower(),
            }
        )
    if it.bound_gm is not None:
        vals[ItemKey.UNBALANCE_BOUND_GM] = fmt(it.bound_gm)
    vals["frequency_evidence"] = it.evidence
    vals["why"] = it.why
    for s, d in it.detection.items():
        vals[f"detected_{s}"] = str(d.detected).lower()
        vals[f"margin_{s}_db"] = fmt(d.margin_db)
    status_name = prefix + contract.ITEM_STATUS + name
    out = [Status(status_name, it.status, it.message, _hw(namespace, contract.ITEM_STATUS + name), vals)]
    if it.mount:  # the mount's own state, apart from the unbalance
        mvals = {k: fmt(v) if not isinstance(v, str) else v for k, v in it.mount.items() if k != "message"}
        hw = _hw(namespace, contract.ITEM_STATUS + name + contract.MOUNT_STATUS)
        out.append(Status(status_name + contract.MOUNT_STATUS, str(it.mount["status"]), str(it.mount["message"]),
                          hw, mvals))
    return out


def stream_problem_status(namespace: str, problem: str, node: str = "analysis_node") -> Status:
    """WARN status of an ``accel/stream_info`` that could not be used."""
    topic = contract.STREAM_INFO_TOPIC
    return Status(status_prefix(namespace, node) + topic, contract.WARN, problem, _hw(namespace, topic), {})


def task_of(status_name: str) -> str:
    """The task part of a status name: ``equipment/fan`` of ``car05/analysis_node: equipment/fan``."""
    return status_name.rsplit(": ", 1)[-1]


@dataclasses.dataclass(frozen=True)
class ItemStatus:
    """An ``equipment/<item>`` status read back."""

    item: str
    level: str
    message: str
    state: str
    frequency_hz: float
    unbalance_gm: float
    unbalance_std_gm: float
    amplitude: dict[str, float]
    first_warn_s: float  # data time from the stream's start, s (nan: never)
    first_error_s: float
    data_time_s: float = math.nan  # data analysed when the status was made, s from the stream's start
    stream_start_ns: int | None = None
    confirmed: bool = True
    evidence_state: str = ""


@dataclasses.dataclass(frozen=True)
class ChannelStatus:
    """An ``accel/<channel>`` status read back."""

    channel: str
    level: str
    message: str
    peaks: list[tuple[float, str]]  # (Hz, label)
    weighted_rms_ms2: float
    counts: dict[str, int]
    amplitudes_ms2: list[float] = dataclasses.field(default_factory=list)  # the peaks' amplitudes (0-pk)


def read_item(s: Status) -> ItemStatus | None:
    """The item status ``s`` holds, None when it is not an item status."""
    task = task_of(s.name)
    if not task.startswith(contract.ITEM_STATUS):
        return None
    amps = {k[len("amplitude_") : -len("_ms2")]: s.number(k) for k in s.values if k.startswith("amplitude_")}
    return ItemStatus(
        task[len(contract.ITEM_STATUS) :],
        s.level,
        s.message,
        s.values.get(ItemKey.STATUS, s.values.get("state", s.level)),  # "state": bags of earlier versions
        s.number(ItemKey.FREQUENCY_HZ),
        s.number(ItemKey.UNBALANCE_GM),
        s.number(ItemKey.UNBALANCE_STD_GM),
        amps,
        s.number(ItemKey.FIRST_WARN_S),
        s.number(ItemKey.FIRST_ERROR_S),
        s.number(ItemKey.DATA_TIME_S),
        int(start) if (start := s.values.get(ItemKey.STREAM_START_NS, "")).isdigit() else None,
        s.values.get(ItemKey.CONFIRMED, "true") == "true",
        s.values.get(ItemKey.EVIDENCE, ""),
    )


def read_channel(s: Status) -> ChannelStatus | None:
    """The channel status ``s`` holds, None when it is not a channel status."""
    task = task_of(s.name)
    if not task.startswith(contract.CHANNEL_STATUS) or task.endswith(contract.FREQUENCY_STATUS):
        return None  # the topic's rate status is not the channel's
    peaks, amps = [], []
    i = 0
    while f"peak{i}_hz" in s.values:
        amps.append(s.number(f"peak{i}_amplitude_ms2"))
        src = s.values.get(f"peak{i}_source", "unknown")
        h = s.number(f"peak{i}_harmonic")
        label = src if not math.isfinite(h) or h == 0 else f"{src} {int(h)}x"
        peaks.append((s.number(f"peak{i}_hz"), label))
        i += 1
    counts = {k[len("count_") :]: int(s.number(k)) for k in s.values if k.startswith("count_")}
    return ChannelStatus(
        task[len(contract.CHANNEL_STATUS) :], s.level, s.message, peaks, s.number(ChannelKey.WEIGHTED_RMS), counts,
        amps,
    )


def frequency_statuses(namespace: str, checks: dict[str, Any], counts: dict[str, int], targets: dict[str, float],
                       now_s: float, node: str = "analysis_node") -> list[Status]:
    """``<ns>/<node>: accel/<channel> frequency``: each accelerometer topic's message rate against the rate its
    stream describes, judged as diagnostic_updater's FrequencyStatus (:mod:`carbody_monitor.wire.frequency_status`);
    ``counts`` are the messages received so far, ``targets`` the expected messages per second where known."""
    prefix = status_prefix(namespace, node)
    out = []
    for ch, check in checks.items():
        check.count = counts.get(ch, check.count)
        check.set_target(targets.get(ch, check.target_hz))
        level, message, values = check.report(now_s)
        topic = contract.accel_topic(ch)
        out.append(Status(f"{prefix}{topic}{contract.FREQUENCY_STATUS}", level, message, _hw(namespace, topic), values))
    return out


def message_rates(rep: Report, stream: dict[str, Any]) -> dict[str, float]:
    """Messages per second each accelerometer topic should carry: a described stream's blocks per second
    (``stream_info``), else a stamped channel's sample rate as fitted from its stamps (one Imu per sample)."""
    out = {}
    for ch in rep.channels:
        info = stream.get(ch)
        if info is not None and info.block_size > 0:
            out[ch] = info.sample_rate_hz / info.block_size if info.format == "block" else info.sample_rate_hz
        elif math.isfinite(float(rep.channels[ch].clock.get("stamps_rate_hz", math.nan))):
            out[ch] = float(rep.channels[ch].clock["stamps_rate_hz"])
    return out
