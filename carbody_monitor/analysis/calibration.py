"""In-service calibration: an item's influence coefficients learned on the car, as field balancing does.

The influence coefficient of an item on a sensor is the sensor's 1× amplitude per unit unbalance force,
``α = A / (U·Ω²)`` in (m/s²)/N: what the model's ``|H(Ω)|`` predicts, measured instead. Two ways to learn it
(ISO 21940-13 / -14 practice):

* **commissioning**: a run with a stated residual unbalance ``U₀`` (e.g. from the balancing machine),
  ``α = A₀ / (U₀Ω²)``;
* **four runs, amplitude only** (no once-per-rev reference): the original state ``A₀`` and three runs with
  a trial mass ``T`` at 0°, 120° and 240°, ``A_k = α·|U + T·e^{iθ_k}|``. Summing the squares over the
  equally spaced trials cancels the cross terms: ``Σ A_k² = 3α²(|U|² + |T|²)`` and ``A₀ = α|U|`` give
  ``α² = (Σ A_k² − 3A₀²) / (3|T|²)``; the angle of ``U`` follows from ``A_k² − A₀² − α²|T|² =
  2α²|U||T| cos(φ − θ_k)``, and the balancing correction is ``|U|`` placed opposite, at ``φ + 180°``.

* **with phase** (a once-per-rev reference recorded, ``rotor/<item>``): the 1× vectors of the original run
  and of one trial run, ``α = (V₁ − V₀)/T``, ``U = V₀/α``, the correction ``−U``.

The result is a calibration file; the monitor and ``analyze`` use its coefficients instead of the model's
FRF (the tolerances then no longer apply, only the calibration's own uncertainty). Measured at one speed of
the rotor, a coefficient is carried to another rotor frequency by the model's FRF shape.
"""

from __future__ import annotations

import cmath
import dataclasses
import datetime
import math
from pathlib import Path
from typing import Any

import yaml

from carbody_monitor import yaml_input
from carbody_monitor.analysis.unbalance import Influence
from carbody_monitor.contract import GM_TO_KGM
from carbody_monitor.errors import ConfigError, write_output


@dataclasses.dataclass(frozen=True)
class Run:
    """One calibration run: a sensor's 1× amplitude (m/s², 0-pk), its relative std, the rotor frequency."""

    amplitude: float
    rel_std: float
    frequency_hz: float


def commissioning(run: Run, unbalance_gm: float, unbalance_std_gm: float) -> Influence:
    """α from a run of known unbalance ``U₀`` (g·m) ± its standard uncertainty."""
    if unbalance_gm <= 0:
        raise ConfigError(f"commissioning unbalance = {unbalance_gm:g} g*m (allowed: > 0)")
    omega2 = (2 * math.pi * run.frequency_hz) ** 2
    gain = run.amplitude / (unbalance_gm * GM_TO_KGM * omega2)
    rel = math.hypot(run.rel_std, unbalance_std_gm / unbalance_gm)
    return Influence(gain, rel, run.frequency_hz)


@dataclasses.dataclass(frozen=True)
class Balancing:
    """What a balancing method finds on one sensor: the influence coefficient, the unbalance, its correction."""

    influence: Influence
    unbalance_gm: float  # the original unbalance |U|
    angle_deg: float  # its angle (from the trial's 0° position or the once-per-rev mark, with the rotation)
    correction_gm: float  # the correction: |U| ...
    correction_angle_deg: float  # ... at this angle (opposite the unbalance)

    def summary(self, radius_m: float | None = None) -> dict[str, float]:
        """The values a calibration file and the CLI report; the correction mass when a radius is given."""
        out = {
            "original_unbalance_gm": self.unbalance_gm,
            "original_angle_deg": self.angle_deg,
            "correction_gm": self.correction_gm,
            "correction_angle_deg": self.correction_angle_deg,
        }
        if radius_m:
            out |= {"correction_mass_g": self.correction_gm / radius_m, "radius_m": radius_m}
        return out


def four_run(original: Run, trials: tuple[Run, Run, Run], trial_gm: float) -> Balancing:
    """The four-run amplitude-only method with trials at 0°, 120°, 240° of ``trial_gm`` (g·m)."""
    a0 = original.amplitude
    ak = [t.amplitude for t in trials]
    theta = [0.0, 2 * math.pi / 3, 4 * math.pi / 3]
    t = trial_gm
    alpha2 = (sum(a * a for a in ak) - 3 * a0 * a0) / (3 * t * t)  # in (m/s²)² per (g·m)²
    if not alpha2 > 0:
        raise ConfigError(
            "four-run method: the trial runs do not differ from the original enough "
            f"(sum of squares {sum(a * a for a in ak):.3g} <= 3 x {a0 * a0:.3g}); use a larger trial mass"
        )
    alpha = math.sqrt(alpha2)
    u = a0 / alpha
    c = [(a * a - a0 * a0 - alpha2 * t * t) / (2 * alpha2 * u * t) if u > 0 else 0.0 for a in ak]
    phi = math.atan2(sum(ci * math.sin(th) for ci, th in zip(c, theta, strict=True)),
                     sum(ci * math.cos(th) for ci, th in zip(c, theta, strict=True)))
    omega2 = (2 * math.pi * original.frequency_hz) ** 2
    gain = alpha / (GM_TO_KGM * omega2)  # (m/s²)/N
    # uncertainty: first order through α² = (ΣA_k² − 3A₀²)/(3T²) with the runs' relative stds
    var = sum((2 * a * a * r.rel_std) ** 2 for a, r in zip(ak, trials, strict=True))
    var += (6 * a0 * a0 * original.rel_std) ** 2
    rel = 0.5 * math.sqrt(var) / (alpha2 * 3 * t * t)
    deg = math.degrees(phi) % 360
    return Balancing(Influence(gain, rel, original.frequency_hz), u, deg, u, (deg + 180) % 360)


def with_phase(
    v0: complex, v1: complex, rel0: float, rel1: float, frequency_hz: float, trial_gm: float, trial_angle_deg: float
) -> Balancing:
    """Single-plane balancing with phase: the original run ``v0`` and one with a trial ``T∠θ`` (``v1``).

    ``α = (V₁ − V₀) / T∠θ`` is the complex influence coefficient, ``U = V₀ / α`` the original unbalance (its
    angle against the once-per-rev mark), and the correction is ``−U``: ``|U|`` at ``∠U + 180°``.
    """
    trial = cmath.rect(trial_gm, math.radians(trial_angle_deg))
    diff = v1 - v0
    if abs(diff) <= 2 * (abs(v0) * rel0 + abs(v1) * rel1):
        raise ConfigError("phase method: the trial run does not differ from the original beyond its noise")
    alpha = diff / trial
    u = v0 / alpha
    rel_alpha = math.hypot(abs(v0) * rel0, abs(v1) * rel1) / abs(diff)
    gain = abs(alpha) / (GM_TO_KGM * (2 * math.pi * frequency_hz) ** 2)
    deg = math.degrees(cmath.phase(u)) % 360
    return Balancing(Influence(gain, rel_alpha, frequency_hz), abs(u), deg, abs(u), (deg + 180) % 360)


def save(
    path: str | Path, car: str, item: str, method: str, by_sensor: dict[str, Influence], extra: dict[str, Any]
) -> None:
    """Write (or update) a calibration file with ``item``'s coefficients."""
    p = Path(path)
    doc: dict[str, Any] = {"calibration": {"car": car, "items": {}}}
    if p.is_file():
        old = yaml_input.read(p)
        if isinstance(old, dict) and isinstance(old.get("calibration"), dict) and old["calibration"].get("car") == car:
            doc = old
    doc["calibration"]["items"][item] = {
        "method": method,
        "date": datetime.date.today().isoformat(),
        "sensors": {
            s: {"gain_ms2_per_n": i.gain, "rel_std": i.rel_std, "frequency_hz": i.frequency_hz}
            for s, i in by_sensor.items()
        },
        **extra,
    }
    write_output(p, yaml.safe_dump(doc, sort_keys=False))


def load(path: str | Path, car: str | None = None) -> dict[tuple[str, str], Influence]:
    """(item, sensor) → :class:`Influence` of a calibration file; one-line errors for a bad file."""
    p = Path(path)
    doc = yaml_input.read(p)
    cal = doc.get("calibration") if isinstance(doc, dict) else None
    if not isinstance(cal, dict) or not isinstance(cal.get("items"), dict):
        raise ConfigError(f"{p}: not a calibration file (no calibration.items mapping)")
    if car is not None and cal.get("car") not in (None, car):
        raise ConfigError(f"{p}: calibration.car = {cal.get('car')!r}, but the monitored car is {car!r}")
    out: dict[tuple[str, str], Influence] = {}
    for item, entry in cal["items"].items():
        sensors = entry.get("sensors") if isinstance(entry, dict) else None
        if not isinstance(sensors, dict):
            raise ConfigError(f"{p}: calibration.items.{item}.sensors must be a mapping")
        for s, v in sensors.items():
            try:
                g, r, f = (float(v[k]) for k in ("gain_ms2_per_n", "rel_std", "frequency_hz"))
            except (KeyError, TypeError, ValueError):
                raise ConfigError(
                    f"{p}: calibration.items.{item}.sensors.{s} needs gain_ms2_per_n, rel_std, frequency_hz numbers"
                ) from None
            if not (g > 0 and math.isfinite(g) and 0 <= r < 1 and 0 < f <= 1000):
                raise ConfigError(
                    f"{p}: calibration.items.{item}.sensors.{s} = gain {g:g}, rel_std {r:g}, {f:g} Hz "
                    "(allowed: gain > 0, 0 <= rel_std < 1, 0 < f <= 1000 Hz)"
                )
            out[(str(item), str(s))] = Influence(g, r, f)
    return out
