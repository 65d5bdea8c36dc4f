"""Spectra and lines: peaks of an averaged PSD, their attribution to the watched items, comfort values.

Also the one rule of which sensors see an item (:func:`item_sensors`): the equipment
accelerometer sits on the monitored item and sees only that one; the floor sensor above it sees
every item; the first sensor of the list is the one the item is judged on.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.catalogue import UNKNOWN, Attributed, Watched, attribute
from carbody_monitor.analysis.comfort import band_weights, velocity_gain2, wk_weighting
from carbody_monitor.analysis.line_test import edge_share
from carbody_monitor.analysis.modes import Mode, label
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.peaks import Peak, PeakParams, ToneFinder
from carbody_monitor.analysis.report import peak_label
from carbody_monitor.contract import EQUIPMENT, ITEM_SENSORS

Array = NDArray[np.float64]


def item_sensors(item: str, monitored: str, channels: Iterable[str]) -> tuple[str, ...]:
    """Sensors that see ``item``, best evidence first (the equipment sensor only for the monitored item)."""
    have = set(channels)
    return tuple(s for s in ITEM_SENSORS if s in have and (s != EQUIPMENT or item == monitored))


@dataclasses.dataclass(frozen=True)
class Spectrum:
    """What one averaged PSD shows."""

    peaks: list[Attributed]
    weighted_rms: float  # ISO 2631-1 Wk over 0.4–100 Hz, m/s²
    velocity_rms_mm_s: float  # RMS velocity over 10–1000 Hz, mm/s

    @functools.cached_property
    def peaks_text(self) -> str:
        """The four strongest peaks as a channel's message names them (formed once, not at every report)."""
        return ", ".join(f"{a.peak.frequency_hz:.2f} Hz {peak_label(a.source, a.harmonic)}" for a in self.peaks[:4])


_WEIGHTS: dict[tuple[int, float], tuple[Array, Array, Array]] = {}  #: by grid: (f, Wk weights, velocity weights)


def _comfort_weights(f: Array) -> tuple[Array, Array]:
    """ISO 2631-1 Wk over 0.4–100 Hz and velocity over 10–1000 Hz on the grid ``f``, as dot-product weights;
    made once per grid in a process (every bag of a fleet has the same), read-only."""
    key = (f.size, float(f[-1]) if f.size else 0.0)
    got = _WEIGHTS.get(key)
    if got is None or not np.array_equal(got[0], f):
        wc, wv = band_weights(f, wk_weighting(f) ** 2, (0.4, 100.0)), band_weights(f, velocity_gain2(f), (10.0, 1000.0))
        for a in (wc, wv):
            a.flags.writeable = False
        if len(_WEIGHTS) >= 16:
            _WEIGHTS.pop(next(iter(_WEIGHTS)))
        _WEIGHTS[key] = got = (f.copy(), wc, wv)
    return got[1], got[2]


class LineAnalysis:
    """Peaks, attribution and comfort values of PSDs on one fixed frequency grid ``f`` (Hz)."""

    def __init__(
        self,
        f: Array,
        p: AnalysisParams,
        watched: Sequence[Watched],
        order_tolerance_hz: float,
        modes: Sequence[Mode] = (),
    ) -> None:
        self.f = f
        self.watched = tuple(watched)
        self.order_tolerance_hz = order_tolerance_hz
        self.modes = list(modes)
        self._w_comfort, self._w_velocity = _comfort_weights(f)
        self.retune(p)

    def retune(self, p: AnalysisParams) -> None:
        self.peak_params = PeakParams(p.f_min_hz, p.f_max_hz, p.prominence_db, p.wlen_hz, 2, p.max_peaks)
        self._tones = ToneFinder(self.f, self.peak_params)

    def _narrow(self, psd: Array, a: Attributed) -> bool:
        df = float(self.f[1] - self.f[0])
        k = min(max(round(a.peak.frequency_hz / df), 0), psd.size - 1)
        return edge_share(psd, k, a.peak.noise_floor) <= 0.25

    def tones(self, psds: list[Array], n_averages: list[int]) -> list[list[Peak]]:
        """The tones of several PSDs of the grid (an epoch's channels) found at once (:meth:`ToneFinder.find_many`)."""
        return self._tones.find_many(psds, n_averages)

    def analyse(
        self, psd: Array, tones: list[Peak], reference_hz: dict[str, float] | None = None, moving: bool = False
    ) -> Spectrum:
        """The sources of ``psd``'s ``tones`` (found by :meth:`tones`) and its comfort values."""
        peaks = attribute(tones, self.watched, self.order_tolerance_hz, reference_hz)
        # what no rotor explains but a mode of the car does is labelled as that mode when the track can excite
        # it (the car moving) or the peak is as wide as a resonance; a narrow line at a mode's frequency on a
        # parked car is a machine no one has catalogued, and stays unknown
        peaks = [
            Attributed(a.peak, m.source, 0)
            if a.source == UNKNOWN
            and (m := label(a.peak.frequency_hz, self.modes))
            and (moving or not self._narrow(psd, a))
            else a
            for a in peaks
        ]
        return Spectrum(
            peaks,
            math.sqrt(max(float(self._w_comfort @ psd), 0.0)),
            math.sqrt(max(float(self._w_velocity @ psd), 0.0)) * 1e3,
        )


def one_x(peaks: Sequence[Attributed], item: str) -> Attributed | None:
    """The 1× peak attributed to ``item``, if any."""
    return next((a for a in peaks if a.source == item and a.harmonic == 1), None)
