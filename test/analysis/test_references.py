"""Timed values (speeds, tachometer references) taken in a batch hold what they hold taken one by one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.analysis.references import TimedValues
from carbody_monitor.model.config import load_vehicle_config


def _state(tv: TimedValues) -> tuple[list[float], list[float]]:
    return list(tv._t), list(tv._v)


@pytest.mark.parametrize("case", ["in order", "past the kept span", "out of order", "older than the newest"])
def test_extend_keeps_what_adding_one_by_one_keeps(case):
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.05, 0.2, 400)) + 10.0
    if case == "past the kept span":
        t = np.cumsum(rng.uniform(1.0, 3.0, 400))
    if case == "out of order":
        t[[50, 51]] = t[[51, 50]]
    v = rng.uniform(0, 90, t.size)
    one, batch = TimedValues(keep_s=60.0), TimedValues(keep_s=60.0)
    one.add(12.0, 1.0)
    batch.add(12.0, 1.0)
    if case == "older than the newest":
        t = t - 5.0  # begins before the value already held
    for a, b in zip(t.tolist(), v.tolist(), strict=True):
        one.add(a, b)
    batch.extend(t.tolist(), v.tolist())
    assert _state(batch) == _state(one)


def test_set_speeds_is_set_speed_of_each_value():
    params, cfg, cat = load_analysis_params(), load_vehicle_config(), load_catalogue()
    rng = np.random.default_rng(8)
    t = np.arange(200) * 0.1
    v = rng.uniform(0, 90, t.size)
    v[[7, 90]] = [math.nan, -1.0]  # refused, as one by one
    one, batch = Monitor(params, cfg, cat), Monitor(params, cfg, cat)
    for a, b in zip(t.tolist(), v.tolist(), strict=True):
        one.set_speed(b, a, a)
    batch.set_speeds(v, t)
    assert _state(batch.speed.values) == _state(one.speed.values)
    assert (batch.speed.latest_mps, batch.speed.received_s) == (one.speed.latest_mps, one.speed.received_s)
    refused = Monitor(params, cfg, cat)
    refused.set_speeds([math.nan, -2.0], [1.0, 2.0])
    assert refused.speed.latest_mps is None and refused.speed.received_s is None


def test_rotor_references_in_an_array_are_each_one_taken_alone():
    params, cfg, cat = load_analysis_params(), load_vehicle_config(), load_catalogue()
    item = cfg.monitored
    rng = np.random.default_rng(9)
    t = np.arange(300) * 0.125 + 5.0
    t[[40, 41]] = t[[41, 40]]  # one out of order
    f = rng.uniform(20, 40, t.size)
    f[[3, 70, 71]] = [math.nan, 0.0, -5.0]  # refused, as one by one
    t[120] = math.inf
    one, batch = Monitor(params, cfg, cat), Monitor(params, cfg, cat)
    for a, b in zip(t.tolist(), f.tolist(), strict=True):
        one.set_rotor_hz(item, b, a)
    batch.set_rotor_hz(item, f, t)
    assert _state(batch.rotor_refs[item]) == _state(one.rotor_refs[item])
    assert len(one.rotor_refs[item]._t) == t.size - 4
    batch.set_rotor_hz("no such item", f, t)  # an item the monitor does not watch: ignored
    assert "no such item" not in batch.rotor_refs
