"""Rolling-bearing defects in the envelope spectrum (their frequencies: :mod:`carbody_monitor.model.bearing`).

**Naming a defect** (:func:`name_defect`) from the squared envelope spectrum averaged over K windows: the
line at each defect frequency is searched within ±``slip`` of it (rolling elements slip: 1–2 %), against
the median of its neighbourhood; an averaged periodogram bin of noise is Gamma(K, 1/K), so the ratio a line
must reach is the Gamma quantile at the false-detection probability over the bins searched. A defect is
named when its fundamental clears ``false_detection`` and its evidence is confirmed by a second line at
``confirm`` (1 %): its 2nd harmonic, or for an inner race a shaft sideband (f ± f_r: the defect turns with
the shaft), for a rolling element a cage sideband (2·BSF ± FTF). The strongest named defect wins.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.quantiles import gamma_isf_over_median
from carbody_monitor.model.bearing import DEFECTS

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class LineFound:
    frequency_hz: float
    ratio: float  # over the neighbourhood's median
    threshold: float

    @property
    def detected(self) -> bool:
        return self.ratio > self.threshold

    @property
    def margin_db(self) -> float:
        return 10 * math.log10(max(self.ratio / self.threshold, 1e-30))


@dataclasses.dataclass(frozen=True)
class BearingEvidence:
    """What the envelope says of one item's bearing at one analysis."""

    t_s: float
    defect: str | None  # outer_race, inner_race, rolling_element, cage, or None
    frequency_hz: float  # the named defect's line (nan when none)
    margin_db: float  # its fundamental's margin over the detection threshold
    line_ratio: float  # the fundamental over its neighbours (a growth measure)
    band_hz: tuple[float, float]
    kurtosis: float  # spectral kurtosis of the band
    raw_kurtosis: float
    crest_factor: float
    rms_bands: dict[str, float]
    lines: dict[str, dict[str, float]]  # per defect: the fundamental's frequency and margin

    def values(self) -> dict[str, Any]:
        """Key–values of the verdict (the JSON and /diagnostics)."""
        return {
            "defect": self.defect, "frequency_hz": self.frequency_hz, "band_hz": list(self.band_hz),
            "kurtosis": self.kurtosis, "margin_db": self.margin_db, "raw_kurtosis": self.raw_kurtosis,
            "crest_factor": self.crest_factor, **{f"rms_{k}_hz": v for k, v in self.rms_bands.items()},
        }


def _line(ses: Array, df: float, f0: float, half: float, averages: int, p: float) -> LineFound | None:
    """The strongest bin within ``f0 ± half`` (Hz) against the median of ±(3·half + 2 Hz) around it."""
    k0, k1 = max(1, math.floor((f0 - half) / df)), math.ceil((f0 + half) / df)
    if k1 >= ses.size - 1 or k1 < k0:
        return None
    reach = max(round((3 * half + 2.0) / df), k1 - k0 + 8)
    lo, hi = max(1, k0 - reach), min(ses.size, k1 + reach + 1)
    neigh = np.concatenate([ses[lo:k0], ses[k1 + 1 : hi]])
    floor = float(np.median(neigh)) if neigh.size else 0.0
    if floor <= 0:
        return None
    j = k0 + int(np.argmax(ses[k0 : k1 + 1]))
    return LineFound(j * df, float(ses[j]) / floor, _threshold(averages, k1 - k0 + 1, p))


@functools.lru_cache(maxsize=4096)
def _threshold(averages: int, bins: int, p: float) -> float:
    """The ratio to the median an average of ``averages`` periodogram bins of noise exceeds with probability
    ``p`` anywhere among ``bins`` (Gamma(K, 1/K) quantile over its median)."""
    return gamma_isf_over_median(averages, p / bins)


def name_defect(
    ses: Array, df: float, shaft_hz: float, orders: dict[str, float], averages: int, slip: float,
    false_detection: float, confirm: float = 0.01,
) -> tuple[str | None, LineFound | None, dict[str, LineFound]]:
    """The defect the averaged SES shows (see the module doc): (name or None, its line, every fundamental)."""
    found: dict[str, LineFound] = {}
    named: list[tuple[str, LineFound]] = []
    for defect in DEFECTS:
        mult = 2.0 if defect == "rolling_element" else 1.0
        f = mult * orders[defect] * shaft_hz
        line = _line(ses, df, f, max(slip * f, 1.5 * df), averages, false_detection)
        if line is None:
            continue
        found[defect] = line
        if not line.detected:
            continue
        f1 = line.frequency_hz
        second = [2 * f1]
        if defect == "inner_race":
            second += [f1 - shaft_hz, f1 + shaft_hz]
        elif defect == "rolling_element":
            ftf = orders["cage"] * shaft_hz
            second += [f1 - ftf, f1 + ftf]
        for g in second:
            c = _line(ses, df, g, max(slip * f1 * 0.5, 1.5 * df), averages, confirm)
            if c is not None and c.detected:
                named.append((defect, line))
                break
    if not named:
        return None, None, found
    # a cage line is also the load-zone modulation of a rolling-element defect: the cage alone, else the other
    others = [d for d in named if d[0] != "cage"] or named
    defect, line = max(others, key=lambda d: d[1].ratio / d[1].threshold)
    return defect, line, found
