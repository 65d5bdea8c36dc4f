"""Bearing defect frequencies from the geometry, against the values the CWRU data centre publishes."""

import pytest

from carbody_monitor.errors import ConfigError
from carbody_monitor.model.bearing import BearingSpec
from carbody_monitor.schema import build

INCH = 0.0254


def test_the_skf_6205_orders_are_the_published_ones():
    """9 balls of 0.3126 in on a 1.537 in pitch circle, 0°: BPFI 5.4152, BPFO 3.5848, BSF 2.3568, FTF 0.3983
    (CWRU Bearing Data Center, drive-end bearing)."""
    o = BearingSpec(elements=9, element_diameter_m=0.3126 * INCH, pitch_diameter_m=1.537 * INCH).defect_orders()
    assert o["inner_race"] == pytest.approx(5.4152, abs=5e-4)
    assert o["outer_race"] == pytest.approx(3.5848, abs=5e-4)
    assert o["rolling_element"] == pytest.approx(2.3568, abs=5e-4)
    assert o["cage"] == pytest.approx(0.3983, abs=5e-4)
    assert o["inner_race"] + o["outer_race"] == pytest.approx(9)  # BPFI + BPFO = n, whatever the geometry


def test_a_contact_angle_moves_the_orders_as_cos():
    a = BearingSpec(elements=12, element_diameter_m=0.01, pitch_diameter_m=0.05, contact_angle_deg=40).defect_orders()
    r = 0.2 * 0.766044443
    assert a["outer_race"] == pytest.approx(6 * (1 - r)) and a["cage"] == pytest.approx(0.5 * (1 - r))


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"elements": 9, "element_diameter_m": 0.01}, "pitch_diameter_m"),
        ({"elements": 9, "element_diameter_m": 0.05, "pitch_diameter_m": 0.04}, "must be <"),
        ({"orders": {"bpfo": 3.0}}, "give bpfo, bpfi, bsf and ftf"),
        ({"orders": {"bpfo": 3, "bpfi": 5, "bsf": 2, "ftf": 0.4}, "elements": 9}, "not both"),
    ],
)
def test_a_bad_bearing_is_one_line(data, words):
    with pytest.raises(ConfigError) as e:
        build(BearingSpec, data, source="m.yaml")
    assert words in str(e.value) and "\n" not in str(e.value)


def test_orders_given_directly():
    o = build(BearingSpec, {"orders": {"bpfo": 3.5, "bpfi": 5.5, "bsf": 2.3, "ftf": 0.4}}, source="x").defect_orders()
    assert o == {"outer_race": 3.5, "inner_race": 5.5, "rolling_element": 2.3, "cage": 0.4}
