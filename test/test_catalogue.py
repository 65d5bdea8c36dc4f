"""Attribution of peaks to equipment harmonics, unknown peaks, catalogue validation."""

import pytest

from carbody_monitor.analysis.catalogue import Catalogue, CatalogueItem, attribute, load_catalogue
from carbody_monitor.analysis.peaks import Peak
from carbody_monitor.errors import ConfigError


def pk(f, a=1.0):
    return Peak(f, a, 20.0, 1e-6, 30.0, 0.01)


def test_packaged_catalogue_has_field_test_sources():
    cat = load_catalogue()
    assert cat.item("motor_fan").f_nominal == pytest.approx(48.5)
    assert cat.item("air_conditioner").f_nominal == pytest.approx(100.0)
    assert cat.item("ventilator_980").f_nominal == 37.5


def test_first_order_harmonics_and_unknown():
    cat = Catalogue(
        items=(
            CatalogueItem(name="fan", nominal_hz=52.4, harmonics=(1, 2)),
            CatalogueItem(name="motor", nominal_rpm=2910),
        ),
        order_tolerance_hz=0.3,
    )
    peaks = [pk(52.46, 3.0), pk(104.95, 0.5), pk(28.71), pk(48.99), pk(106.0)]
    res = attribute(peaks, cat)
    assert [(a.source, a.harmonic) for a in res] == [
        ("fan", 1),
        ("fan", 2),
        ("unknown", 0),
        ("motor", 1),
        ("unknown", 0),
    ]


def test_strongest_peak_within_tolerance_wins():
    cat = Catalogue(items=(CatalogueItem(name="v", nominal_hz=37.5, tolerance_hz=1.0),))
    res = attribute([pk(37.1, 0.1), pk(37.8, 2.0)], cat)
    assert [a.source for a in res] == ["unknown", "v"]


def test_bad_catalogue_is_refused(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("items:\n  - {name: a, nominal_hz: 10, tolerance_hz: -1}\n")
    with pytest.raises(ConfigError, match=r"items\[0\].tolerance_hz = -1 Hz is out of range"):
        load_catalogue(bad)
    bad.write_text("items:\n  - {name: a}\n")
    with pytest.raises(ConfigError, match="exactly one of nominal_hz and nominal_rpm"):
        load_catalogue(bad)
