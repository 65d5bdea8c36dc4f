"""Suspension advisor: mount frequency, damping (and location) of a rotating item, by optimisation.

The elastic mount must do two things at once: act as a dynamic vibration absorber (DVA) for the
car body's bending under track excitation, and isolate the rotor's unbalance force. What "best" means
is the objective, named (:data:`OBJECTIVES`):

* ``comfort`` (the default) — the passengers' ride: the mean over the speeds of the ISO 2631-1 Wk-weighted RMS
  acceleration at the car-body centre and on the floor above the item (track PSD + unbalance lines),
  ``J = mean_v [w_c·σ_Wk,centre(v) + w_f·σ_Wk,floor(v)]``;
* ``line`` — the rotor's 1× (and 2×) line on the floor above the item: what passengers feel in their
  feet there, and what the field test's cure (the 7.1 Hz mount) was chosen for;
* ``absorber`` — the car body's centre track FRF at its first bending: the mount as a DVA;
* ``balanced`` — ``comfort`` and ``line``, each relative to the current mount, added. The line can be
  cut by 90 % and more with a very soft mount while the ride changes by tens of percent, so this sum
  is pulled to the softest mount the constraints allow and gives up the absorber effect.

Why ``comfort`` is the default: it is the standard measure of what passengers feel (ISO 2631-1), it
holds both duties of the mount — the bending response the absorber reduces and the unbalance lines
the isolation reduces, each weighted as a passenger feels it — and it does not trade one for the other
by a choice of normalisation. ``line`` answers the field test's question (the floor above the item);
``advise --objective`` shows each.

under the constraints a designer needs: static deflection ``g/(2π f_e)²`` at most ``max_deflection_m``,
RMS mount displacement (item relative to the floor) at most ``max_stroke_m``, and ``f_e`` at least
``margin`` away (relative) from the rotor frequency and its double. The search starts on a coarse
grid and is refined with :func:`scipy.optimize.minimize` (SLSQP, bounds and inequality constraints).

References
----------
Den Hartog, J. P., *Mechanical Vibrations*, 4th ed., McGraw-Hill (1956), §3.3 (the damped vibration
absorber: f_a/f_p = 1/(1+μ), ζ = sqrt(3μ / (8(1+μ)³))).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.comfort import wk_weighting
from carbody_monitor.errors import StudyError
from carbody_monitor.model.assembly import assemble, carbody, equipment
from carbody_monitor.model.frf import force_frf, frequency_grid, rms_response, track_frf, unbalance_lines
from carbody_monitor.model.track import temporal_psd
from carbody_monitor.model.vehicle import Equipment, VehicleConfig

Array = NDArray[np.float64]
G = 9.80665
KMH = 1 / 3.6


OBJECTIVES = ("comfort", "line", "absorber", "balanced")


@dataclasses.dataclass(frozen=True)
class AdvisorSettings:
    """Objective, its weights, and the constraints."""

    objective: str = "comfort"
    speeds_kmh: tuple[float, ...] = (200.0, 300.0, 350.0)
    weight_center: float = 1.0
    weight_floor: float = 1.0
    max_deflection_m: float = 0.025
    max_stroke_m: float = 0.005
    margin: float = 0.2
    f_bounds_hz: tuple[float, float] = (1.0, 30.0)
    xi_bounds: tuple[float, float] = (0.02, 0.4)
    x_bounds_m: tuple[float, float] | None = None  # None: location fixed

    def __post_init__(self) -> None:
        if not self.speeds_kmh or any(not (0 < v <= 600) for v in self.speeds_kmh):
            raise StudyError(f"speeds_kmh = {self.speeds_kmh} (allowed: 0 < v <= 600 km/h, at least one)")
        if self.weight_center < 0 or self.weight_floor < 0 or self.weight_center + self.weight_floor == 0:
            raise StudyError("weights must be >= 0 and not both 0")
        if not 0 <= self.margin < 1:
            raise StudyError(f"margin = {self.margin:g} (allowed: 0 <= margin < 1)")
        if self.objective not in OBJECTIVES:
            raise StudyError(f"objective = {self.objective!r} (allowed: {', '.join(OBJECTIVES)})")


def optimise(
    fun: Callable[[Array], float],
    bounds: Sequence[tuple[float, float]],
    grid: Sequence[Array],
    constraints: Sequence[Callable[[Array], float]] = (),
) -> tuple[Array, float, Array]:
    """Minimise ``fun`` over a box: best feasible point of a coarse grid, refined with SLSQP.

    ``constraints`` are functions that must be >= 0. Returns (x, fun(x), grid values).
    """
    mesh = np.meshgrid(*grid, indexing="ij")
    pts = np.stack([m.ravel() for m in mesh], axis=1)
    vals = np.full(len(pts), np.inf)
    for i, p in enumerate(pts):
        if all(c(p) >= 0 for c in constraints):
            vals[i] = fun(p)
    if not np.isfinite(vals).any():
        raise StudyError("no mount in the search range satisfies the constraints")
    x0 = pts[int(np.argmin(vals))]
    # SLSQP's ftol is absolute: scale the objective to 1 at the grid's best, so that the stop is
    # relative (1e-8) whatever the objective's unit (m/s², or (m/s²)/m for the absorber's peak)
    scale = float(vals.min()) if vals.min() > 0 else 1.0
    from scipy.optimize import minimize  # here, not at the top: the CLI's parser imports this module

    res = minimize(
        lambda p: fun(p) / scale,
        x0,
        method="SLSQP",
        bounds=list(bounds),
        constraints=[{"type": "ineq", "fun": c} for c in constraints],
        options={"ftol": 1e-8, "maxiter": 100},
    )
    ok = res.success and all(c(res.x) >= -1e-9 for c in constraints) and res.fun * scale <= vals.min()
    best = res.x if ok else x0
    return np.asarray(best, dtype=float), float(fun(best)), vals.reshape(mesh[0].shape)


def stroke_rms(cfg: VehicleConfig, item: Equipment, speed_mps: float) -> float:
    """RMS displacement (m) of ``item`` (fitted to ``cfg``) relative to the floor under it: track + lines."""
    from scipy.integrate import trapezoid  # here, as minimize in optimise

    model = assemble(cfg.vehicle, cfg.equipment)  # cfg already carries ``item`` (Advisor.car_with)
    outs = [equipment(item.name), carbody(item.x_m)]
    f = frequency_grid(speed_mps, cfg.track, 200.0) if speed_mps > 0 else np.zeros(0)
    var = 0.0
    if f.size >= 2:
        h = track_frf(model, outs, f, speed_mps)
        rel = np.abs(h[0] - h[1]) ** 2 / (2 * np.pi * f) ** 4
        var += float(trapezoid(rel * temporal_psd(cfg.track, f, speed_mps), f))
    for ln in unbalance_lines(model):
        if ln.item != item.name:
            continue
        h = force_frf(model, outs, ln.item, [ln.f_hz])[:, 0]
        var += (abs(h[0] - h[1]) * ln.force_n / (2 * math.pi * ln.f_hz) ** 2) ** 2 / 2
    return math.sqrt(var)


@dataclasses.dataclass(frozen=True)
class Advice:
    item: str
    objective: str
    current: dict[str, float]
    recommended: dict[str, float]
    objective_current: float
    objective_recommended: float
    isolation: dict[str, float]
    dva_effect: dict[str, float]
    sensitivity: dict[str, float]
    constraints: dict[str, float]
    grid: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["improvement_percent"] = 100 * (1 - self.objective_recommended / self.objective_current)
        d.pop("grid")
        return d


class Advisor:
    """Evaluates and optimises the mount of one item of a car (the other items stay fitted)."""

    def __init__(
        self, cfg: VehicleConfig, item: str, settings: AdvisorSettings, unbalance_gm: float | None = None
    ) -> None:
        self.cfg = cfg
        self.s = settings
        base = cfg.item(item)
        f_rot = base.rotor_frequency
        if f_rot is None:
            raise StudyError(f"{item}: not a rotating item (no rotor_hz or rotor_rpm in {cfg.source})")
        if base.rigid:
            base = base.with_(mount="elastic", f_mount_hz=10.0)
        self.base = base if unbalance_gm is None else base.with_(unbalance_gm=unbalance_gm)
        self.f_rot = float(f_rot)
        self._ref: tuple[float, float] | None = None
        # the car body's first bending, where the absorber acts (the bare body's: the item's mount moves it)
        self.f_bend1 = float(assemble(cfg.vehicle).bending_hz[0]) if cfg.vehicle.n_modes else math.nan

    def item_with(self, f_e: float, xi: float, x: float | None = None) -> Equipment:
        return self.base.with_(f_mount_hz=float(f_e), xi_mount=float(xi), x_m=self.base.x_m if x is None else float(x))

    def car_with(self, item: Equipment) -> VehicleConfig:
        return self.cfg.replace_item(item)

    def comfort(self, item: Equipment) -> float:
        """Mean over the speeds of the weighted Wk RMS at the centre and above the item, m/s²."""
        cfg = self.car_with(item)
        model = assemble(cfg.vehicle, cfg.equipment)
        total = 0.0
        for v in self.s.speeds_kmh:
            r = rms_response(model, [carbody(0.0), carbody(item.x_m)], cfg.track, v * KMH, weighting=wk_weighting).total
            total += self.s.weight_center * r[0] + self.s.weight_floor * r[1]
        return total / len(self.s.speeds_kmh)

    def line(self, item: Equipment) -> float:
        """The item's 1× and 2× lines on the floor above it (root sum of squares of the amplitudes), m/s²."""
        a1 = self.floor_line(item, self.f_rot)
        a2 = self.floor_line(item, 2 * self.f_rot) if item.harmonic2_ratio > 0 else 0.0
        return math.hypot(a1, a2)

    def absorber(self, item: Equipment) -> float:
        """Peak of the centre track FRF around the first bending at the highest speed, (m/s²)/m."""
        return self._bending_peak(item)

    def objective(self, item: Equipment) -> float:
        """The value the settings' objective gives a mount (smaller is better)."""
        name = self.s.objective
        if name == "comfort":
            return self.comfort(item)
        if name == "line":
            return self.line(item)
        if name == "absorber":
            return self.absorber(item)
        ref = self._reference()
        return self.comfort(item) / ref[0] + self.line(item) / ref[1]

    def _reference(self) -> tuple[float, float]:
        if self._ref is None:
            self._ref = (self.comfort(self.base), max(self.line(self.base), 1e-12))
        return self._ref

    def _bending_peak(self, item: Equipment) -> float:
        f1 = self.f_bend1
        cfg = self.car_with(item)
        model = assemble(cfg.vehicle, cfg.equipment)
        f = np.linspace(0.8 * f1, 1.2 * f1, 81)
        return float(np.abs(track_frf(model, [carbody(0.0)], f, max(self.s.speeds_kmh) * KMH)[0]).max())

    def _x(self, p: Array) -> Equipment:
        return self.item_with(p[0], p[1], p[2] if len(p) > 2 else None)

    def constraint_functions(self) -> list[Callable[[Array], float]]:
        s = self.s
        f_min_static = math.sqrt(G / s.max_deflection_m) / (2 * math.pi)
        v_max = max(s.speeds_kmh) * KMH
        return [
            lambda p: p[0] - f_min_static,  # static deflection
            lambda p: abs(p[0] - self.f_rot) / self.f_rot - s.margin,  # away from 1×
            lambda p: abs(p[0] - 2 * self.f_rot) / (2 * self.f_rot) - s.margin,  # away from 2×
            lambda p: s.max_stroke_m - stroke_rms(self.car_with(self._x(p)), self._x(p), v_max),
        ]

    def advise(self) -> Advice:
        s = self.s
        fun = lambda p: self.objective(self._x(p))  # noqa: E731
        f_grid = np.geomspace(s.f_bounds_hz[0], s.f_bounds_hz[1], 12)
        xi_grid = np.linspace(s.xi_bounds[0], s.xi_bounds[1], 6)
        bounds = [s.f_bounds_hz, s.xi_bounds]
        grid = [f_grid, xi_grid]
        if s.x_bounds_m is not None:
            bounds.append(s.x_bounds_m)
            grid.append(np.linspace(*s.x_bounds_m, 5))
        cons = self.constraint_functions()
        best, j_best, vals = optimise(fun, bounds, grid, cons)
        rec = self._x(best)
        j_cur = self.objective(self.base)
        grid_doc: dict[str, Any] = {
            "f_hz": f_grid.tolist(),
            "xi": xi_grid.tolist(),
            "objective": (vals if vals.ndim == 2 else vals.min(axis=2)).tolist(),
        }
        return Advice(
            item=self.base.name,
            objective=s.objective,
            current={
                "f_mount_hz": self.base.mount_frequency,
                "xi_mount": self.base.xi_mount,
                "x_m": self.base.x_m,
                "k_mount_n_per_m": self.base.stiffness,
            },
            recommended={
                "f_mount_hz": rec.mount_frequency,
                "xi_mount": rec.xi_mount,
                "x_m": rec.x_m,
                "k_mount_n_per_m": rec.stiffness,
                "static_deflection_mm": 1e3 * G / (2 * math.pi * rec.mount_frequency) ** 2,
            },
            objective_current=j_cur,
            objective_recommended=j_best,
            isolation=self.isolation(self.base, rec),
            dva_effect=self.dva_effect(self.base, rec),
            sensitivity=self.sensitivity(best, j_best),
            constraints={
                "stroke_rms_mm": 1e3 * stroke_rms(self.car_with(rec), rec, max(s.speeds_kmh) * KMH),
                "max_stroke_mm": 1e3 * s.max_stroke_m,
                "max_deflection_mm": 1e3 * s.max_deflection_m,
                "rotor_hz": self.f_rot,
                "margin": s.margin,
            },
            grid=grid_doc,
        )

    def floor_line(self, item: Equipment, f_hz: float) -> float:
        """Floor 1× (or 2×) amplitude (m/s², 0-pk) above the item from its own unbalance."""
        cfg = self.car_with(item)
        model = assemble(cfg.vehicle, cfg.equipment)
        big_f = item.unbalance * (2 * math.pi * self.f_rot) ** 2 * (1 if f_hz == self.f_rot else item.harmonic2_ratio)
        return float(abs(force_frf(model, [carbody(item.x_m)], item.name, [f_hz])[0, 0]) * big_f)

    def isolation(self, cur: Equipment, rec: Equipment) -> dict[str, float]:
        a0, a1 = self.floor_line(cur, self.f_rot), self.floor_line(rec, self.f_rot)
        out = {
            "rotor_hz": self.f_rot,
            "floor_1x_current": a0,
            "floor_1x_recommended": a1,
            "isolation_percent": 100 * (1 - a1 / a0) if a0 > 0 else math.nan,
        }
        lo, hi = self.f_rot - 2.5, self.f_rot + 2.5  # a 5 Hz band as in the field test (35–40 Hz at 37.5 Hz)
        v = 300.0 if 300.0 in self.s.speeds_kmh else self.s.speeds_kmh[len(self.s.speeds_kmh) // 2]
        band = []
        for it in (cur, rec):
            cfg = self.car_with(it)
            model = assemble(cfg.vehicle, cfg.equipment)
            band.append(float(rms_response(model, [carbody(it.x_m)], cfg.track, v * KMH, band_hz=(lo, hi)).total[0]))
        out.update(
            {
                "band_hz_lo": lo,
                "band_hz_hi": hi,
                "band_speed_kmh": v,
                "band_rms_current": band[0],
                "band_rms_recommended": band[1],
                "band_reduction_percent": 100 * (1 - band[1] / band[0]),
            }
        )
        return out

    def dva_effect(self, cur: Equipment, rec: Equipment) -> dict[str, float]:
        """Car-body centre track FRF magnitude at the first bending frequency, current vs recommended."""
        f1 = self.f_bend1
        mags = [self._bending_peak(it) for it in (cur, rec)]
        return {
            "first_bending_hz": f1,
            "centre_peak_current": mags[0],
            "centre_peak_recommended": mags[1],
            "reduction_percent": 100 * (1 - mags[1] / mags[0]),
        }

    def sensitivity(self, best: Array, j_best: float) -> dict[str, float]:
        out = {}
        for k, name in ((0, "f_mount"), (1, "xi_mount")):
            for sign, tag in ((1.1, "+10%"), (0.9, "-10%")):
                p = best.copy()
                p[k] *= sign
                out[f"{name} {tag}"] = 100 * (self.objective(self._x(p)) / j_best - 1)
        return out
