"""The simulator's bearing defect: impacts at the defect frequency with slip, one signal whatever the blocks,
and a scenario whose defect the offline analysis names once it is there."""

import json

import numpy as np
import pytest

from carbody_monitor import cli
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.scenarios import VENTILATOR_BEARING, scenario
from carbody_monitor.sim.bearing_fault import BearingFault


def test_blocks_of_any_size_join_into_one_signal():
    a = BearingFault(12000.0, 107.0, 0.0, 3000.0, seed=4)
    b = BearingFault(12000.0, 107.0, 0.0, 3000.0, seed=4)
    whole = a.block(24000, 1.0)
    parts = np.concatenate([b.block(n, 1.0) for n in (1000, 7, 5000, 17993)])
    assert np.allclose(whole, parts)


def test_impacts_come_at_the_defect_rate_with_slip():
    f = BearingFault(12000.0, 100.0, 0.0, 3000.0, slip=0.01, seed=1)
    x = f.block(120000, 1.0)  # 10 s
    peaks = np.flatnonzero((x[1:-1] > 0.9) & (x[1:-1] >= x[:-2]) & (x[1:-1] >= x[2:]))
    starts = peaks[np.r_[True, np.diff(peaks) > 40]]  # one impact each
    intervals = np.diff(starts) / 12000.0
    assert starts.size == pytest.approx(1000, abs=3)
    assert np.mean(intervals) == pytest.approx(0.01, rel=0.01) and 0.005 < np.std(intervals) / 0.01 < 0.02


def test_a_resonance_above_nyquist_is_refused():
    with pytest.raises(ValueError, match="Nyquist"):
        BearingFault(2048.0, 100.0, 0.0, 3000.0)


def test_the_scenario_defect_is_named_after_it_appears(tmp_path, capsys):
    sc = scenario("bearing-defect-growth")
    assert sc.vehicle(load_vehicle_config()).monitored_item.bearing == VENTILATOR_BEARING
    bag = tmp_path / "b"
    code = cli.main(["dataset", "bearing-defect-growth", "--out", str(bag), "--sample-rate", "12000",
                     "--block-size", "2048", "--duration", "200", "--seed", "3"])
    assert code == 0
    capsys.readouterr()
    code = cli.main(["analyze", str(bag), "--json", "--window", "0:38"])  # before the defect (at 40 s here)
    before = json.loads(capsys.readouterr().out)["bags"][0]["equipment"]["ventilator_980"]["detectors"]["bearing"]
    code = cli.main(["analyze", str(bag), "--json"])
    after = json.loads(capsys.readouterr().out)["bags"][0]["equipment"]["ventilator_980"]["detectors"]["bearing"]
    assert code == 0
    assert before["defect"] is None and before["level"] == "OK"
    assert after["defect"] == "outer_race" and after["level"] in ("WARN", "ERROR")
    bpfo = VENTILATOR_BEARING.defect_orders()["outer_race"] * 37.5
    assert abs(after["frequency_hz"] / bpfo - 1) < 0.01
