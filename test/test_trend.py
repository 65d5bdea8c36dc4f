"""Baselines, the CUSUM growth detector and the alarm state machine."""

import math

import numpy as np
import pytest

from carbody_monitor.analysis.trend import (
    ERROR,
    OK,
    WARN,
    Baseline,
    ItemTrend,
    TrendParams,
    load_baselines,
    save_baselines,
)
from carbody_monitor.errors import ConfigError

P = TrendParams(baseline_s=60.0, growth_ratio=1.15, sigma_floor=0.03, cusum_h=5.0, min_duration_s=5.0, limit_gm=4.0)


def run(trend, amps, estimates=None, speed=300.0, t0=0.0, dt=1.0):
    states = []
    for i, a in enumerate(amps):
        est = None if estimates is None else estimates[i]
        states.append(trend.update(t0 + i * dt, a, speed, est).status)
    return states


def test_stationary_scatter_never_alarms():
    rng = np.random.default_rng(0)
    amps = 0.25 * np.exp(0.03 * rng.standard_normal(3600))
    tr = ItemTrend(P, binned=False)
    states = run(tr, amps, estimates=4.0 * amps / 0.25)
    assert set(states) == {OK}


def test_step_is_detected_quickly_and_state_climbs_to_error():
    rng = np.random.default_rng(1)
    amps = 0.25 * np.exp(0.03 * rng.standard_normal(300))
    amps[120:] *= 2.0  # 4 -> 8 g*m
    est = 4.0 * amps / 0.25
    tr = ItemTrend(P, binned=False)
    states = run(tr, amps, est)
    assert states[:120] == [OK] * 120
    first_warn = states.index(WARN) if WARN in states else states.index(ERROR)
    assert first_warn - 120 <= 10  # min_duration 5 s + a few updates
    assert states[-1] == ERROR
    assert tr.state.first_error_s is not None and tr.state.first_error_s >= 120


def test_hysteresis_back_to_ok_after_cleaning():
    amps = np.r_[np.full(100, 0.25), np.full(60, 0.5), np.full(100, 0.2)]  # cleaned: 3.2 g*m
    tr = ItemTrend(P, binned=False)
    states = run(tr, amps, 4.0 * amps / 0.25)
    assert ERROR in states[100:160]
    assert states[-1] == OK


def test_speed_binned_baseline_judges_each_speed_against_its_own_bin():
    tr = ItemTrend(P, binned=True)
    # learn: 200 km/h -> 0.01, 300 km/h -> 0.03 (track excitation grows with speed)
    for i in range(61):
        tr.update(float(i), 0.01 if i % 2 else 0.03, 200.0 if i % 2 else 300.0, None)
    assert not tr.state.learning
    for i in range(61, 200):
        st = tr.update(float(i), 0.03, 300.0, None)
    assert st.status == OK and st.ratio == pytest.approx(1.0)
    assert tr.speed_key(None) is None


def test_baseline_roundtrip_and_bad_file(tmp_path):
    b = Baseline()
    for v in (0.1, 0.2, 0.15):
        b.add(math.log(v), 12)
    b.freeze()
    path = tmp_path / "b.json"
    save_baselines(path, {"fan": {"equipment": b}})
    back = load_baselines(path)
    assert back["fan"]["equipment"].get(12) == pytest.approx(b.get(12))
    path.write_text("{not json")
    with pytest.raises(ConfigError, match="malformed baseline file"):
        load_baselines(path)
