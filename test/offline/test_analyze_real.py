"""``analyze`` on bags as a driver and ``ros2 bag record`` leave them: any topic, axis, rate and speed source."""

import json

import numpy as np
import pytest
from fuzzutil import run

from carbody_monitor.contract import FLOAT64, ODOMETRY, TWIST_STAMPED
from carbody_monitor.offline.driver_bag import write_driver_bag

FS = 497.3  # an odd rate: the stamps must say it



def driver(tmp_path, seconds=60.0, speed_type=FLOAT64, name="drv", equal_stamps=False, seed=3):
    """Jittered and sometimes repeated stamps at FS, gravity on z, a 24 Hz line on y only, speed 20 m/s."""
    rng = np.random.default_rng(seed)
    n = int(FS * seconds)
    t = np.arange(n) / FS + np.abs(rng.normal(0, 4e-4, n))
    t = np.floor(t * 1e3) / 1e3  # whole-ms stamps: repeats
    if equal_stamps:
        t[:] = 5.0
    acc = 0.01 * rng.standard_normal((n, 3))
    acc[:, 1] += 0.08 * np.sin(2 * np.pi * 24.0 * np.arange(n) / FS)
    acc[:, 2] += 9.81
    tv = np.arange(0, seconds, 0.1)
    return write_driver_bag(tmp_path / name, {"/imu_floor/data": (t + 1.7e9, acc)},
                            speed=(tv + 1.7e9, np.full(tv.size, 20.0)), speed_topic="/odom", speed_type=speed_type)


def analysed(capsys, *argv):
    code, out, err = run(capsys, "analyze", *argv, "--json")
    assert code == 0, err
    return json.loads(out)["bags"][0]


def test_a_driver_topic_is_mapped_with_its_axis_and_its_rate_comes_from_the_stamps(tmp_path, capsys):
    bag = driver(tmp_path)
    code, _, err = run(capsys, "analyze", bag)
    assert code == 2 and "no usable topic" in err and "/imu_floor/data (sensor_msgs/msg/Imu)" in err
    a = analysed(capsys, bag, "--topic", "floor=/imu_floor/data:y")
    assert a["sample_rate_source"] == "stamps" and a["sample_rate_hz"] == pytest.approx(FS, rel=1e-3)
    ch = a["channels"]["/imu_floor/data"]
    assert ch["status"] == "OK", ch["message"]  # repeated stamps counted, not raised
    assert ch["clock"]["repeated_stamps"] > 0 and ch["counts"]["repeated_stamp"] > 0
    assert any(abs(p["frequency_hz"] - 24.0) < 0.3 for p in ch["peaks"])
    z = analysed(capsys, bag, "--topic", "floor=/imu_floor/data:z")["channels"]["/imu_floor/data"]
    assert not any(abs(p["frequency_hz"] - 24.0) < 0.3 for p in z["peaks"])  # the line is on y only
    assert np.isfinite(z["weighted_rms_record_ms2"]) and z["weighted_rms_record_ms2"] < 0.05  # gravity removed


@pytest.mark.parametrize("kind", [FLOAT64, TWIST_STAMPED, ODOMETRY])
def test_speed_from_float64_twist_or_odometry(tmp_path, capsys, kind):
    bag = driver(tmp_path, seconds=30.0, speed_type=kind)
    a = analysed(capsys, bag, "--topic", "floor=/imu_floor/data:y", "--speed-topic", "/odom")
    assert a["speed_kmh_median"] == pytest.approx(72.0, rel=1e-6)


def test_window_machine_and_the_one_line_reasons(tmp_path, capsys):
    bag = driver(tmp_path)
    a = analysed(capsys, bag, "--topic", "floor=/imu_floor/data:y", "--window", "10:40")
    assert a["duration_s"] == pytest.approx(30.0, abs=0.5)
    machine = tmp_path / "fan.yaml"
    machine.write_text("machine: fan\nitems:\n  fan: {sensor: floor, rotor_hz: 24.0}\n")
    m = analysed(capsys, bag, "--topic", "floor=/imu_floor/data:y", "--machine", machine)
    assert m["subject"] == "machine" and abs(m["equipment"]["fan"]["frequency_hz"] - 24.0) < 0.1
    assert m["equipment"]["fan"]["unbalance_gm"] is None  # no g*m without a vehicle model
    code, _, err = run(capsys, "analyze", bag, "--topic", "floor=/imu_floor/data:y", "--window", "10:13")
    assert code == 2 and "too short: " in err and "needed at 0.25 Hz resolution" in err
    code, _, err = run(capsys, "analyze", bag, "--topic", "floor=/nope")
    assert code == 2 and "--topic floor=/nope: no such topic" in err
    code, _, err = run(capsys, "analyze", bag, "--topic", "floor=/imu_floor/data:y", "--speed-topic", "/imu_floor/data")
    assert code == 2 and "--speed-topic /imu_floor/data: type sensor_msgs/msg/Imu" in err
    flat = driver(tmp_path, seconds=5.0, name="flat", equal_stamps=True)
    code, _, err = run(capsys, "analyze", flat, "--topic", "floor=/imu_floor/data")
    assert code == 2 and "rate unknown" in err
    for e in (err,):
        assert len(e.strip().splitlines()) == 1


def test_the_driver_bag_and_the_imported_file_give_the_same_answer(tmp_path, capsys):
    rng = np.random.default_rng(9)
    n = int(FS * 40)
    t = np.floor((np.arange(n) / FS + np.abs(rng.normal(0, 4e-4, n))) * 1e3) / 1e3
    z = 9.81 + 0.05 * np.sin(2 * np.pi * 17.0 * np.arange(n) / FS) + 0.01 * rng.standard_normal(n)
    acc = np.zeros((n, 3))
    acc[:, 2] = z
    bag = write_driver_bag(tmp_path / "drv", {"/imu/data": (t + 1.7e9, acc)})
    csv = tmp_path / "log.csv"
    csv.write_text("time,az\n" + "\n".join(f"{ti:.3f},{float(zi)!r}" for ti, zi in zip(t, z, strict=True)) + "\n")
    code, _, err = run(capsys, "import", csv, "--out", tmp_path / "imp", "--channel", "floor=az",
                       "--time-column", "time")
    assert code == 0, err
    a = analysed(capsys, bag, "--topic", "floor=/imu/data")
    b = analysed(capsys, tmp_path / "imp")
    assert a["sample_rate_hz"] == pytest.approx(b["sample_rate_hz"], rel=1e-9)
    ca, cb = a["channels"]["/imu/data"], b["channels"]["/accel/floor"]
    assert [p["frequency_hz"] for p in ca["peaks"]] == [p["frequency_hz"] for p in cb["peaks"]]
    assert ca["weighted_rms_record_ms2"] == pytest.approx(cb["weighted_rms_record_ms2"], rel=1e-6)
