"""A machine's item inside the monitor: its 1× from the order track, growth on the ω²-normalised amplitude.

:class:`MachineItemWatch` is an :class:`~carbody_monitor.analysis.items.ItemWatch` without a model: where the
car's item takes its rotor frequency from its own sensor around the nominal, this one takes it from its
:class:`~carbody_monitor.analysis.orders.OrderTracker` (a speed reference, else the spectrum), so a machine
whose speed changes keeps its 1×; where the averaged PSD spans a speed change, the line test's window
covers the frequencies the track went through. Its growth detector sees ``A·(f_ref/f)²``: a rotating
unbalance's force grows with ω², so a speed change alone is not growth.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.detectors import Observation
from carbody_monitor.analysis.items import ItemWatch, LineTester
from carbody_monitor.analysis.machine import MachineItem
from carbody_monitor.analysis.orders import OrderTracker
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.references import TimedValues
from carbody_monitor.analysis.spectrum import WelchParams

Array = NDArray[np.float64]
SPECTROGRAM_MARGIN = 1.5  #: a machine item's spectrogram is kept up to this times its band's upper edge


@dataclasses.dataclass
class MachineItemWatch(ItemWatch):
    """The monitor's state of one machine item (see the module doc)."""

    item: MachineItem | None = None
    tracker: OrderTracker | None = None
    span_s: float = 0.0  # data covered by the averaged PSD (s)
    f_ref: float = math.nan  # the speed amplitudes are normalised to (Hz)
    spread_hz: float = 0.0  # half the range of the track over the averaged PSD's span

    def __post_init__(self) -> None:
        nominal = self.item.nominal_hz if self.item is not None else None
        if nominal is not None:
            self.f_ref = nominal

    def drift_window(self, p: AnalysisParams, resolution_hz: float) -> float:
        if self.item is None:
            return super().drift_window(p, resolution_hz)
        lo, hi = self.item.band(p.drift_fraction, resolution_hz)
        return max(0.5 * (hi - lo), 2 * resolution_hz)

    def located_half_window(self, resolution_hz: float) -> float:
        return 1.5 * resolution_hz + self.spread_hz

    def locate(self, psd: Array, n_avg: int, test: LineTester, resolution_hz: float, t_end: float = math.nan) -> None:
        """The 1× from the order track at the epoch (reference or spectrum), else around the nominal."""
        if self.evidence == "rotor_speed":
            return
        tr = self.tracker
        point = tr.at(t_end, 2.5 * tr.wp.hop / tr.wp.fs) if tr is not None and math.isfinite(t_end) else None
        if point is not None and tr is not None:
            recent = [q.frequency_hz for q in tr.points if t_end - self.span_s <= q.t_s <= t_end]
            lo, hi = (min(recent), max(recent)) if recent else (point.frequency_hz, point.frequency_hz)
            self.frequency_hz = 0.5 * (lo + hi)
            self.spread_hz = 0.5 * (hi - lo)
            self.evidence = "order_track"
            return
        self.spread_hz = 0.0
        if self.item is not None and self.item.nominal_hz is not None:
            super().locate(psd, n_avg, test, resolution_hz, t_end)
        else:
            self.evidence = "nominal"

    def observe(self, t: float, speed_kmh: float | None, learn_from: float | None = None) -> None:
        """Judge the amplitude normalised to the reference speed."""
        f = self.frequency_hz
        if self.amplitude and math.isfinite(f) and f > 0 and not math.isfinite(self.f_ref):
            self.f_ref = f  # no nominal speed: the first one measured
        scale = (self.f_ref / f) ** 2 if math.isfinite(f) and f > 0 and math.isfinite(self.f_ref) else 1.0
        self.normalised = {s: a * scale for s, a in self.amplitude.items()}
        self.judge.update(Observation(t, self.judged, self.normalised, None, None, learn_from, self.bearing))


def order_trackers(
    items: Mapping[str, ItemWatch], welch: WelchParams, p: AnalysisParams, refs: Mapping[str, TimedValues]
) -> dict[str, OrderTracker]:
    """An order tracker for every machine item (fed by the monitor with its sensor's segments)."""
    out = {}
    for name, it in items.items():
        if isinstance(it, MachineItemWatch) and it.item is not None:
            band = it.item.band(p.drift_fraction, welch.resolution_hz)
            it.tracker = out[name] = OrderTracker(
                welch, band, it.item.slew_hz_per_s, p.false_detection, refs[name], SPECTROGRAM_MARGIN * band[1]
            )
            it.span_s = welch.span_samples / welch.fs
    return out
