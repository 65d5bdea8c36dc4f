"""The car's modes are named from the model and label the peaks they explain (moving car), not a parked line."""

from __future__ import annotations

import numpy as np
import pytest
from testpaths import ROOT

from carbody_monitor.analysis.modes import car_modes, label
from carbody_monitor.model.assembly import assemble


@pytest.fixture(scope="module")
def demo_car(cfg):
    return cfg.with_car("in_service", "ventilator_980")


def test_modes_named_by_their_dominant_motion(demo_car):
    modes = {m.name: m for m in car_modes(demo_car)}
    model = assemble(demo_car.vehicle, demo_car.equipment)
    assert modes["first bending"].frequency_hz == pytest.approx(model.bending_hz[0], rel=0.05)
    assert modes["second bending"].frequency_hz == pytest.approx(27.6, abs=0.3)
    assert {"car-body bounce", "car-body pitch", "ventilator_980 on its mount"} <= set(modes)
    m = modes["ventilator_980 on its mount"]
    e = demo_car.item("ventilator_980")
    assert m.frequency_hz == pytest.approx(e.mount_frequency, rel=0.1)
    # the band is 2 sigma of the configured tolerances: the bending +-10 % at 5 % (1 sigma)
    b = modes["first bending"]
    assert (b.high_hz - b.low_hz) / b.frequency_hz == pytest.approx(4 * demo_car.tolerances.first_bending_rel)


def test_the_demo_cars_unknown_peaks_are_its_modes(demo_car):
    modes = car_modes(demo_car)
    assert label(9.6, modes).name == "first bending"  # type: ignore[union-attr]
    assert label(27.5, modes).name == "second bending"  # type: ignore[union-attr]
    assert label(19.0, modes) is None  # nothing of the car there: stays unknown


def test_a_cars_modes_are_computed_once_and_follow_its_tolerances(demo_car):
    """car_modes is cached per car: its result equals the computation anew, a caller's change to the list stays
    its own, and other tolerances are another car (other bands)."""
    import dataclasses

    from carbody_monitor.analysis import modes as modes_mod

    first = car_modes(demo_car)
    first.clear()
    again = car_modes(demo_car)
    assert again and again == modes_mod._modes(demo_car.vehicle, tuple(demo_car.equipment), demo_car.tolerances,
                                                0.25, 200.0)
    wider = dataclasses.replace(demo_car, tolerances=dataclasses.replace(demo_car.tolerances, first_bending_rel=0.1))
    b, b_wide = ({m.name: m for m in car_modes(c)}["first bending"] for c in (demo_car, wider))
    assert b_wide.frequency_hz == b.frequency_hz and b_wide.high_hz - b_wide.low_hz == pytest.approx(
        2 * (b.high_hz - b.low_hz))


def test_a_moving_car_labels_modes_and_a_parked_line_stays_unknown():
    from carbody_monitor.offline.analyze import analyze_bag

    root = ROOT / "bags"
    moving = analyze_bag(str(root / "unbalance-growth")).report
    floor = {a.source: a.peak.frequency_hz for a in moving.channels["floor"].peaks}
    # the loaded car's bendings (the bare body's 10 and 27.6 Hz, lowered by the 980 kg item and the dampers)
    assert 8.5 < floor["mode: first bending"] < 10.5 and 25.0 < floor["mode: second bending"] < 28.5
    parked = analyze_bag(str(root / "parked-before-cleaning")).report
    srcs = {round(a.peak.frequency_hz, 1): a.source for a in parked.channels["floor"].peaks}
    assert srcs[28.7] == "unknown"  # the field test's unidentified line, inside the second bending's band
    assert np.isfinite(list(srcs)).all()
