"""The monitor on cars it does not know exactly (the mismatch harness): no false alarms, honest intervals,
WARN soon after a step, calibration, mount changes, rotor drift, a missing equipment sensor.

Data come from the true car (first bending, mount stiffness and mass off, sensor gains, noise, offsets);
the monitor is configured with the nominal car. Durations are short here; bench/bench_robustness.py runs
the hour-long figures.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from carbody_monitor.analysis import calibration as cal
from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.sim.mismatch import Mismatch, Profile, synthesise
from carbody_monitor.validation.robustness import coverage, run_monitor

ERROR_LEVEL = 4.8


@pytest.fixture(scope="module")
def car(cfg):
    return cfg.with_car("in_service", "ventilator_980")


@pytest.fixture(scope="module")
def params():
    return load_analysis_params()


@pytest.fixture(scope="module")
def catalogue():
    return load_catalogue()


def run(car, params, catalogue, m, profile, duration, seed=3, calibration=None):
    return run_monitor(car, params, catalogue, synthesise(car, m, profile, duration, seed=seed), calibration)


HEALTHY = {
    "matched": (Mismatch(), Profile()),
    "mismatched": (Mismatch.issue_case(), Profile()),
    "floor_only": (Mismatch().floor_only(), Profile()),
    "mismatched_floor_only": (Mismatch.issue_case().floor_only(), Profile()),
    "speed_varying": (Mismatch.issue_case(), Profile(speed_kmh=lambda t: 300 + 50 * math.sin(2 * math.pi * t / 300))),
    "rotor_drift": (Mismatch.issue_case(), Profile(rotor_rel=lambda t: 0.02 * math.sin(2 * math.pi * t / 400))),
}


@pytest.mark.parametrize("case", sorted(HEALTHY))
def test_healthy_equipment_at_the_limit_raises_no_alarm(car, params, catalogue, case):
    m, profile = HEALTHY[case]
    pts = run(car, params, catalogue, m, profile, 600.0)
    assert {p.status for p in pts} <= {"OK", "STALE"}, [(p.t, p.status, p.estimate_gm) for p in pts if p.status]
    assert all(p.mount_status in ("OK", "") for p in pts)
    if m.channels == Mismatch().channels:  # the equipment sensor sees the line: an estimate that covers the truth
        assert coverage(pts) >= 0.9
    else:  # floor only: an estimate where the 4 g*m line stands out of the track band, else a bound
        est = [p for p in pts if p.estimate_gm is not None]
        bounds = [p.bound_gm for p in pts if p.bound_gm is not None]
        answered = len(est) + len(bounds)
        assert answered >= 0.9 * len(pts)  # all but the first windows say one or the other
        assert all(b >= 4.0 for b in bounds)  # a bound holds the truth
        if len(est) >= 10:  # estimated (the matched car: Maxwell dampers keep the track out of 35-40 Hz)
            assert coverage(est) >= 0.9


def test_the_rotor_frequency_follows_its_drift_on_its_own_sensor(car, params, catalogue):
    m, profile = HEALTHY["rotor_drift"]
    pts = [p for p in run(car, params, catalogue, m, profile, 600.0) if p.t > 60]
    err = [abs(p.frequency_hz - p.rotor_hz) for p in pts]
    assert max(err) < 0.4 and all(p.evidence == "equipment" for p in pts)  # 18 s averages of a moving line


def test_a_step_to_10_gm_warns_within_two_minutes_and_errors_with_confidence(car, params, catalogue):
    profile = Profile(unbalance_gm=lambda t: 4.0 if t < 300 else 10.0)
    pts = run(car, params, catalogue, Mismatch.issue_case(), profile, 600.0)
    first = next(p for p in pts if p.status in ("WARN", "ERROR"))
    assert 300 <= first.t <= 420, first
    last = pts[-1]
    assert last.status == "ERROR" and last.estimate_gm - 1.645 * last.std_gm > ERROR_LEVEL


def test_gradual_growth_shows_warn_before_error(car, params, catalogue):
    profile = Profile(unbalance_gm=lambda t: 3.0 + 5.0 * max(t - 200, 0) / 1000)  # 3 -> 8 g*m
    pts = run(car, params, catalogue, Mismatch.issue_case(), profile, 1200.0)
    warn = next(p for p in pts if p.status in ("WARN", "ERROR"))
    err = next(p for p in pts if p.status == "ERROR")
    assert warn.status == "WARN" and warn.t < err.t
    assert err.truth_gm > ERROR_LEVEL  # parameter uncertainty alone never makes an ERROR
    assert coverage(pts) >= 0.9


def test_coverage_over_cars_drawn_within_the_tolerances(car, params, catalogue):
    rng = np.random.default_rng(2026)
    shares = []
    for k in range(6):
        m = Mismatch.draw(car, rng)
        profile = Profile(unbalance_gm=lambda t: 2.0 + 6.0 * t / 400)
        shares.append(coverage(run(car, params, catalogue, m, profile, 400.0, seed=10 + k)))
    assert np.mean(shares) >= 0.9, shares


def test_calibration_removes_the_model_error(car, params, catalogue):
    m = Mismatch.issue_case()
    commissioning = run(car, params, catalogue, m, Profile(unbalance_gm=lambda t: 4.0), 120.0, seed=21)
    before = commissioning[-1]
    assert abs(before.estimate_gm / 4.0 - 1) > 0.05  # the model alone is off by the mismatch
    # calibrate from the commissioning run's 1x amplitude (what `carbody-monitor calibrate` does from a bag)
    from carbody_monitor.analysis.monitor import Monitor

    mon = Monitor(dataclasses.replace(params), car, catalogue)
    for seq, b in enumerate(synthesise(car, m, Profile(unbalance_gm=lambda t: 4.0), 120.0, seed=21)):
        for c, x in b.samples.items():
            mon.feed_block(c, x, b.t_end, seq=seq)
        mon.set_speed(b.speed_mps, b.t_end)
        rep = mon.update(b.t_end)
    d = rep.items[car.monitored].detection["equipment"]
    inf = cal.commissioning(cal.Run(d.amplitude, d.amplitude_rel_std, d.frequency_hz), 4.0, 0.1)
    pts = run(car, params, catalogue, m, Profile(unbalance_gm=lambda t: 9.0), 200.0, seed=22,
              calibration={(car.monitored, "equipment"): inf})
    last = pts[-1]
    assert abs(last.estimate_gm / 9.0 - 1) <= 0.05
    assert last.std_gm < before.std_gm * 9.0 / 4.0  # the calibrated estimate carries the smaller uncertainty


def test_a_stiffer_mount_is_its_own_alarm_not_an_unbalance_one(car, params, catalogue):
    profile = Profile(mount_change_at_s=600.0, mount_change_rel=0.2)
    pts = run(car, params, catalogue, Mismatch.issue_case(), profile, 1200.0, seed=5)
    before = [p for p in pts if p.t < 600]
    assert {p.mount_status for p in before} <= {"OK", ""}
    first = next(p for p in pts if p.mount_status in ("WARN", "ERROR"))
    assert 600 <= first.t <= 600 + 600  # within 10 minutes
    assert {p.status for p in pts} <= {"OK", "STALE"}  # the unbalance itself stays healthy
