"""Baselines and the CUSUM of one sensor's 1x amplitude."""

import math

import numpy as np
import pytest

from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.analysis.trend import Baseline, SensorTrend, load_baselines, save_baselines
from carbody_monitor.errors import ConfigError

P = load_analysis_params(overrides={"baseline_s": 60.0})


def test_cusum_stays_low_on_stationary_scatter_and_climbs_on_a_step():
    rng = np.random.default_rng(0)
    amps = 0.25 * np.exp(0.03 * rng.standard_normal(600))
    tr = SensorTrend(P, binned=False)
    cusums = [tr.update(float(i), a, 300.0) for i, a in enumerate(amps)]
    assert max(cusums) < P.cusum_h
    assert not tr.learning
    rising = [tr.update(600.0 + i, 2 * a, 300.0) for i, a in enumerate(amps[:10])]
    assert rising[-1] > P.cusum_h
    assert tr.ratio == pytest.approx(2.0, rel=0.1)


def test_speed_binned_baseline_judges_each_speed_against_its_own_bin():
    tr = SensorTrend(P, binned=True)
    # learn: 200 km/h -> 0.01, 300 km/h -> 0.03 (track excitation grows with speed)
    for i in range(61):
        tr.update(float(i), 0.01 if i % 2 else 0.03, 200.0 if i % 2 else 300.0)
    assert not tr.learning
    for i in range(61, 200):
        c = tr.update(float(i), 0.03, 300.0)
    assert c < 1.0 and tr.ratio == pytest.approx(1.0)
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
