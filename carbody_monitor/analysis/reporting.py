"""The monitor's state of a channel as a :class:`~carbody_monitor.analysis.report.ChannelReport`, and why an
item has no line test yet (the data a full averaged spectrum needs)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.comfort import iso10816_zone
from carbody_monitor.analysis.ingest import ChannelInput
from carbody_monitor.analysis.lines import Spectrum
from carbody_monitor.analysis.report import ChannelReport
from carbody_monitor.analysis.spectrum import WelchParams
from carbody_monitor.contract import OK

Array = NDArray[np.float64]


def channel_report(
    name: str, ch: ChannelInput, spec: Spectrum | None, psd: Array | None, segments: int, machine_class: str,
    now: float,
) -> ChannelReport:
    """A channel's health, its latest analysed spectrum's peaks and comfort values, and its clock."""
    level, msg = ch.health.status(now)
    if spec is not None and segments and level == OK:
        msg = "ok, peaks: " + spec.peaks_text
    wrms = spec.weighted_rms if spec else math.nan
    vrms = spec.velocity_rms_mm_s if spec else math.nan
    zone = iso10816_zone(vrms, machine_class) if math.isfinite(vrms) else ""
    peaks = list(spec.peaks) if spec else []
    return ChannelReport(
        name, level, msg, peaks, wrms, vrms, zone, dict(ch.health.counts), segments, ch.data_time, psd,
        clock=ch.clock_json(),
    )


def short_of(f_nominal: float, full: bool, f_top: float, have_s: float, welch: WelchParams) -> str:
    """Why an item has no line test: its 1x off the analysed grid (``full``: a full spectrum exists), or too
    little data (``have_s`` seconds) for a full averaged window at the grid's resolution."""
    if full:
        return f"1x near {f_nominal:.2f} Hz lies outside the analysed spectrum (0 to {f_top:g} Hz)"
    span = welch.span_samples / welch.fs
    res = welch.resolution_hz
    return f"no full spectrum yet: {have_s:.1f} s of data, {span:.1f} s needed at {res:.3g} Hz resolution"
