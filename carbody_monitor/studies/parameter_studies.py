"""The parameter studies of the underlying research (field-tests.md), from the vertical model.

Each study fits the study item (``studies.item`` of the vehicle config) alone under the car
body, varies one of its parameters and evaluates the exact RMS vertical acceleration at the
car-body centre and on the floor above the item, with the track PSD plus the unbalance
lines, at each speed of ``studies.speeds_kmh``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.errors import StudyError
from carbody_monitor.model.assembly import assemble, carbody
from carbody_monitor.model.frf import line_amplitudes, rms_response, unbalance_lines
from carbody_monitor.model.vehicle import Equipment, VehicleConfig

Array = NDArray[np.float64]

KMH = 1 / 3.6  #: km/h → m/s

STUDIES = ("unbalance", "mount", "frequency", "damping", "location", "validation")


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """RMS accelerations (m/s²) of a study: one row per swept value, one column per speed."""

    study: str
    item: str
    parameter: str  # what is swept, with its unit
    values: tuple[Any, ...]
    speeds_kmh: tuple[float, ...]
    rms_center: Array
    rms_floor: Array
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {
            "study": self.study,
            "item": self.item,
            "parameter": self.parameter,
            "speeds_kmh": list(self.speeds_kmh),
            "values": list(self.values),
            "rms_center": np.round(self.rms_center, 9).tolist(),
            "rms_floor": np.round(self.rms_floor, 9).tolist(),
            "unit": "m/s^2",
        }
        doc.update(self.extra)
        return doc

    def table(self) -> str:
        """Plain-text table: value rows, speed columns, centre and floor RMS (m/s²)."""
        head = f"{self.parameter:>22} | " + " ".join(f"{v:>7.0f}" for v in self.speeds_kmh) + "  km/h"
        lines = [f"study {self.study} ({self.item}): RMS vertical acceleration, m/s^2", head, "-" * len(head)]
        for name, arr in (("centre", self.rms_center), ("floor above item", self.rms_floor)):
            lines.append(f"{name}:")
            for v, row in zip(self.values, arr, strict=True):
                label = f"{v:g}" if isinstance(v, (int, float)) else str(v)
                lines.append(f"{label:>22} | " + " ".join(f"{x:7.4f}" for x in row))
        for key, val in self.extra.items():
            lines.append(f"{key}: {val}")
        return "\n".join(lines)


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def study_item(cfg: VehicleConfig, **changes: Any) -> Equipment:
    """The study item with the held values of ``cfg.studies`` and ``changes`` applied."""
    st = cfg.studies
    base = cfg.item(st.item)
    held: dict[str, Any] = {
        "mount": "elastic",
        "f_mount_hz": st.f_mount_hz,
        "xi_mount": st.xi_mount,
        "x_m": st.x_m,
        "unbalance_gm": st.unbalance_gm,
    }
    held.update(changes)
    return base.with_(**held)


def rms_grid(
    cfg: VehicleConfig, items: Sequence[Equipment], speeds_kmh: Sequence[float], label: str = ""
) -> tuple[Array, Array]:
    """RMS at the centre and above each item (rows) for each speed (columns)."""
    center = np.zeros((len(items), len(speeds_kmh)))
    floor = np.zeros_like(center)
    for i, item in enumerate(items):
        model = assemble(cfg.vehicle, [item])
        for j, v in enumerate(speeds_kmh):
            r = rms_response(model, [carbody(0.0), carbody(item.x_m)], cfg.track, v * KMH)
            center[i, j], floor[i, j] = r.total
        if label:
            _progress(f"  {label}: {i + 1}/{len(items)} done")
    return center, floor


def line_rms_floor(cfg: VehicleConfig, item: Equipment) -> float:
    """RMS (m/s²) of the item's unbalance lines alone on the floor above it (independent of speed)."""
    model = assemble(cfg.vehicle, [item])
    return float(rms_response(model, [carbody(item.x_m)], cfg.track, 0.0).lines[0])


def _sweep(
    cfg: VehicleConfig, name: str, parameter: str, values: Sequence[Any], make: Callable[[Any], Equipment]
) -> StudyResult:
    items = [make(v) for v in values]
    c, f = rms_grid(cfg, items, cfg.studies.speeds_kmh, label=name)
    # the unbalance lines alone, so that their share is visible next to the track response
    extra = {"rms_floor_lines": [round(line_rms_floor(cfg, i), 9) for i in items]}
    return StudyResult(name, cfg.studies.item, parameter, tuple(values), cfg.studies.speeds_kmh, c, f, extra)


def unbalance_study(cfg: VehicleConfig) -> StudyResult:
    """Unbalance 0, 5, 10, 15 g·m; mount at ``f_mount_hz`` (6 Hz), 1 m from the centre."""
    return _sweep(
        cfg, "unbalance", "unbalance (g*m)", (0.0, 5.0, 10.0, 15.0), lambda u: study_item(cfg, unbalance_gm=u)
    )


def mount_study(cfg: VehicleConfig) -> StudyResult:
    """Rigid connection against elastic mounts at 4 Hz (the rigid–flexible case) and the held frequency."""
    values = ("rigid", "elastic 4 Hz", f"elastic {cfg.studies.f_mount_hz:g} Hz")

    def make(v: str) -> Equipment:
        if v == "rigid":
            return study_item(cfg, mount="rigid")
        return study_item(cfg, f_mount_hz=float(v.split()[1]))

    return _sweep(cfg, "mount", "mount", values, make)


def frequency_study(cfg: VehicleConfig) -> StudyResult:
    """Suspension frequency 2–14 Hz, damping ratio 0.1, 1 m from the centre."""
    values = tuple(float(f) for f in range(2, 15))
    return _sweep(cfg, "frequency", "f_mount (Hz)", values, lambda f: study_item(cfg, f_mount_hz=f, xi_mount=0.1))


def damping_study(cfg: VehicleConfig) -> StudyResult:
    """Suspension damping ratio 0.05–0.3 at the held frequency (6 Hz), 1 m."""
    values = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    return _sweep(cfg, "damping", "xi_mount (-)", values, lambda xi: study_item(cfg, xi_mount=xi))


def location_study(cfg: VehicleConfig) -> StudyResult:
    """Location 0–5 m from the car-body centre at the held frequency (6 Hz)."""
    values = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    return _sweep(cfg, "location", "x_e (m)", values, lambda x: study_item(cfg, x_m=x))


def validation_items(cfg: VehicleConfig) -> tuple[Equipment, Equipment]:
    """The study item on its initial and on its optimised mount (stiffnesses from ``studies``)."""
    st = cfg.studies
    base = cfg.item(st.item)
    return (
        base.with_(mount="elastic", k_mount_n_per_m=st.validation_k_initial_n_per_m),
        base.with_(mount="elastic", k_mount_n_per_m=st.validation_k_final_n_per_m),
    )


def validation_study(cfg: VehicleConfig) -> StudyResult:
    """Initial (12.3 Hz) against optimised (7.1 Hz) mount of the validation item.

    Besides the RMS table, reports the band-passed floor RMS in each of
    ``studies.validation_bands_hz`` at ``studies.validation_speed_kmh`` and the reduction
    ``reduction_percent = 100·(1 − rms_optimised / rms_initial)`` per band. A band above
    twice the rotor frequency's neighbourhood is reported only when a 2× component is configured.
    """
    st = cfg.studies
    initial, final = validation_items(cfg)
    values = (f"initial {initial.mount_frequency:.1f} Hz", f"optimised {final.mount_frequency:.1f} Hz")
    c, f = rms_grid(cfg, [initial, final], st.speeds_kmh, label="validation")
    bands = []
    fr = initial.rotor_frequency or 0.0
    for lo, hi in st.validation_bands_hz:
        if lo > 1.5 * fr and initial.harmonic2_ratio <= 0:
            continue
        rms = []
        for item in (initial, final):
            model = assemble(cfg.vehicle, [item])
            r = rms_response(model, [carbody(item.x_m)], cfg.track, st.validation_speed_kmh * KMH, band_hz=(lo, hi))
            rms.append(float(r.total[0]))
        bands.append(
            {
                "band_hz": [lo, hi],
                "rms_initial": round(rms[0], 9),
                "rms_optimised": round(rms[1], 9),
                "reduction_percent": round(100 * (1 - rms[1] / rms[0]), 3) if rms[0] > 0 else math.nan,
            }
        )
    # the rotor lines alone (no track): what the mount isolates
    line_amp = []
    for item in (initial, final):
        model = assemble(cfg.vehicle, [item])
        line_amp.append(np.abs(line_amplitudes(model, [carbody(item.x_m)], unbalance_lines(model))[0]))
    lines = [
        {
            "f_hz": ln.f_hz,
            "floor_amplitude_initial": round(float(a0), 9),
            "floor_amplitude_optimised": round(float(a1), 9),
            "isolation_percent": round(float(100 * (1 - a1 / a0)), 3),
        }
        for ln, a0, a1 in zip(unbalance_lines(assemble(cfg.vehicle, [initial])), *line_amp, strict=True)
    ]
    extra = {
        "speed_kmh": st.validation_speed_kmh,
        "rotor_lines": lines,
        "mount_hz": [round(initial.mount_frequency, 3), round(final.mount_frequency, 3)],
        "bands": bands,
        "reduction_percent": [b["reduction_percent"] for b in bands],
    }
    return StudyResult("validation", st.item, "mount", values, st.speeds_kmh, c, f, extra)


_RUNNERS: dict[str, Callable[[VehicleConfig], StudyResult]] = {
    "unbalance": unbalance_study,
    "mount": mount_study,
    "frequency": frequency_study,
    "damping": damping_study,
    "location": location_study,
    "validation": validation_study,
}


def run_study(name: str, cfg: VehicleConfig) -> StudyResult:
    """Run the study ``name`` (one of :data:`STUDIES`)."""
    if name not in _RUNNERS:
        raise StudyError(f"study = {name!r} is unknown (allowed: {', '.join(STUDIES)}, all)")
    _progress(f"study {name}: computing")
    return _RUNNERS[name](cfg)


def validation_time_history(
    cfg: VehicleConfig, duration_s: float = 20.0, fs: float = 2048.0, seed: int = 1
) -> dict[str, Array]:
    """Synthesised floor acceleration above the validation item, both mounts, same track.

    Returns the time (s), and for each mount the raw and the band-passed (first band of
    ``studies.validation_bands_hz``, 4th-order Butterworth, zero phase) floor acceleration.
    The first 5 s of synthesis (start-up transient) are discarded.
    """
    from scipy.signal import butter, sosfiltfilt

    from carbody_monitor.model.synthesis import Synthesizer
    from carbody_monitor.model.track import realise

    st = cfg.studies
    profile = realise(cfg.track, seed=seed, n_points=1 << 20)
    lo, hi = st.validation_bands_hz[0]
    sos = butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    warm = int(5 * fs)
    n = int(duration_s * fs)
    out: dict[str, Array] = {"t": np.arange(n) / fs}
    for key, item in zip(("initial", "optimised"), validation_items(cfg), strict=True):
        model = assemble(cfg.vehicle, [item])
        syn = Synthesizer(model, [carbody(item.x_m)], fs, profile, speed_mps=st.validation_speed_kmh * KMH)
        y = syn.step(warm + n)[0, warm:]
        out[key] = y
        out[key + "_band"] = sosfiltfilt(sos, y)
    return out
