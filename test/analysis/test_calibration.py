"""Calibration: the commissioning and four-run methods against exact cases, the file, and the estimate it gives."""

from __future__ import annotations

import cmath
import math

import pytest

from carbody_monitor.analysis import calibration as cal
from carbody_monitor.analysis.calibration import Run
from carbody_monitor.contract import GM_TO_KGM
from carbody_monitor.errors import ConfigError


def test_commissioning_is_amplitude_over_known_force():
    inf = cal.commissioning(Run(0.5, 0.01, 37.5), 4.0, 0.2)
    assert inf.gain == pytest.approx(0.5 / (4.0 * GM_TO_KGM * (2 * math.pi * 37.5) ** 2))
    assert inf.rel_std == pytest.approx(math.hypot(0.01, 0.05))


@pytest.mark.parametrize(("u_gm", "phi_deg"), [(6.0, 40.0), (3.0, 250.0)])
def test_four_run_recovers_the_unbalance_its_angle_and_the_correction(u_gm, phi_deg):
    alpha = 0.07  # m/s2 per g*m
    t = 5.0
    u = cmath.rect(u_gm, math.radians(phi_deg))
    amps = [alpha * abs(u + cmath.rect(t, math.radians(a))) for a in (0, 120, 240)]
    res = cal.four_run(Run(alpha * u_gm, 0.01, 37.5), tuple(Run(a, 0.01, 37.5) for a in amps), t)  # type: ignore[arg-type]
    assert res.unbalance_gm == pytest.approx(u_gm, rel=1e-9)
    assert res.angle_deg == pytest.approx(phi_deg, abs=1e-6)
    assert res.correction_angle_deg == pytest.approx((phi_deg + 180) % 360, abs=1e-6)
    assert res.influence.gain == pytest.approx(alpha / (GM_TO_KGM * (2 * math.pi * 37.5) ** 2))
    assert 0 < res.influence.rel_std < 0.1


def test_four_run_refuses_trials_too_small_to_tell():
    with pytest.raises(ConfigError, match="larger trial mass"):
        cal.four_run(Run(1.0, 0.01, 37.5), (Run(0.9, 0.01, 37.5),) * 3, 0.01)  # type: ignore[arg-type]


def test_the_file_round_trips_and_bad_files_give_one_line(tmp_path):
    p = tmp_path / "cal.yaml"
    cal.save(p, "in_service", "ventilator_980", "commissioning", {"equipment": cal.Influence(1.1e-3, 0.02, 37.5)}, {})
    got = cal.load(p, "in_service")
    assert got[("ventilator_980", "equipment")].gain == pytest.approx(1.1e-3)
    with pytest.raises(ConfigError, match="monitored car is 'validation'"):
        cal.load(p, "validation")
    bad = "{equipment: {gain_ms2_per_n: -1, rel_std: 0, frequency_hz: 3}}"
    p.write_text(f"calibration: {{car: x, items: {{v: {{sensors: {bad}}}}}}}")
    with pytest.raises(ConfigError, match="allowed: gain > 0"):
        cal.load(p)
