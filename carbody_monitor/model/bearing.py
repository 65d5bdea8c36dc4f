"""Rolling-bearing defect frequencies from the bearing's geometry (the ``bearing:`` key of an item).

Multiples of the shaft frequency f_r, for n rolling elements of diameter d on the pitch diameter D at the
contact angle φ (R. B. Randall and J. Antoni, "Rolling element bearing diagnostics — A tutorial", MSSP 25
(2011) 485–520, eq. 1–4)::

    FTF  = 1/2 (1 − d/D cos φ)                 cage (fundamental train)
    BPFO = n/2 (1 − d/D cos φ)                 ball pass, outer race
    BPFI = n/2 (1 + d/D cos φ)                 ball pass, inner race
    BSF  = D/(2d) (1 − (d/D cos φ)²)           ball spin (a rolling-element defect strikes both races: 2×BSF)

Or the orders themselves (``orders: {bpfo, bpfi, bsf, ftf}``) as a bearing maker's catalogue gives them.
"""

from __future__ import annotations

import dataclasses
import math

from carbody_monitor.schema import param

DEFECTS = ("outer_race", "inner_race", "rolling_element", "cage")
ORDER_KEYS = {"outer_race": "bpfo", "inner_race": "bpfi", "rolling_element": "bsf", "cage": "ftf"}


@dataclasses.dataclass(frozen=True)
class BearingSpec:
    """A bearing of an item: its geometry, or its defect orders directly (multiples of the shaft speed)."""

    elements: int | None = param(None, ge=3, le=200, doc="rolling elements")
    element_diameter_m: float | None = param(None, unit="m", gt=0, le=1, doc="rolling element diameter d")
    pitch_diameter_m: float | None = param(None, unit="m", gt=0, le=5, doc="pitch diameter D")
    contact_angle_deg: float = param(0.0, unit="deg", ge=0, lt=90, doc="contact angle")
    orders: dict[str, float] = param(default_factory=dict, doc="bpfo, bpfi, bsf, ftf (x shaft speed) instead")

    def __post_init__(self) -> None:
        geometry = (self.elements, self.element_diameter_m, self.pitch_diameter_m)
        if self.orders:
            unknown = sorted(set(self.orders) - set(ORDER_KEYS.values()))
            if unknown or set(self.orders) != set(ORDER_KEYS.values()):
                raise ValueError(f"orders: give bpfo, bpfi, bsf and ftf (got {', '.join(sorted(self.orders))})")
            if not all(math.isfinite(v) and 0 < v < 1000 for v in self.orders.values()):
                raise ValueError("orders: each must be > 0 and < 1000 (multiples of the shaft speed)")
            if any(g is not None for g in geometry):
                raise ValueError("give the geometry or the orders, not both")
            return
        if any(g is None for g in geometry):
            raise ValueError("give elements, element_diameter_m and pitch_diameter_m (or orders)")
        assert self.element_diameter_m is not None and self.pitch_diameter_m is not None
        if self.element_diameter_m >= self.pitch_diameter_m:
            raise ValueError(f"element_diameter_m = {self.element_diameter_m:g} m must be < pitch_diameter_m")

    def defect_orders(self) -> dict[str, float]:
        """Defect frequencies as multiples of the shaft frequency, by defect name."""
        if self.orders:
            return {d: float(self.orders[k]) for d, k in ORDER_KEYS.items()}
        assert self.elements and self.element_diameter_m and self.pitch_diameter_m
        r = self.element_diameter_m / self.pitch_diameter_m * math.cos(math.radians(self.contact_angle_deg))
        n = self.elements
        return {
            "outer_race": n / 2 * (1 - r),
            "inner_race": n / 2 * (1 + r),
            "rolling_element": self.pitch_diameter_m / (2 * self.element_diameter_m) * (1 - r * r),
            "cage": 0.5 * (1 - r),
        }


