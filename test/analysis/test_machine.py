"""Machines without a car model: a machine file, the 1x from its own sensor at any rate, growth normalised by ω²."""

import numpy as np
import pytest

from carbody_monitor.analysis.factory import setup_monitor
from carbody_monitor.analysis.machine import load_machine
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.errors import ConfigError


def machine_file(tmp_path, text):
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return p


RIG = """machine: rig
items:
  motor: {sensor: equipment, rotor_rpm: 1797, harmonics: [1, 2, 3]}
"""


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("machine: x\nitems: {m: {sensor: roof, rotor_hz: 10}}\n", "sensor"),
        ("machine: x\nitems: {m: {sensor: floor, rotor_hz: 10, rotor_rpm: 600}}\n", "give one"),
        ("machine: x\nitems: {m: {sensor: floor}}\n", "search_hz"),
        ("machine: x\nitems: {m: {sensor: floor, rotor_hz: -3}}\n", "rotor_hz"),
        ("machine: x\nitems: {}\n", "items"),
    ],
)
def test_a_bad_machine_file_is_one_line_naming_the_key(tmp_path, text, words):
    with pytest.raises(ConfigError) as e:
        load_machine(machine_file(tmp_path, text))
    assert "\n" not in str(e.value) and words in str(e.value) and "m.yaml" in str(e.value)


def rig_signal(fs, seconds, f1=29.95, amp=0.05, seed=4):
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs * seconds)) / fs
    x = amp * (np.sin(2 * np.pi * f1 * t) + 0.6 * np.sin(4 * np.pi * f1 * t) + 0.4 * np.sin(6 * np.pi * f1 * t))
    return x + 0.02 * rng.standard_normal(t.size) + 0.3 * np.sin(2 * np.pi * 2800.0 * t)  # and a high resonance


@pytest.mark.parametrize("fs", [12000.0, 48000.0])
def test_the_rig_1x_is_found_within_0_2_hz_at_any_rate_and_its_harmonics_labelled(tmp_path, fs):
    p = load_analysis_params(overrides={"machine_config": str(machine_file(tmp_path, RIG)), "resolution_hz": 1.0})
    mon = setup_monitor(p).monitor(fs)
    assert mon.grid.q > 1 and mon.grid.rate_hz <= p.max_analysis_rate_hz
    x = rig_signal(fs, 10.0)
    block = int(fs / 4)
    for k in range(x.size // block):
        mon.feed_block("equipment", x[k * block : (k + 1) * block], (k + 1) / 4, seq=k + 1, t_first=k / 4)
    rep = mon.update(10.0, final=True)
    it = rep.items["motor"]
    assert abs(it.frequency_hz - 29.95) < 0.2
    assert it.estimate is None and it.amplitude["equipment"] == pytest.approx(0.05, rel=0.15)
    labels = {a.harmonic for a in rep.channels["equipment"].peaks if a.source == "motor"}
    assert labels >= {1, 2, 3}
    assert rep.subject == "machine" and rep.vehicle_car == "rig"


def test_a_speed_change_alone_is_no_growth_the_normalised_amplitude_stays(tmp_path):
    text = "machine: fan\nitems:\n  fan: {sensor: equipment, search_hz: [10, 40], slew_hz_per_s: 2.0}\n"
    p = load_analysis_params(overrides={"machine_config": str(machine_file(tmp_path, text)), "baseline_s": 60.0})
    mon = setup_monitor(p).monitor(400.0)
    fs, rng = 400.0, np.random.default_rng(8)
    t = np.arange(int(fs * 400)) / fs
    f = np.where(t < 200, 15.0, 25.0)  # the fan runs faster: its unbalance force grows with ω², nothing else
    x = 0.01 * (f / 15.0) ** 2 * np.sin(2 * np.pi * np.cumsum(f) / fs) + 0.002 * rng.standard_normal(t.size)
    block = 400
    for k in range(x.size // block):
        mon.feed_block("equipment", x[k * block : (k + 1) * block], k + 1.0, seq=k + 1, t_first=float(k))
        rep = mon.update(k + 1.0)
    it = rep.items["fan"]
    assert abs(it.frequency_hz - 25.0) < 0.3 and it.evidence == "order_track"
    assert it.amplitude["equipment"] == pytest.approx(0.01 * (25 / 15) ** 2, rel=0.2)
    assert it.normalised["equipment"] == pytest.approx(0.01, rel=0.2)
    assert it.status == "OK", it.message


def test_a_machine_file_bearing_is_watched_on_the_full_rate_and_named(tmp_path):
    from carbody_monitor.model.bearing import BearingSpec
    from carbody_monitor.sim.bearing_fault import BearingFault

    text = RIG + ("    bearing: {elements: 9, element_diameter_m: 0.00794, pitch_diameter_m: 0.03904}\n")
    text = text.replace("motor: {sensor: equipment, rotor_rpm: 1797, harmonics: [1, 2, 3]}",
                        "motor:\n    sensor: equipment\n    rotor_rpm: 1797\n    harmonics: [1, 2, 3]")
    p = load_analysis_params(overrides={"machine_config": str(machine_file(tmp_path, text)), "resolution_hz": 1.0,
                                        "analysis_interval_s": 1.0})
    fs = 12000.0
    mon = setup_monitor(p).monitor(fs)
    assert mon.grid.q == 3 and "motor" in mon.bearings  # the PSD at 4 kHz, the envelope at 12 kHz
    orders = BearingSpec(elements=9, element_diameter_m=0.00794, pitch_diameter_m=0.03904).defect_orders()
    fault = BearingFault(fs, orders["inner_race"] * 29.95, 29.95, 4200.0, seed=2)
    x = rig_signal(fs, 30.0)
    x += fault.block(x.size, 0.5)
    block = 2048
    for k in range(x.size // block):
        mon.feed_block("equipment", x[k * block : (k + 1) * block], (k + 1) * block / fs, seq=k + 1,
                       t_first=k * block / fs)
        rep = mon.update((k + 1) * block / fs)
    v = rep.items["motor"].verdicts["bearing"]
    assert v.values["defect"] == "inner_race" and v.level == "WARN", v
    assert abs(v.values["frequency_hz"] / (orders["inner_race"] * 29.95) - 1) < 0.01
    assert "bearing inner race defect" in rep.items["motor"].message
