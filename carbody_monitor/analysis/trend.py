"""Trending of 1× amplitudes against a learned baseline, growth detection and alarm states.

Growth detector: a one-sided **CUSUM** (Page, 1954) on the log amplitude ratio to baseline,
standardised by the baseline's scatter::

    z_t = (ln(A_t / A_base) − 0) / σ,    S_t = max(0, S_{t−1} + z_t − κ),    alarm when S_t > h

CUSUM is chosen over EWMA and Page–Hinkley because a growing unbalance is a persistent upward
shift of the log amplitude, which is the case CUSUM is optimal for (it minimises the worst-case
detection delay for a given false-alarm rate, Lorden 1971; Moustakides 1986); it accumulates
small shifts that an EWMA chart would have to trade against its smoothing, and unlike
Page–Hinkley it is referenced to a fixed learned baseline, not to the running mean, so a slow
ramp cannot be absorbed. The sum is capped at 4h so that a return to the baseline (after
cleaning) clears the alarm in bounded time. ``κ = ln(growth_ratio)/(2σ)`` tunes it to a growth of
``growth_ratio`` (half the shift, the classical choice); σ is the baseline scatter, floored at
``sigma_floor`` so that a very steady baseline does not make it hypersensitive.

The floor baseline is binned by vehicle speed, because track excitation under the 1× line
changes with speed; the equipment baseline is not (the item's own response dominates).

States: OK → WARN when the CUSUM has stayed above ``h`` for ``min_duration_s``; → ERROR when
the estimated unbalance has stayed above ``limit × (1 + error_margin)`` for ``min_duration_s``;
back down when the CUSUM falls below ``h/2`` (WARN) and the estimate below the limit (ERROR),
each for ``min_duration_s`` (hysteresis).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from carbody_monitor.errors import ConfigError

OK, WARN, ERROR, STALE = "OK", "WARN", "ERROR", "STALE"


@dataclasses.dataclass
class Baseline:
    """Mean and scatter of ln(amplitude), learned from samples (optionally per speed bin)."""

    values: dict[int, list[float]] = dataclasses.field(default_factory=dict)
    frozen: dict[int, tuple[float, float, int]] = dataclasses.field(default_factory=dict)

    def add(self, log_amp: float, key: int = 0) -> None:
        self.values.setdefault(key, []).append(log_amp)

    def freeze(self, min_count: int = 3) -> None:
        for k, vals in self.values.items():
            if len(vals) >= min_count:
                self.frozen[k] = (float(np.mean(vals)), float(np.std(vals, ddof=1)), len(vals))

    def get(self, key: int = 0) -> tuple[float, float] | None:
        if key in self.frozen:
            m, s, _ = self.frozen[key]
            return m, s
        return None

    def to_json(self) -> dict[str, Any]:
        return {str(k): {"mean_log": m, "std_log": s, "n": n} for k, (m, s, n) in self.frozen.items()}

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Baseline:
        b = cls()
        for k, v in doc.items():
            b.frozen[int(k)] = (float(v["mean_log"]), float(v["std_log"]), int(v["n"]))
        return b


@dataclasses.dataclass
class Cusum:
    """One-sided upper CUSUM of standardised log ratios."""

    kappa: float
    h: float
    s: float = 0.0

    def update(self, z: float) -> float:
        # capped at 4h: a long excursion must not take proportionally long to forget once the
        # amplitude is back at its baseline (after cleaning); sensitivity below h is unchanged
        self.s = min(max(0.0, self.s + z - self.kappa), 4 * self.h)
        return self.s


@dataclasses.dataclass(frozen=True)
class TrendParams:
    """Growth-detection settings."""

    baseline_s: float = 120.0  # data seconds used to learn the baseline
    growth_ratio: float = 1.15  # amplitude growth the CUSUM is tuned to
    sigma_floor: float = 0.03  # floor of the baseline scatter of ln(A)
    cusum_h: float = 5.0
    min_duration_s: float = 5.0
    limit_gm: float = 4.0
    error_margin: float = 0.2
    speed_bin_kmh: float = 25.0


@dataclasses.dataclass
class ItemState:
    """What the monitor reports for one item."""

    status: str = OK
    cusum: float = 0.0
    ratio: float = math.nan  # amplitude / baseline
    first_warn_s: float | None = None
    first_error_s: float | None = None
    learning: bool = True


class ItemTrend:
    """Baseline, CUSUM and alarm state machine of one item's 1× amplitude on one sensor."""

    def __init__(self, params: TrendParams, binned: bool) -> None:
        self.p = params
        self.binned = binned
        self.baseline = Baseline()
        self.cusum = Cusum(kappa=0.0, h=params.cusum_h)
        self.state = ItemState()
        self._t_start: float | None = None
        self._since: dict[str, float | None] = {"warn_on": None, "warn_off": None, "err_on": None, "err_off": None}

    def speed_key(self, speed_kmh: float | None) -> int | None:
        if not self.binned:
            return 0
        if speed_kmh is None or not math.isfinite(speed_kmh):
            return None
        return int(speed_kmh // self.p.speed_bin_kmh)

    def load_baseline(self, baseline: Baseline) -> None:
        self.baseline = baseline
        self.state.learning = False

    def _held(self, key: str, cond: bool, t: float) -> bool:
        if not cond:
            self._since[key] = None
            return False
        if self._since[key] is None:
            self._since[key] = t
        since = self._since[key]
        assert since is not None
        return t - since >= self.p.min_duration_s

    def update(self, t: float, amplitude: float, speed_kmh: float | None, estimate_gm: float | None) -> ItemState:
        """Feed one 1× amplitude (0-pk) at data time ``t`` (s); returns the state."""
        st = self.state
        key = self.speed_key(speed_kmh)
        if self._t_start is None:
            self._t_start = t
        if amplitude > 0 and key is not None:
            log_a = math.log(amplitude)
            if st.learning:
                self.baseline.add(log_a, key)
                if t - self._t_start >= self.p.baseline_s:
                    self.baseline.freeze()
                    st.learning = False
            else:
                base = self.baseline.get(key)
                if base is not None:
                    mean, std = base
                    sigma = max(std, self.p.sigma_floor)
                    self.cusum.kappa = math.log(self.p.growth_ratio) / (2 * sigma)
                    st.cusum = self.cusum.update((log_a - mean) / sigma)
                    st.ratio = math.exp(log_a - mean)
        self._step_state(t, estimate_gm)
        return st

    def _step_state(self, t: float, estimate_gm: float | None) -> None:
        st, p = self.state, self.p
        est = estimate_gm if estimate_gm is not None and math.isfinite(estimate_gm) else None
        growth = self._held("warn_on", st.cusum > p.cusum_h, t)
        calm = self._held("warn_off", st.cusum < p.cusum_h / 2, t)
        high = self._held("err_on", est is not None and est > p.limit_gm * (1 + p.error_margin), t)
        low = self._held("err_off", est is None or est < p.limit_gm, t)
        if st.status == ERROR:
            if low:
                st.status = WARN if not calm else OK
        elif high:
            st.status = ERROR
        elif st.status == WARN:
            if calm:
                st.status = OK
        elif growth:
            st.status = WARN
        if st.status in (WARN, ERROR) and st.first_warn_s is None:
            st.first_warn_s = t
        if st.status == ERROR and st.first_error_s is None:
            st.first_error_s = t


def save_baselines(path: str | Path, baselines: dict[str, dict[str, Baseline]]) -> None:
    """Write learned baselines (item → sensor → Baseline) as JSON."""
    doc = {item: {sensor: b.to_json() for sensor, b in by.items()} for item, by in baselines.items()}
    Path(path).write_text(json.dumps(doc, indent=2))


def load_baselines(path: str | Path) -> dict[str, dict[str, Baseline]]:
    """Read baselines written by :func:`save_baselines`."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
        return {item: {s: Baseline.from_json(b) for s, b in by.items()} for item, by in doc.items()}
    except FileNotFoundError:
        raise ConfigError(f"{p}: baseline file not found") from None
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigError(f"{p}: malformed baseline file ({exc})") from None
