"""``carbody-monitor import``: a data logger's CSV, NPZ or WAV file as a rosbag2 bag the product analyses.

One file to one bag. Each ``--channel ROLE=COLUMN[:UNIT]`` becomes ``/accel/<role>`` in m/s² (UNIT ``g``,
``mg``, ``m/s2``, or a scale per count such as ``0.061mg`` for raw LSB). The clock:

- ``--sample-rate HZ`` (or a WAV file's own rate): uniform samples, written as blocks
  (``std_msgs/Float32MultiArray``, ``block_size`` samples each) — what ``sim_node`` publishes;
- ``--time-column NAME[:s|ms]`` (stamps) or ``--dt-column NAME[:s|ms]`` (intervals since the previous sample,
  integrated): written as ``sensor_msgs/Imu`` per sample with the logger's own stamps (jitter, repeated
  stamps and dropouts kept for the analysis to count); the rate in ``accel/stream_info`` is fitted to the
  stamps (:func:`~carbody_monitor.analysis.timebase.fit_rate`, on the first ``HEAD_SAMPLES`` as ``analyze`` does
  for a driver's bag), not the median interval.

Relative times (a clock starting near 0) are placed at a fixed epoch (``START_NS``, so an import is
reproducible byte for byte); absolute ones (Unix seconds) are kept. ``--speed-column NAME[:m/s|km/h]`` becomes
``/vehicle/speed`` and ``--rpm-column NAME`` the reference ``/rotor/<NAME>`` (``[t, f_hz, nan]``, read by a
machine file's ``rotor_column``), both at most ``REFERENCE_RATE_HZ``. The bag carries ``accel/stream_info``,
the publishers' QoS and ``custom_data`` (source file, rate and its source), and passes ``bag check``.
A row whose value is no number is counted and listed: for uniform samples it stays in place as NaN (the
analysis reports it as ``nonfinite``), with stamps it is left out (its stamp gap is a dropout).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from carbody_monitor import contract
from carbody_monitor.analysis.timebase import HEAD_SAMPLES, RateError, fit_rate
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import CustomKey, StreamKey
from carbody_monitor.offline.tables import Table, TableError, read_table
from carbody_monitor.wire.diagnostics import stream_statuses
from carbody_monitor.wire.imu_cdr import encode_batch
from carbody_monitor.wire.messages import block_cdr, diagnostics_cdr, float64_cdr, rotor_cdr
from carbody_monitor.wire.qos import SPEED_QOS, STREAM_INFO_QOS, accel_qos

Array = NDArray[np.float64]
G = 9.80665  #: standard gravity, m/s² per g
UNITS = {"g": G, "mg": 1e-3 * G, "m/s2": 1.0, "m/s^2": 1.0, "ms2": 1.0}
START_NS = 1_700_000_000_000_000_000  #: where a relative clock starts (2023-11-14T22:13:20Z)
ABSOLUTE_S = 1e8  #: stamps above this are Unix seconds, kept as they are
REFERENCE_RATE_HZ = 10.0  #: speed and rpm columns are written at most this often
BLOCK_SIZE = 1024  #: uniform samples per block message


@dataclasses.dataclass(frozen=True)
class ChannelSpec:
    """``ROLE=COLUMN[:UNIT]``: a column to a channel role, scaled to m/s² by ``scale``."""

    role: str
    column: str
    scale: float = 1.0
    unit: str = "m/s2"


def parse_channel(text: str) -> ChannelSpec:
    """Parse ``ROLE=COLUMN[:UNIT]``; ValueError naming the entry and what is allowed."""
    role, sep, rest = text.partition("=")
    allowed = (f"allowed: ROLE=COLUMN[:UNIT], ROLE one of {', '.join(contract.CHANNELS)}, UNIT g, mg, m/s2 "
               "or e.g. 0.061mg")
    if not sep or role.strip() not in contract.CHANNELS or not rest.strip():
        raise ValueError(f"--channel {text!r} ({allowed})")
    column, _, unit = rest.rpartition(":") if ":" in rest else (rest, "", "m/s2")
    return ChannelSpec(role.strip(), column.strip(), *_scale(unit.strip(), text, allowed))


def _scale(unit: str, text: str, allowed: str) -> tuple[float, str]:
    m = re.fullmatch(r"([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)?\s*([a-z/^0-9]+)", unit)
    if m is None or m.group(2) not in UNITS:
        raise ValueError(f"--channel {text!r}: unit {unit!r} ({allowed})")
    k = float(m.group(1)) if m.group(1) else 1.0
    if not (math.isfinite(k) and k > 0):
        raise ValueError(f"--channel {text!r}: scale {k:g} ({allowed})")
    return k * UNITS[m.group(2)], unit


def parse_column_unit(text: str, units: dict[str, float], option: str) -> tuple[str, float]:
    """``NAME[:UNIT]`` → (name, factor to SI); ValueError naming the option and the allowed units."""
    name, sep, unit = text.rpartition(":")
    if not sep:
        name, unit = text, next(iter(units))
    if unit not in units or not name:
        raise ValueError(f"{option} {text!r} (allowed: NAME[:UNIT], UNIT one of {', '.join(units)})")
    return name, units[unit]


@dataclasses.dataclass(frozen=True)
class ImportSpec:
    """What to import and how (the command's options)."""

    channels: tuple[ChannelSpec, ...]
    sample_rate_hz: float | None = None
    time_column: tuple[str, float] | None = None  # (name, s per unit)
    dt_column: tuple[str, float] | None = None
    speed_column: tuple[str, float] | None = None  # (name, m/s per unit)
    rpm_column: str | None = None


@dataclasses.dataclass(frozen=True)
class ImportResult:
    """What an import wrote."""

    bag: Path
    rows: int
    sample_rate_hz: float
    rate_source: str  # "sample_rate", "wav" or "stamps"
    format: str  # "block" or "imu"
    unreadable: str  # '' when every row was read
    jitter_s: float = math.nan
    repeated: int = 0

    def line(self) -> str:
        s = (f"imported {self.rows} samples to {self.bag}: {self.format} at {self.sample_rate_hz:.6g} Hz "
             f"({self.rate_source})")
        if self.rate_source == "stamps":
            s += f", jitter {1e3 * self.jitter_s:.2f} ms, {self.repeated} repeated stamps"
        return s + (f"; {self.unreadable}" if self.unreadable else "")


def _clock(table: Table, spec: ImportSpec) -> tuple[Array | None, float | None, str]:
    """(stamps s or None, uniform rate or None, rate source)."""
    given = [x for x in (spec.sample_rate_hz, spec.time_column, spec.dt_column) if x is not None]
    if len(given) > 1:
        raise TableError(f"{table.path}: give one of --sample-rate, --time-column, --dt-column")
    if spec.time_column is not None:
        return table.column(spec.time_column[0], "--time-column") * spec.time_column[1], None, "stamps"
    if spec.dt_column is not None:
        dt = table.column(spec.dt_column[0], "--dt-column") * spec.dt_column[1]
        return np.cumsum(np.nan_to_num(dt, nan=0.0)), None, "stamps"
    if spec.sample_rate_hz is not None:
        if table.sample_rate_hz is not None and abs(spec.sample_rate_hz / table.sample_rate_hz - 1) > 1e-6:
            raise TableError(f"{table.path}: --sample-rate {spec.sample_rate_hz:g} Hz, the file says "
                             f"{table.sample_rate_hz:g} Hz")
        return None, spec.sample_rate_hz, "sample_rate"
    if table.sample_rate_hz is not None:
        return None, table.sample_rate_hz, "wav"
    raise TableError(f"{table.path}: rate unknown: give --sample-rate HZ, --time-column NAME or --dt-column NAME")


def import_file(path: str | Path, out: str | Path, spec: ImportSpec) -> ImportResult:
    """Write ``path`` as the bag folder ``out`` (see the module doc); a one-line TableError for bad input."""
    if not spec.channels:
        raise TableError(f"{path}: no --channel ROLE=COLUMN given")
    roles = [c.role for c in spec.channels]
    if len(set(roles)) != len(roles):
        raise TableError(f"{path}: a role given twice in --channel ({', '.join(roles)})")
    table = read_table(path)
    x = {c.role: table.column(c.column, "--channel") * c.scale for c in spec.channels}
    stamps, fs, source = _clock(table, spec)
    used = list(x.values()) + ([stamps] if stamps is not None else [])
    bad = np.zeros(table.rows, dtype=bool)
    for a in used:
        bad |= ~np.isfinite(a)
    unreadable = table.unreadable(bad)
    speed = table.column(spec.speed_column[0], "--speed-column") * spec.speed_column[1] if spec.speed_column else None
    rpm = table.column(spec.rpm_column, "--rpm-column") if spec.rpm_column else None
    jitter, repeated = math.nan, 0
    if stamps is not None:
        keep = ~bad
        stamps, x = stamps[keep], {r: a[keep] for r, a in x.items()}
        speed, rpm = (None if v is None else v[keep] for v in (speed, rpm))
        try:
            fit = fit_rate(stamps[:HEAD_SAMPLES])
        except RateError as exc:
            raise TableError(f"{path}: rate unknown: the time column gives none ({exc})") from None
        fs, jitter, repeated = fit.rate_hz, fit.jitter_s, fit.repeated
        offset = 0.0 if stamps[0] > ABSOLUTE_S else START_NS * 1e-9
        stamps = stamps + offset
    assert fs is not None
    n = next(iter(x.values())).size
    if n < 2:
        raise TableError(f"{path}: {n} readable rows (a recording needs at least 2)")
    times = stamps if stamps is not None else START_NS * 1e-9 + np.arange(n) / fs
    fmt = "imu" if stamps is not None else "block"
    _write(Path(out), Path(path), x, times, fs, fmt, source, speed, rpm, spec.rpm_column)
    return ImportResult(Path(out), n, fs, source, fmt, unreadable, jitter, repeated)


def _write(
    out: Path, src: Path, x: dict[str, Array], t: Array, fs: float, fmt: str, source: str,
    speed: Array | None, rpm: Array | None, rpm_name: str | None,
) -> None:
    start_ns = round(float(t[0]) * 1e9)
    custom = {
        CustomKey.SAMPLE_RATE_HZ: f"{fs:.10g}", CustomKey.FORMAT: fmt, CustomKey.RATE_SOURCE: source,
        CustomKey.BLOCK_SIZE: str(BLOCK_SIZE if fmt == "block" else 1), "imported_from": src.name,
    }
    info = {
        role: {StreamKey.SAMPLE_RATE_HZ: f"{fs:.10g}", StreamKey.BLOCK_SIZE: str(BLOCK_SIZE if fmt == "block" else 1),
               StreamKey.FORMAT: fmt, StreamKey.START_TIME_NS: str(start_ns), StreamKey.FIRST_SEQUENCE: "1",
               StreamKey.GRAVITY_MS2: "0", StreamKey.FRAME_ID: contract.frame_id(role, "")}
        for role in x
    }
    msgtype = contract.IMU if fmt == "imu" else contract.BLOCK
    with BagWriter(out, compression="zstd", custom_data=custom) as w:
        topics = {role: "/" + contract.accel_topic(role) for role in x}
        for topic in topics.values():
            w.add_topic(topic, msgtype, [accel_qos(fmt)])
        info_topic = "/" + contract.STREAM_INFO_TOPIC
        w.add_topic(info_topic, contract.DIAG, [STREAM_INFO_QOS])
        w.write(info_topic, start_ns, diagnostics_cdr(start_ns * 1e-9, stream_statuses(info)), 1)
        _write_samples(w, topics, x, t, fmt)
        step = max(1, round(fs / REFERENCE_RATE_HZ))
        if speed is not None:
            topic = "/" + contract.SPEED_TOPIC
            w.add_topic(topic, contract.FLOAT64, [SPEED_QOS])
            for i in range(0, t.size, step):
                if math.isfinite(speed[i]):
                    w.write(topic, round(t[i] * 1e9), float64_cdr(float(speed[i])))
        if rpm is not None and rpm_name:
            topic = "/" + contract.rotor_topic(rpm_name)
            w.add_topic(topic, contract.FLOAT64_ARRAY, [SPEED_QOS])
            for k, i in enumerate(range(0, t.size, step)):
                if math.isfinite(rpm[i]):
                    w.write(topic, round(t[i] * 1e9), rotor_cdr(float(t[i]), float(rpm[i]) / 60.0, math.nan), k + 1)


def _write_samples(w: BagWriter, topics: dict[str, str], x: dict[str, Array], t: Array, fmt: str) -> None:
    """Blocks stamped at their last sample, or one Imu per sample (z the channel's value), in time order."""
    if fmt == "block":
        n = t.size
        for k, lo in enumerate(range(0, n, BLOCK_SIZE)):
            hi = min(lo + BLOCK_SIZE, n)
            for role, topic in topics.items():
                w.write(topic, round(t[hi - 1] * 1e9), block_cdr(x[role][lo:hi]), k + 1)
        return
    log_ns = np.round(np.maximum.accumulate(t) * 1e9).astype(np.int64).tolist()  # arrival order is file order
    msgs = {}
    for role in topics:
        acc = np.zeros((t.size, 3))
        acc[:, 2] = x[role]
        msgs[role] = encode_batch(t, acc, contract.frame_id(role, ""))
    for i, ns in enumerate(log_ns):
        for role, topic in topics.items():
            w.write(topic, ns, msgs[role][i])
