"""Vehicle configuration: the packaged file loads; mistakes give one-line messages."""

import math

import pytest

from carbody_monitor.errors import ConfigError
from carbody_monitor.model.config import load_vehicle_config
from carbody_monitor.model.vehicle import VehicleParams


def write(tmp_path, text):
    p = tmp_path / "v.yaml"
    p.write_text(text)
    return p


def test_packaged_config_has_both_cars_and_default_vehicle(cfg):
    assert cfg.vehicle.m_c == 44000.0
    assert set(cfg.cars) == {"field_test_1", "validation", "in_service"}
    v = cfg.item("ventilator_980")
    assert v.mass_kg == 980.0
    assert v.mount_frequency == pytest.approx(12.3, abs=0.05)
    ft1 = cfg.with_car("field_test_1", "transformer_fan")
    assert ft1.item("motor_fan").rotor_frequency == pytest.approx(2910 / 60)
    assert ft1.item("air_conditioner").rotor_frequency == pytest.approx(100.0)


def test_ei_from_first_bending_frequency():
    v = VehicleParams()
    assert v.bending_stiffness == pytest.approx(5.0e9, rel=0.01)


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("vehicle: {m_c: -5}\n", ["v.yaml", "vehicle.m_c", "-5", "kg", "> 0"]),
        ("vehicle: {zeta_bend: 1.5}\n", ["vehicle.zeta_bend", "1.5", ">= 0 and < 1"]),
        ("vehicle: {mass: 3}\n", ["unknown key vehicle.mass", "allowed keys"]),
        ("track: {spectrum: sncf}\n", ["track.spectrum", "sncf", "tbt3352"]),
        (
            "car: c\nmonitored: a\ncars:\n  c:\n    - {name: a, mass_kg: 100, x_m: 20, f_mount_hz: 5}\n",
            ["x_m = 20 m", "|x_m| < L/2 = 12.1375 m"],
        ),
        (
            "car: c\nmonitored: a\ncars:\n  c:\n    - {name: a, mass_kg: 100, x_m: 1, f_mount_hz: 5, xi_mount: 1.2}\n",
            ["cars.c[0].xi_mount", "1.2", ">= 0 and < 1"],
        ),
        ("vehicle: {m_c: [1, 2]}\n", ["vehicle.m_c", "must be a number"]),
        ("vehicle: [\n", ["malformed YAML", "line"]),
    ],
)
def test_bad_values_give_one_line_naming_file_key_value_range(tmp_path, text, fragments):
    with pytest.raises(ConfigError) as exc:
        load_vehicle_config(write(tmp_path, text))
    msg = str(exc.value)
    assert "\n" not in msg
    for frag in fragments:
        assert frag in msg


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_vehicle_config(tmp_path / "nope.yaml")


def test_numeric_text_is_a_number(tmp_path):
    cfg = load_vehicle_config(write(tmp_path, "vehicle: {J_c: 2.7e6}\n"))
    assert cfg.vehicle.J_c == 2.7e6
    assert math.isclose(cfg.vehicle.J_c, 2.7e6)
