"""Detectors: each judges one item from its observations and returns a :class:`Verdict`.

A detector is one class with ``name``, ``update(obs) -> Verdict`` and ``retune(params)``; adding
one is that class plus one entry in :data:`DETECTORS`. The item's state is the worst verdict
(:class:`ItemJudge`), so detectors stay independent of each other.

Today's two rules:

- :class:`GrowthDetector` — WARN when the CUSUM of ln(A/A_baseline) on the item's sensor has
  stayed above ``cusum_h`` for ``min_duration_s``; back to OK when it stayed below ``cusum_h/2``
  as long (the baseline and CUSUM are in :mod:`carbody_monitor.analysis.trend`).
- :class:`LimitDetector` — ERROR when the estimated unbalance's lower bound (``error_confidence``) has
  stayed above ``limit_gm·(1 + error_margin)`` for ``min_duration_s``; WARN when its lower bound at the
  smaller ``warn_confidence`` has (probably above, not confirmed); back to OK below ``limit_gm``
  (hysteresis). Both bounds carry the whole uncertainty, the model's included: a car that differs from its
  model within its tolerances (and by the model's form error) is never an alarm at the limit.

Every verdict also says the level its latest evidence supports and, while that is not confirmed (the
condition has not held for ``min_duration_s`` of data yet, or the record ended first), what is needed.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Protocol

from carbody_monitor.analysis.bearing import BearingEvidence
from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.analysis.quantiles import norm_ppf
from carbody_monitor.analysis.report import Verdict
from carbody_monitor.analysis.trend import Baseline, SensorTrend
from carbody_monitor.analysis.unbalance import UnbalanceEstimate
from carbody_monitor.contract import ERROR, FLOOR, OK, WARN, worst


@dataclasses.dataclass(frozen=True)
class Observation:
    """What the monitor knows of one item after an analysis."""

    t: float  # data time, s
    sensor: str  # the sensor the item is judged on
    amplitude: dict[str, float]  # sensor → latest 1× amplitude (m/s² 0-pk) on full PSDs
    speed_kmh: float | None
    estimate: UnbalanceEstimate | None
    learn_from: float | None = None  # data time the baselines' learning window starts (s); None: the first update
    bearing: BearingEvidence | None = None  # the envelope's latest evidence (items with a bearing geometry)
    amplitude_rel_std: dict[str, float] = dataclasses.field(default_factory=dict)  # sensor → its PSD statistics


class Hold:
    """True once a condition has held for ``duration`` seconds of data time."""

    def __init__(self, duration: float) -> None:
        self.duration = duration
        self.since: float | None = None

    def __call__(self, cond: bool, t: float) -> bool:
        if not cond:
            self.since = None
            return False
        if self.since is None:
            self.since = t
        return t - self.since >= self.duration

    def needs(self, t: float, what: str) -> str:
        """``over 3 s of data, 5 s needed to confirm WARN`` while the condition holds but is not yet confirmed."""
        held = t - self.since if self.since is not None else 0.0
        return f"over {held:.0f} s of data, {self.duration:g} s needed to confirm {what}"


class Detector(Protocol):
    name: ClassVar[str]

    def update(self, obs: Observation) -> Verdict: ...

    def retune(self, p: AnalysisParams) -> None: ...


class GrowthDetector:
    """1× amplitude growth against a learned baseline (CUSUM), on every sensor that sees the item."""

    name: ClassVar[str] = "growth"

    def __init__(self, p: AnalysisParams, sensors: tuple[str, ...], binned: tuple[str, ...] = (FLOOR,)) -> None:
        self.trends = {s: SensorTrend(p, binned=(s in binned)) for s in sensors}
        self.level = OK
        self.retune(p)

    def retune(self, p: AnalysisParams) -> None:
        self.p = p
        self._on, self._off = Hold(p.min_duration_s), Hold(p.min_duration_s)
        for tr in self.trends.values():
            tr.retune(p)

    def update(self, obs: Observation) -> Verdict:
        for s, amp in obs.amplitude.items():
            if s in self.trends:
                self.trends[s].update(obs.t, amp, obs.speed_kmh, obs.learn_from, obs.amplitude_rel_std.get(s, 0.0))
        tr = self.trends.get(obs.sensor)
        cusum = tr.cusum.s if tr else 0.0
        growing = self._on(cusum > self.p.cusum_h, obs.t)
        calm = self._off(cusum < self.p.cusum_h / 2, obs.t)
        if self.level == WARN and calm:
            self.level = OK
        elif self.level == OK and growing:
            self.level = WARN
        values = {"cusum": cusum, "learning_baseline": tr.learning if tr else True}
        values.update({f"ratio_{s}": r for s, r in self.ratios().items()})
        evidence, pending = self.level, ""
        if self.level == OK and cusum > self.p.cusum_h:
            evidence = WARN
            pending = f"1x growing (CUSUM {cusum:.1f} > {self.p.cusum_h:g}) {self._on.needs(obs.t, WARN)}"
        elif self.level == WARN and cusum < self.p.cusum_h / 2:
            evidence, pending = OK, f"1x back at its baseline {self._off.needs(obs.t, OK)}"
        reason = "growth detected" if self.level == WARN else ""
        return Verdict(self.level, reason, values, evidence, pending)

    def ratios(self) -> dict[str, float]:
        return {s: t.ratio for s, t in self.trends.items() if math.isfinite(t.ratio)}

    def learning(self, sensor: str) -> bool:
        return self.trends[sensor].learning

    def baselines(self) -> dict[str, Baseline]:
        return {s: t.baseline for s, t in self.trends.items() if t.baseline.frozen}

    def load_baselines(self, by_sensor: dict[str, Baseline]) -> None:
        for s, b in by_sensor.items():
            if s in self.trends:
                self.trends[s].load_baseline(b)


class LimitDetector:
    """The estimated unbalance against the ERROR level ``E = limit × (1 + margin)``, with its uncertainty.

    ERROR when the estimate's lower bound at ``error_confidence`` (one-sided, ``U − z·u``) has stayed above
    ``E`` for ``min_duration_s``; WARN when the lower bound at ``warn_confidence`` has (``z = 1`` at 0.84):
    parameter uncertainty alone never makes an alarm. (Before issue 25 the WARN bound left the model's
    tolerances out, "the data can tell"; on a car built otherwise than its model that raised WARN on healthy
    equipment at the limit.) Back to OK when the estimate has stayed below the limit (hysteresis). No
    estimate (the line not detectable) is no alarm.
    """

    name: ClassVar[str] = "limit"

    def __init__(self, p: AnalysisParams, sensors: tuple[str, ...], binned: tuple[str, ...] = (FLOOR,)) -> None:
        self.level = OK
        self.retune(p)

    def retune(self, p: AnalysisParams) -> None:
        self.p = p
        self.z = norm_ppf(p.error_confidence)
        self.z_warn = norm_ppf(p.warn_confidence)
        self._sure, self._maybe, self._off = Hold(p.min_duration_s), Hold(p.min_duration_s), Hold(p.min_duration_s)

    def update(self, obs: Observation) -> Verdict:
        e = obs.estimate
        u = e.unbalance_gm if e is not None and math.isfinite(e.unbalance_gm) else None
        std = e.std_gm if e is not None and math.isfinite(e.std_gm) else math.inf
        error_level = self.p.limit_gm * (1 + self.p.error_margin)
        lower = u - self.z * std if u is not None else None
        probable = u - self.z_warn * std if u is not None else None
        sure_now = lower is not None and lower > error_level
        maybe_now = probable is not None and probable > error_level
        low_now = u is None or u < self.p.limit_gm
        sure, maybe, low = self._sure(sure_now, obs.t), self._maybe(maybe_now, obs.t), self._off(low_now, obs.t)
        if sure:
            self.level = ERROR
        elif self.level == ERROR and low:
            self.level = OK
        elif self.level == OK and maybe:
            self.level = WARN
        elif self.level == WARN and (u is None or u <= error_level):
            self.level = OK
        reason = ""
        if self.level != OK and e is not None and u is not None:
            word = "above" if self.level == ERROR else "probably above"
            reason = f"unbalance {e.text()} {word} {error_level:g} g*m"
        values = {
            "error_level_gm": error_level,
            "lower_bound_gm": lower if lower is not None else math.nan,
            "warn_lower_bound_gm": probable if probable is not None else math.nan,
        }
        evidence, pending = self.level, ""
        text = e.text() if e is not None else ""
        if sure_now and self.level != ERROR:
            evidence, pending = ERROR, f"unbalance {text} above {error_level:g} g*m {self._sure.needs(obs.t, ERROR)}"
        elif maybe_now and self.level == OK:
            evidence = WARN
            pending = f"unbalance {text} probably above {error_level:g} g*m {self._maybe.needs(obs.t, WARN)}"
        elif low_now and self.level == ERROR:
            evidence, pending = OK, f"unbalance below {self.p.limit_gm:g} g*m {self._off.needs(obs.t, OK)}"
        return Verdict(self.level, reason, values, evidence, pending)


class BearingDetector:
    """A rolling-bearing defect named from the envelope (:mod:`carbody_monitor.analysis.bearing`).

    WARN when a defect has been named for ``min_duration_s`` of data; ERROR when its envelope line has grown
    ``bearing_error_ratio`` times over its level when first named (the learned baseline), for as long; back
    to OK when no defect has been named for as long. Items without a bearing geometry stay OK, ``defect``
    None.
    """

    name: ClassVar[str] = "bearing"

    def __init__(self, p: AnalysisParams, sensors: tuple[str, ...], binned: tuple[str, ...] = (FLOOR,)) -> None:
        self.level = OK
        self.defect: str | None = None
        self.first_ratio: float | None = None
        self.retune(p)

    def retune(self, p: AnalysisParams) -> None:
        self.p = p
        self._on, self._off, self._grown = Hold(p.min_duration_s), Hold(p.min_duration_s), Hold(p.min_duration_s)

    def update(self, obs: Observation) -> Verdict:
        ev = obs.bearing
        if ev is None:
            return Verdict(self.level, self._reason(None), {"defect": None, "frequency_hz": math.nan,
                                                              "band_hz": None, "kurtosis": math.nan})
        named = ev.defect is not None
        on, off = self._on(named, obs.t), self._off(not named, obs.t)
        grown_now = (named and self.first_ratio is not None
                     and ev.line_ratio >= self.p.bearing_error_ratio * self.first_ratio)
        grown = self._grown(grown_now, obs.t)
        if self.level == OK and on:
            self.level, self.defect, self.first_ratio = WARN, ev.defect, ev.line_ratio
        elif self.level != OK and off:
            self.level = OK
        if grown:
            self.level = ERROR
        if named and self.level != OK:
            self.defect = ev.defect
        evidence, pending = self.level, ""
        if named and self.level == OK:
            evidence, pending = WARN, f"{_defect_text(ev.defect)} defect named {self._on.needs(obs.t, WARN)}"
        elif grown_now and self.level != ERROR:
            evidence, pending = ERROR, f"bearing defect line grown {self._grown.needs(obs.t, ERROR)}"
        elif not named and self.level != OK:
            evidence, pending = OK, f"no bearing defect named {self._off.needs(obs.t, OK)}"
        values = ev.values() | {"first_line_ratio": self.first_ratio if self.first_ratio else math.nan}
        return Verdict(self.level, self._reason(ev), values, evidence, pending)

    def _reason(self, ev: BearingEvidence | None) -> str:
        if self.level == OK or self.defect is None:
            return ""
        where = f" at {ev.frequency_hz:.1f} Hz (envelope of {ev.band_hz[0]:.0f}-{ev.band_hz[1]:.0f} Hz)" if (
            ev is not None and math.isfinite(ev.frequency_hz)) else ""
        grown = ", grown" if self.level == ERROR else ""
        return f"bearing {_defect_text(self.defect)} defect{where}{grown}"


def _defect_text(defect: str | None) -> str:
    return (defect or "").replace("_", " ")


#: The registered detectors, run in this order for every item.
DETECTORS: tuple[type[GrowthDetector] | type[LimitDetector] | type[BearingDetector], ...] = (
    GrowthDetector, LimitDetector, BearingDetector,
)


class ItemJudge:
    """The detectors of one item and the state they give together (the worst verdict)."""

    def __init__(self, p: AnalysisParams, sensors: tuple[str, ...], binned: tuple[str, ...] = (FLOOR,)) -> None:
        """``binned``: the sensors whose growth baseline is learned per speed bin (the car's floor: the track's
        excitation under the line changes with speed)."""
        self.detectors = {cls.name: cls(p, sensors, binned) for cls in DETECTORS}
        self.verdicts: dict[str, Verdict] = {n: Verdict(OK) for n in self.detectors}
        self.status = OK
        self.first_warn_s: float | None = None  # data time (s) of the first confirmed WARN or ERROR
        self.first_error_s: float | None = None

    @property
    def evidence(self) -> str:
        """The state the latest evidence supports (the worst of the detectors' evidence)."""
        return worst(*(v.supported for v in self.verdicts.values()))

    @property
    def confirmed(self) -> bool:
        return all(v.confirmed for v in self.verdicts.values())

    @property
    def pending(self) -> str:
        """What is needed to confirm the evidence, "" when it is confirmed."""
        return "; ".join(v.pending for v in self.verdicts.values() if v.pending and not v.confirmed)

    @property
    def growth(self) -> GrowthDetector:
        d = self.detectors[GrowthDetector.name]
        assert isinstance(d, GrowthDetector)
        return d

    def retune(self, p: AnalysisParams) -> None:
        for d in self.detectors.values():
            d.retune(p)

    def update(self, obs: Observation) -> str:
        self.verdicts = {n: d.update(obs) for n, d in self.detectors.items()}
        self.status = worst(*(v.level for v in self.verdicts.values()))
        if self.status in (WARN, ERROR) and self.first_warn_s is None:
            self.first_warn_s = obs.t
        if self.status == ERROR and self.first_error_s is None:
            self.first_error_s = obs.t
        return self.status
