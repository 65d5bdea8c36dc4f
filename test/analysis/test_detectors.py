"""The growth and limit detectors, their hysteresis, and the item state they give together."""

from dataclasses import dataclass

import numpy as np

from carbody_monitor.analysis.detectors import DETECTORS, ItemJudge, Observation
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.analysis.unbalance import UnbalanceEstimate
from carbody_monitor.contract import ERROR, OK, WARN

P = load_analysis_params(overrides={"baseline_s": 60.0})


@dataclass
class Run:
    judge: ItemJudge
    states: list


def run(amps, estimates=None, sensor="equipment", speed=300.0):
    judge = ItemJudge(P, ("equipment", "floor"))
    states = []
    for i, a in enumerate(amps):
        est = None if estimates is None else UnbalanceEstimate(float(estimates[i]), 0.0, sensor, 37.5)
        states.append(judge.update(Observation(float(i), sensor, {sensor: float(a)}, speed, est)))
    return Run(judge, states)


def test_stationary_scatter_never_alarms():
    rng = np.random.default_rng(0)
    amps = 0.25 * np.exp(0.03 * rng.standard_normal(3600))
    assert set(run(amps, 4.0 * amps / 0.25).states) == {OK}


def test_step_is_detected_quickly_and_state_climbs_to_error():
    rng = np.random.default_rng(1)
    amps = 0.25 * np.exp(0.03 * rng.standard_normal(300))
    amps[120:] *= 2.0  # 4 -> 8 g*m
    r = run(amps, 4.0 * amps / 0.25)
    assert r.states[:120] == [OK] * 120
    first_alarm = next(i for i, s in enumerate(r.states) if s in (WARN, ERROR))
    assert first_alarm - 120 <= 10  # min_duration 5 s + a few updates
    assert r.states[-1] == ERROR
    assert r.judge.first_error_s is not None and r.judge.first_error_s >= 120
    assert r.judge.first_warn_s is not None and r.judge.first_warn_s <= r.judge.first_error_s


def test_growth_alone_is_a_warning_and_the_limit_alone_an_error():
    amps = np.r_[np.full(100, 0.25), np.full(100, 0.4)]
    growth_only = run(amps)  # no estimate: only the growth detector can speak
    assert growth_only.states[-1] == WARN
    assert growth_only.judge.verdicts["growth"].reason == "growth detected"
    limit_only = run(np.full(50, 0.25), np.full(50, 6.0))  # steady amplitude, estimate above 4.8 g*m
    assert limit_only.states[-1] == ERROR and limit_only.judge.verdicts["growth"].level == OK


def test_hysteresis_back_to_ok_after_cleaning():
    amps = np.r_[np.full(100, 0.25), np.full(60, 0.5), np.full(100, 0.2)]  # cleaned: 3.2 g*m
    r = run(amps, 4.0 * amps / 0.25)
    assert ERROR in r.states[100:160]
    assert r.states[-1] == OK


def test_live_retune_changes_the_limit():
    r = run(np.full(30, 0.25), np.full(30, 5.0))  # 5 g*m > 4.8: ERROR
    assert r.states[-1] == ERROR
    import dataclasses

    r.judge.retune(dataclasses.replace(P, limit_gm=10.0))
    est = UnbalanceEstimate(5.0, 0.0, "equipment", 37.5)
    for t in range(30, 45):
        s = r.judge.update(Observation(float(t), "equipment", {"equipment": 0.25}, 300.0, est))
    assert s == OK


def test_registry_names_are_unique():
    names = [d.name for d in DETECTORS]
    assert len(set(names)) == len(names) == 3 and "bearing" in names
