"""The catalogue refers to vehicle items by name; attribution of peaks to harmonics and unknown peaks."""

import pytest

from carbody_monitor.analysis.catalogue import Catalogue, CatalogueItem, Watched, attribute, load_catalogue
from carbody_monitor.analysis.peaks import Peak
from carbody_monitor.errors import ConfigError


def pk(f, a=1.0):
    return Peak(f, a, 20.0, 1e-6, 30.0, 0.01)


def test_frequencies_come_from_the_vehicle_config_of_the_fitted_car(cfg):
    cat = load_catalogue()
    ft1 = {w.name: w.f_nominal for w in cat.watch(cfg.with_car("field_test_1"))}
    assert ft1["motor_fan"] == pytest.approx(48.5)
    assert ft1["air_conditioner"] == pytest.approx(100.0)
    assert "ventilator_980" not in ft1  # defined, but not fitted to that car
    assert "unidentified" not in ft1  # fitted, but not catalogued: its peak stays unknown
    assert [w.name for w in cat.watch(cfg)] == ["ventilator_980"]
    assert cat.watch(cfg)[0].f_nominal == 37.5


def test_a_name_the_vehicle_config_lacks_is_a_one_line_error(cfg, tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("items:\n  - {name: ventilator_908}\n")
    with pytest.raises(ConfigError, match=r"c.yaml: items\[0\].name = 'ventilator_908' is not an item of") as e:
        load_catalogue(bad).watch(cfg)
    assert "\n" not in str(e.value)


def test_first_order_harmonics_and_unknown():
    items = (Watched("fan", 52.4, 1.0, (1, 2)), Watched("motor", 48.5, 1.0, (1, 2)))
    peaks = [pk(52.46, 3.0), pk(104.95, 0.5), pk(28.71), pk(48.99), pk(106.0)]
    res = attribute(peaks, items, order_tolerance_hz=0.3)
    assert [(a.source, a.harmonic) for a in res] == [
        ("fan", 1),
        ("fan", 2),
        ("unknown", 0),
        ("motor", 1),
        ("unknown", 0),
    ]


def test_strongest_peak_within_tolerance_wins():
    res = attribute([pk(37.1, 0.1), pk(37.8, 2.0)], (Watched("v", 37.5, 1.0, (1, 2)),))
    assert [a.source for a in res] == ["unknown", "v"]


def test_bad_catalogue_is_refused(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("items:\n  - {name: a, tolerance_hz: -1}\n")
    with pytest.raises(ConfigError, match=r"items\[0\].tolerance_hz = -1 Hz is out of range"):
        load_catalogue(bad)
    bad.write_text("items:\n  - {name: a, nominal_hz: 10}\n")
    with pytest.raises(ConfigError, match=r"unknown key items\[0\]\.nominal_hz"):
        load_catalogue(bad)
    with pytest.raises(ValueError, match="unique"):
        Catalogue(items=(CatalogueItem(name="a"), CatalogueItem(name="a")))
