"""Real recordings through both ways in: a driver's bag and ``carbody-monitor import``, analysed offline.

Every signal the product was built on came from its own simulator; these did not (see the data folder's
README): tram floors (a phone at ~200 Hz with a jittered dt clock, an ESP32 at 500 Hz in raw LSB), the CWRU
bearing rig (48 kHz and 12 kHz, 1797 r/min) and a washing machine's spin cycle (~203 Hz, repeated stamps).

Each recording is written twice: as a ROS 2 IMU driver and ``ros2 bag record`` would leave it
(:func:`carbody_monitor.offline.driver_bag.write_driver_bag`: ``sensor_msgs/Imu`` per sample on a topic of
the driver's name, header stamps from the recording's clock, no stream_info, no custom_data — rosbags' v9
writer), and through ``carbody-monitor import`` (CSV/NPZ with the recording's clock or rate). Both bags are
analysed by ``carbody-monitor analyze`` as processes (the driver's with ``--topic``) and must agree.

The data folder is ``CARBODY_REAL_DATA`` (default ``../shared/data/real`` beside the repository); without it
this prints one line and exits 0. Never copy the recordings into the repository (their licences differ).
Baseline for the rates: the median stamp interval (what a naive reader takes).

    python bench/bench_real.py [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-m", "carbody_monitor.cli"]
G = 9.80665
SHAFT_HZ = 1797 / 60
WASHER_PLATEAUS = ((290.0, 360.0, 16.6), (385.0, 455.0, 19.3))  #: (from s, to s, Hz) as read off its spectrogram


def data_dir() -> Path:
    return Path(os.environ.get("CARBODY_REAL_DATA", ROOT.parent / "shared" / "data" / "real"))


def analyze(bag: Path, *args: str) -> dict[str, Any]:
    res = subprocess.run([*CLI, "analyze", str(bag), "--json", *args], capture_output=True, text=True, cwd=ROOT)
    if res.returncode not in (0, 2):
        raise RuntimeError(f"analyze {bag}: exit {res.returncode}: {res.stderr.strip()[-500:]}")
    doc = json.loads(res.stdout)
    if doc["failed"]:
        return {"error": doc["bags"][0]["error"]}
    return dict(doc["bags"][0])


def import_file(src: Path, out: Path, *args: str) -> None:
    res = subprocess.run([*CLI, "import", str(src), "--out", str(out), *args], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"import {src}: {res.stderr.strip()}")


def driver_bag(out: Path, topic: str, stamps: np.ndarray, acc: np.ndarray) -> Path:
    from carbody_monitor.offline.driver_bag import write_driver_bag

    return write_driver_bag(out, {topic: (stamps + 1.7e9, acc)})


def summary(doc: dict[str, Any]) -> dict[str, Any]:
    """What must agree between the two ways in."""
    if "error" in doc:
        return {"error": doc["error"]}
    ch = next(iter(doc["channels"].values()))
    return {
        "rate_hz": round(doc["sample_rate_hz"], 3),
        "status": ch["status"],
        "items": {n: e["status"] for n, e in doc["equipment"].items()},
        "wk_rms": round(ch["weighted_rms_record_ms2"], 5),
        "peaks": [round(p["frequency_hz"], 2) for p in ch["peaks"][:3]],
    }


def worst(doc: dict[str, Any]) -> str:
    levels = [c["status"] for c in doc["channels"].values()] + [e["status"] for e in doc["equipment"].values()]
    return "ERROR" if "ERROR" in levels else "WARN" if "WARN" in levels else "OK"


def tram_phone(d: Path, tmp: Path) -> dict[str, Any]:
    src = d / "tram" / "01_L3_Skoda_30T.csv"
    a = np.loadtxt(src)
    stamps = np.cumsum(a[:, 3]) * 1e-3
    true_rate = (stamps.size - 1) / (stamps[-1] - stamps[0])
    drv = analyze(driver_bag(tmp / "phone_driver", "/phone/imu", stamps, a[:, :3]), "--topic", "floor=/phone/imu:z")
    import_file(src, tmp / "phone_import", "--channel", "floor=2", "--dt-column", "3:ms")
    imp = analyze(tmp / "phone_import")
    stops = json.loads((d / "tram" / "01_L3_Skoda_30T.stops.json").read_text())[src.name]["stops"]
    windows = _stop_windows(stops, stamps[-1])
    wk = {kind: _windows_wk(tmp / "phone_import", [w for k, w in windows if k == kind])
          for kind in ("stopped", "moving")}
    return {
        "rate_hz": drv["sample_rate_hz"], "rate_source": drv["sample_rate_source"], "true_rate_hz": true_rate,
        "median_interval_rate_hz": 1.0 / float(np.median(np.diff(stamps))),
        "rate_error_percent": 100 * (drv["sample_rate_hz"] / true_rate - 1),
        "worst": worst(drv), "wk_rms_ride": next(iter(drv["channels"].values()))["weighted_rms_record_ms2"],
        "wk_rms_stopped": wk["stopped"], "wk_rms_moving": wk["moving"],
        "same": summary(drv) == summary(imp), "driver": summary(drv), "import": summary(imp),
    }


def _stop_windows(stops: list[dict[str, Any]], end_s: float) -> list[tuple[str, tuple[float, float]]]:
    """Stopped (arrival to departure at one stop) and moving (departure to the next arrival) windows."""
    out: list[tuple[str, tuple[float, float]]] = []
    times = [(s["x"], float(s["s"])) for s in stops]
    for (a, ta), (b, tb) in itertools.pairwise(times):
        out.append(("stopped" if a == b else "moving", (ta, tb)))
    return [(k, w) for k, w in out if w[1] > w[0] and w[1] <= end_s + 1]


def _windows_wk(bag: Path, windows: list[tuple[float, float]]) -> dict[str, Any]:
    """Wk RMS (energy mean over the windows long enough at 0.5 Hz resolution) and how many were."""
    wk2, used, short = 0.0, 0, 0
    for lo, hi in windows:
        doc = analyze(bag, "--window", f"{lo:g}:{hi:g}", "--param", "resolution_hz=0.5")
        if "error" in doc:
            short += 1
            continue
        v = next(iter(doc["channels"].values()))["weighted_rms_record_ms2"]
        if math.isfinite(v):
            wk2 += v**2 * (hi - lo)
            used += 1
    total = sum(hi - lo for lo, hi in windows)
    return {"wk_rms": math.sqrt(wk2 / total) if used else math.nan, "windows": used, "too_short": short}


def tram_esp32(d: Path, tmp: Path) -> dict[str, Any]:
    src = d / "tram" / "L3_Pionierska_RacianskeMyto_Skoda30T.csv"
    a = np.loadtxt(src, skiprows=1)
    acc = a * 0.061e-3 * G
    stamps = np.arange(a.shape[0]) / 500.0  # the board's clock is its sample count
    drv = analyze(driver_bag(tmp / "esp_driver", "/esp32/imu", stamps, acc), "--topic", "floor=/esp32/imu:z")
    import_file(src, tmp / "esp_import", "--channel", "floor=A_Z[LSB]:0.061mg", "--sample-rate", "500")
    imp = analyze(tmp / "esp_import")
    return {
        "rate_hz": drv["sample_rate_hz"], "rate_source": drv["sample_rate_source"],
        "rate_error_percent": 100 * (drv["sample_rate_hz"] / 500.0 - 1), "worst": worst(drv),
        "wk_rms_ride": next(iter(drv["channels"].values()))["weighted_rms_record_ms2"],
        "same": summary(drv) == summary(imp), "driver": summary(drv), "import": summary(imp),
    }


def cwru(d: Path, tmp: Path) -> list[dict[str, Any]]:
    machine = str(ROOT / "config" / "machines" / "cwru_rig.yaml")
    args = ("--machine", machine, "--param", "resolution_hz=1.0", "--param", "analysis_interval_s=1.0")
    out = []
    for name, fs in (("1797_Normal", 48000), ("1797_IR_7_DE12", 12000), ("1797_OR@6_7_DE12", 12000)):
        src = d / "cwru" / f"{name}.npz"
        de = np.load(src)["DE"].ravel() * G
        acc = np.zeros((de.size, 3))
        acc[:, 2] = de
        tag = name.replace("@", "at")
        drv = analyze(driver_bag(tmp / f"{tag}_driver", "/rig/de", np.arange(de.size) / fs, acc),
                      "--topic", "equipment=/rig/de:z", *args)
        import_file(src, tmp / f"{tag}_import", "--channel", "equipment=DE:g", "--sample-rate", str(fs))
        imp = analyze(tmp / f"{tag}_import", *args)
        e = drv["equipment"]["motor"]
        labels = [f"{p['frequency_hz']:.2f} Hz {p['source']} {p['harmonic']}x"
                  for c in drv["channels"].values() for p in c["peaks"] if p["source"] == "motor"]
        ei = imp["equipment"]["motor"]
        b = e["detectors"]["bearing"]
        out.append({
            "file": name, "rate_hz": fs, "analysis_rate_hz": drv["analysis_rate_hz"], "one_x_hz": e["frequency_hz"],
            "one_x_error_hz": e["frequency_hz"] - SHAFT_HZ, "import_one_x_hz": ei["frequency_hz"],
            "harmonics_labelled": labels, "worst": worst(drv),
            "bearing_defect": b.get("defect"), "bearing_frequency_hz": b.get("frequency_hz"),
            "bearing_band_hz": b.get("band_hz"), "bearing_kurtosis": b.get("kurtosis"),
            "import_bearing_defect": ei["detectors"]["bearing"].get("defect"),
        })
    return out


def washer(d: Path, tmp: Path) -> dict[str, Any]:
    src = d / "washer" / "PSM_Accelerometer_Recording.csv"
    a = np.genfromtxt(src, delimiter=",", names=True)
    acc = np.stack([a["ax"], a["ay"], a["az"]], axis=1) * G
    machine = str(ROOT / "config" / "machines" / "washer.yaml")
    drv = analyze(driver_bag(tmp / "washer_driver", "/phone/imu", a["time"].astype(float), acc),
                  "--topic", "equipment=/phone/imu:x", "--machine", machine)
    import_file(src, tmp / "washer_import", "--channel", "equipment=ax:g", "--time-column", "time")
    imp = analyze(tmp / "washer_import", "--machine", machine)
    stamps = a["time"].astype(float)
    tr = drv["tracks"]["drum"]
    t, f = np.asarray(tr["time_s"]), np.asarray(tr["frequency_hz"])
    plateaus = []
    for lo, hi, f0 in WASHER_PLATEAUS:
        edges = np.arange(lo, hi, 5.0)
        ok = [abs(float(np.median(f[(t >= e) & (t < e + 5)])) - f0) <= 0.3 for e in edges
              if np.any((t >= e) & (t < e + 5))]
        plateaus.append({"from_s": lo, "to_s": hi, "hz": f0, "windows": len(edges),
                         "within_0.3_hz_percent": 100 * sum(ok) / len(edges)})
    rise = t < WASHER_PLATEAUS[0][0]
    fall = t > WASHER_PLATEAUS[-1][1]
    ti = np.asarray(imp["tracks"]["drum"]["time_s"])
    return {
        "rate_hz": drv["sample_rate_hz"], "rate_source": drv["sample_rate_source"],
        "median_interval_rate_hz": 1.0 / float(np.median(np.diff(stamps))),
        "channel": next(iter(drv["channels"].values()))["clock"],
        "track_points": int(t.size), "track_from_s": float(t[0]) if t.size else math.nan,
        "lowest_before_plateaus_hz": float(f[rise].min()) if np.any(rise) else math.nan,
        "lowest_after_plateaus_hz": float(f[fall].min()) if np.any(fall) else math.nan,
        "plateaus": plateaus, "worst": worst(drv),
        "same_track": bool(ti.size == t.size and np.allclose(imp["tracks"]["drum"]["frequency_hz"], f, atol=1e-6)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    d = data_dir()
    if not d.is_dir():
        print(f"bench_real: skipped: no real recordings at {d} (set CARBODY_REAL_DATA)")
        if args.json:
            print(json.dumps({"skipped": str(d)}))
        return 0
    with tempfile.TemporaryDirectory(prefix="bench_real_") as tmp_s:
        tmp = Path(tmp_s)
        res = {"tram_phone": tram_phone(d, tmp), "tram_esp32": tram_esp32(d, tmp), "cwru": cwru(d, tmp),
               "washer": washer(d, tmp)}
    if args.json:
        print(json.dumps(res, default=float))
        return 0
    p, e, w = res["tram_phone"], res["tram_esp32"], res["washer"]
    print(f"tram phone: rate {p['rate_hz']:.4f} Hz ({p['rate_source']}; true {p['true_rate_hz']:.4f}, "
          f"error {p['rate_error_percent']:+.3f} %), worst state {p['worst']}, Wk RMS ride "
          f"{p['wk_rms_ride']:.4f} m/s2, stopped {p['wk_rms_stopped']['wk_rms']:.4f} "
          f"({p['wk_rms_stopped']['windows']} windows), moving {p['wk_rms_moving']['wk_rms']:.4f} "
          f"({p['wk_rms_moving']['windows']} windows); driver == import: {p['same']}")
    print(f"tram ESP32: rate {e['rate_hz']:.4f} Hz ({e['rate_source']}), worst state {e['worst']}, "
          f"Wk RMS ride {e['wk_rms_ride']:.4f} m/s2; driver == import: {e['same']}")
    for c in res["cwru"]:
        band = c["bearing_band_hz"] or [math.nan, math.nan]
        f_b = c["bearing_frequency_hz"] if c["bearing_frequency_hz"] is not None else math.nan
        k_b = c["bearing_kurtosis"] if c["bearing_kurtosis"] is not None else math.nan
        print(f"CWRU {c['file']} at {c['rate_hz']} Hz (analysed at {c['analysis_rate_hz']:g} Hz): 1x "
              f"{c['one_x_hz']:.3f} Hz ({c['one_x_error_hz']:+.3f} Hz from {SHAFT_HZ:.3f}), import "
              f"{c['import_one_x_hz']:.3f} Hz; labelled: {', '.join(c['harmonics_labelled'])}; bearing: "
              f"{c['bearing_defect']} at {f_b:.2f} Hz (envelope {band[0]:.0f}-{band[1]:.0f} Hz,"
              f" kurtosis {k_b:.1f}; import: {c['import_bearing_defect']})")
    print(f"washer: rate {w['rate_hz']:.4f} Hz ({w['rate_source']}; median interval says "
          f"{w['median_interval_rate_hz']:.1f} Hz), {w['channel']['repeated_stamps']} repeated stamps, "
          f"{w['channel']['dropouts']} samples missing; track {w['track_points']} points from "
          f"{w['track_from_s']:.0f} s, lowest {w['lowest_before_plateaus_hz']:.2f} Hz before and "
          f"{w['lowest_after_plateaus_hz']:.2f} Hz after the plateaus; " + "; ".join(
              f"{q['hz']} Hz plateau {q['within_0.3_hz_percent']:.0f} % of 5 s windows within 0.3 Hz"
              for q in w["plateaus"]) + f"; driver == import: {w['same_track']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
