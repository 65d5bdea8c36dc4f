"""``import``: logger files (CSV, NPZ, WAV) with their own clocks and units into bags rosbag2 reads."""

import json

import numpy as np
import pytest
from fuzzutil import run
from scipy.io import wavfile

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.rosbag2_rules import check_bag
from carbody_monitor.offline.importer import G, parse_channel
from carbody_monitor.wire.messages import decode_block


def phone_csv(path, seconds=40.0, seed=1):
    """A phone logger: 'ax ay az dt_ms', no header, ~200 Hz, whole-ms jittered intervals, gravity on z, a 12 Hz
    floor line, one garbled row."""
    rng = np.random.default_rng(seed)
    n = int(200 * seconds)
    t = np.floor((np.arange(n) / 199.7 + np.abs(rng.normal(0, 0.001, n))) * 1e3) / 1e3  # stamped in whole ms
    t = np.maximum.accumulate(t)
    dt = np.diff(t, prepend=t[0]) * 1e3
    t = t - t[0]
    az = 9.54 + 0.05 * np.sin(2 * np.pi * 12.0 * t) + 0.01 * rng.standard_normal(n)
    rows = [f"0.249 0.001 {z:.4f} {d:.0f}" for z, d in zip(az, dt, strict=True)]
    rows[min(500, n // 2)] = "0.249 0.001 ##garbled## 5"
    path.write_text("\n".join(rows) + "\n")
    return t


def test_a_phone_csv_with_a_dt_clock_becomes_a_bag_with_its_fitted_rate(tmp_path, capsys):
    src = tmp_path / "ride.csv"
    t = phone_csv(src)
    bag = tmp_path / "ride"
    code, out, err = run(capsys, "import", src, "--out", bag, "--channel", "floor=2", "--dt-column", "3:ms", "--json")
    assert code == 0, err
    doc = json.loads(out)
    true_rate = (t.size - 1) / (t[-1] - t[0])
    assert doc["format"] == "imu" and doc["rate_source"] == "stamps"
    assert doc["sample_rate_hz"] == pytest.approx(true_rate, rel=0.002)
    assert "1 rows with a value that is no number (line 501)" in err  # counted and named, not dropped silently
    assert check_bag(bag) == []
    code, out, err = run(capsys, "analyze", bag, "--json")
    assert code == 0, err
    a = json.loads(out)["bags"][0]
    ch = a["channels"]["/accel/floor"]
    assert a["sample_rate_source"] == "stream_info" and ch["clock"]["stamped"]
    assert ch["status"] == "OK", ch["message"]
    assert ch["counts"]["dropout"] == 1  # the garbled row's sample: filled, counted, no WARN
    assert any(abs(p["frequency_hz"] - 12.0) < 0.3 for p in ch["peaks"])


def test_raw_counts_are_scaled_by_the_unit_given(tmp_path, capsys):
    src = tmp_path / "esp.csv"
    counts = np.array([[-1097, -165, 16459 + (k % 7)] for k in range(3000)])
    src.write_text("A_X[LSB] A_Y[LSB] A_Z[LSB]\n" + "\n".join(" ".join(map(str, r)) for r in counts) + "\n")
    bag = tmp_path / "esp"
    code, _, err = run(capsys, "import", src, "--out", bag, "--channel", "floor=A_Z[LSB]:0.061mg", "--sample-rate", 500)
    assert code == 0, err
    b = open_bag(str(bag))
    b.scan()
    x = np.concatenate([decode_block(m.data)[0] for m in b.messages(["/accel/floor"])])
    assert np.allclose(x, counts[:, 2] * 0.061e-3 * G, rtol=1e-6)  # float32 blocks
    assert b.sample_rate_hz() == 500.0 and check_bag(bag) == []


def test_npz_with_a_time_column_and_wav_with_its_own_rate(tmp_path, capsys):
    rng = np.random.default_rng(2)
    fs = 12000.0
    de = (0.1 * np.sin(2 * np.pi * 30.0 * np.arange(60000) / fs) + 0.01 * rng.standard_normal(60000))[:, None]
    np.savez(tmp_path / "rig.npz", DE=de, t_ms=np.arange(60000) / fs * 1e3, rpm=np.full(60000, 1800.0))
    bag = tmp_path / "rig"
    code, _, err = run(capsys, "import", tmp_path / "rig.npz", "--out", bag, "--channel", "equipment=DE:g",
                       "--time-column", "t_ms:ms", "--rpm-column", "rpm")
    assert code == 0, err
    assert check_bag(bag) == []
    b = open_bag(str(bag))
    b.scan()
    assert "/rotor/rpm" in b.topics
    tone = np.sin(2 * np.pi * 50 * np.arange(16000) / 8000) * 2000
    wavfile.write(tmp_path / "rec.wav", 8000, tone.astype(np.int16))
    code, _, err = run(capsys, "import", tmp_path / "rec.wav", "--out", tmp_path / "w", "--channel", "floor=0:0.001g")
    assert code == 0 and "block at 8000 Hz (wav)" in err
    code, _, err = run(capsys, "import", tmp_path / "rec.wav", "--out", tmp_path / "w2", "--channel", "floor=0",
                       "--sample-rate", 4000)
    assert code == 2 and "the file says 8000 Hz" in err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--channel", "roof=2", "--sample-rate", "100"], "ROLE=COLUMN"),
        (["--channel", "floor=2:furlongs", "--sample-rate", "100"], "unit 'furlongs'"),
        (["--channel", "floor=9", "--sample-rate", "100"], "no such column"),
        (["--channel", "floor=2"], "rate unknown"),
        (["--channel", "floor=2", "--sample-rate", "100", "--dt-column", "3"], "not allowed with"),
    ],
)
def test_bad_import_options_are_one_line_and_exit_2(tmp_path, capsys, args, words):
    src = tmp_path / "ride.csv"
    phone_csv(src, seconds=2.0)
    code, _, err = run(capsys, "import", src, "--out", tmp_path / "b", *args)
    assert code == 2 and words in err and len(err.strip().splitlines()) <= 2, err
    assert not (tmp_path / "b").exists()


def test_the_channel_spec_parses_units_and_scales():
    assert parse_channel("floor=az:g").scale == pytest.approx(G)
    assert parse_channel("center=3:mg").scale == pytest.approx(G * 1e-3)
    assert parse_channel("equipment=A_Z[LSB]:0.061mg").scale == pytest.approx(0.061e-3 * G)
    assert parse_channel("floor=x").scale == 1.0
