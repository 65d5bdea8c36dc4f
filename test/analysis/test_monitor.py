"""The monitor end to end on model data, and every kind of bad input it must survive."""

import dataclasses

import numpy as np
import pytest

from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.sim.car import CarSimulation

FS = 2048.0
BLOCK = 2048


@pytest.fixture(scope="module")
def params():
    return load_analysis_params(overrides={"resolution_hz": 0.5, "n_averages": 4, "baseline_s": 20.0})


@pytest.fixture(scope="module")
def data(cfg):
    """60 s of the validation car at 300 km/h, 1 s blocks."""
    sim = CarSimulation(cfg, FS, seed=4, speed_kmh=300.0, track_points=1 << 20)
    return [sim.step(BLOCK) for _ in range(60)]


def make(params, cfg, **over):
    return Monitor(dataclasses.replace(params, **over), cfg, load_catalogue())


def feed(mon, blocks, start=0, skip=(), mutate=None):
    rep = None
    for k, chans in enumerate(blocks, start=start):
        now = (k + 1) * BLOCK / FS
        for name, x in chans.items():
            if (name, k) in skip:
                continue
            if mutate:
                x = mutate(name, k, x)
            mon.feed_block(name, x, now, seq=k)
        mon.set_speed(300 / 3.6, now)
        rep = mon.update(now)
    return rep


def test_growth_warns_after_the_change_and_not_before(params, cfg):
    sim = CarSimulation(cfg, FS, seed=9, speed_kmh=300.0, track_points=1 << 20)
    mon = make(params, cfg)
    states = []
    sim.set_unbalance_gm(cfg.monitored, 4.0)
    for k in range(150):
        if k == 60:
            sim.set_unbalance_gm(cfg.monitored, 8.0)
        chans = sim.step(BLOCK)
        now = (k + 1) * BLOCK / FS
        for name, x in chans.items():
            mon.feed_block(name, x, now, seq=k)
        mon.set_speed(300 / 3.6, now)
        states.append(mon.update(now).items[cfg.monitored].status)
    assert set(states[:61]) == {"OK"}
    first = next(k for k, s in enumerate(states) if s != "OK")
    assert states[first] in ("WARN", "ERROR") and first - 60 <= 30
    assert states[-1] == "ERROR"  # 8 g*m > 4 g*m * 1.2


def test_estimate_and_peaks_on_clean_data(params, cfg, data):
    rep = feed(make(params, cfg), data)
    item = rep.items[cfg.monitored]
    assert item.estimate.unbalance_gm == pytest.approx(cfg.monitored_item.unbalance_gm, rel=0.05)
    eq = rep.channels["equipment"]
    assert eq.peaks[0].source == cfg.monitored and eq.peaks[0].harmonic == 1
    assert abs(eq.peaks[0].peak.frequency_hz - 37.5) < 0.05
    assert 0.01 < rep.channels["floor"].weighted_rms < 0.2
    assert all(c.status == "OK" for c in rep.channels.values())


def test_nan_block_is_an_error_on_that_channel_only(params, cfg, data):
    def nan(name, k, x):
        if name == "floor" and k == 40:
            x = x.copy()
            x[5] = np.nan
        return x

    rep = feed(make(params, cfg), data[:42], mutate=nan)
    assert rep.channels["floor"].status == "ERROR" and rep.channels["floor"].counts["nonfinite"] == 1
    assert rep.channels["equipment"].status == "OK"
    est = rep.items[cfg.monitored].estimate
    assert est is not None and abs(est.unbalance_gm - cfg.monitored_item.unbalance_gm) <= 2 * est.std_gm


def test_sequence_gap_and_reordering_are_counted(params, cfg, data):
    mon = make(params, cfg)
    feed(mon, data[:30], skip={("center", 20), ("center", 21)})
    rep = mon.update(30.0)
    assert rep.channels["center"].status == "WARN" and rep.channels["center"].counts["gap"] == 2
    mon.feed_block("center", data[0]["center"], 30.5, seq=5)  # old sequence number
    assert mon.update(30.5).channels["center"].counts["out_of_order"] == 1
    assert rep.channels["floor"].status == "OK"


def test_wrong_sizes(params, cfg, data):
    mon = make(params, cfg, expected_block_size=BLOCK)
    feed(mon, data[:5])
    mon.feed_block("floor", data[5]["floor"][:100], 6.0, seq=5)  # short block: used, flagged
    mon.feed_block("center", data[5]["center"], 6.0, seq=5, declared_size=17)  # layout lies: dropped
    rep = mon.update(6.0)
    assert rep.channels["floor"].counts["size_mismatch"] == 1 and rep.channels["floor"].status == "WARN"
    assert rep.channels["center"].counts["malformed"] == 1


def test_flat_and_clipped_sensors(params, cfg, data):
    def broken(name, k, x):
        if name == "center" and k >= 10:
            return np.full_like(x, 0.0123)
        if name == "floor" and k >= 10:
            return np.clip(x, -0.05, 0.05)
        return x

    rep = feed(make(params, cfg), data[:15], mutate=broken)
    assert rep.channels["center"].status == "ERROR" and "flat" in rep.channels["center"].message
    assert rep.channels["floor"].status == "WARN" and rep.channels["floor"].counts["clipped"] >= 1
    assert rep.channels["equipment"].status == "OK"


def test_stalled_sensor_and_missing_speed(params, cfg, data):
    mon = make(params, cfg)
    feed(mon, data[:10])
    for k in range(10, 20):  # equipment stops; no speed either
        now = (k + 1) * BLOCK / FS
        for name in ("floor", "center"):
            mon.feed_block(name, data[k][name], now, seq=k)
    rep = mon.update(20.0)
    assert rep.channels["equipment"].status == "STALE"
    assert rep.speed_status == "STALE"
    assert rep.items[cfg.monitored].status == "STALE"
    assert rep.channels["floor"].status == "OK"


def test_imu_rate_mismatch_names_both_rates(params, cfg, data):
    z = np.concatenate([d["equipment"] for d in data]) + 9.81
    t = np.arange(z.size) / 2000.0  # stamps at 2000 Hz, configured 2048 Hz
    mon = make(params, cfg, channels=("equipment",))
    n = round(params.rate_fit_s * 2000) + 100
    mon.feed_imu("equipment", t[:n], z[:n], t[n - 1])
    ch = mon.update(t[n - 1]).channels["equipment"]
    assert ch.counts["rate_mismatch"] == 1 and ch.status == "WARN"
    assert "stamps say 2000 Hz, the stream runs at 2048 Hz" in ch.message
    assert abs(ch.clock["stamps_rate_hz"] - 2000.0) < 0.01
    short = make(params, cfg, channels=("equipment",))  # shorter than rate_fit_s: fitted at the end
    short.feed_imu("equipment", t[:4000], z[:4000], 2.0)
    assert short.update(2.0, final=True).channels["equipment"].counts["rate_mismatch"] == 1


def test_imu_out_of_order_dropout_and_gap(params, cfg, data):
    z = data[0]["equipment"] + 9.81
    mon2 = make(params, cfg, channels=("equipment",))
    t = np.arange(z.size) / FS
    t_bad = t.copy()
    t_bad[100] = t_bad[50]  # one stamp goes back
    mon2.feed_imu("equipment", t_bad[:1000], z[:1000], 1.0)
    mon2.feed_imu("equipment", t[1200:], z[1200:], 1.5)  # 200 samples missing
    rep = mon2.update(1.5)
    assert rep.channels["equipment"].counts["out_of_order"] == 1
    # the dropped sample leaves a 1-sample hole (a dropout, filled and counted), then 200 are missing (a gap)
    assert rep.channels["equipment"].counts["dropout"] == 1
    assert rep.channels["equipment"].counts["gap"] == 200
    assert rep.channels["equipment"].status == "WARN"


def test_a_stamp_jump_is_one_time_jump_not_billions_of_missing_samples(params, cfg, data):
    mon = make(params, cfg, channels=("equipment",))
    z = data[0]["equipment"] + 9.81
    t = np.arange(z.size) / FS
    mon.feed_imu("equipment", t[:1000], z[:1000], 1.0)
    mon.feed_imu("equipment", t[1000:] + 2.0**31, z[1000:], 1.5)  # the driver's clock jumps by 68 years
    ch = mon.update(1.5).channels["equipment"]
    assert ch.counts["time_jump"] == 1 and ch.counts["gap"] == 0
    assert "time_jump (1)" in ch.message and ch.status == "WARN"
    mon = make(params, cfg, channels=("floor",))
    mon.feed_block("floor", data[0]["floor"], 1.0, seq=5)
    mon.feed_block("floor", data[1]["floor"], 2.0, seq=5 + 10**9)  # a publisher restarted its counter
    assert mon.update(2.0).channels["floor"].counts["time_jump"] == 1


def test_block_rate_mismatch_is_detected(params, cfg, data):
    mon = make(params, cfg)
    # 2048-sample blocks arriving every 0.9 s: samples come 11 % faster than 2048 Hz
    for k in range(40):
        now = 0.9 * (k + 1)
        mon.feed_block("floor", data[k % len(data)]["floor"], now, seq=k)
    rep = mon.update(36.0)
    assert rep.channels["floor"].counts["rate_mismatch"] >= 1 and rep.channels["floor"].status == "WARN"
    ok = make(params, cfg)
    for k in range(40):
        ok.feed_block("floor", data[k % len(data)]["floor"], 1.0 * (k + 1), seq=k)
    assert ok.update(40.0).channels["floor"].counts["rate_mismatch"] == 0


def test_reused_item_reports_are_those_made_afresh(params, cfg):
    """An item's report is remade only when what it shows may have changed (an epoch, a retune, its channel
    going stale): every report equals one made with nothing kept, through growth, a stalled sensor and a retune."""
    sim = CarSimulation(cfg, FS, seed=9, speed_kmh=300.0, track_points=1 << 20)
    sim.set_unbalance_gm(cfg.monitored, 4.0)
    mon = make(params, cfg)
    reused, states, messages = 0, set(), set()
    last = None
    for k in range(120):
        if k == 50:
            sim.set_unbalance_gm(cfg.monitored, 9.0)
        if k == 90:  # the limit the estimate is judged against moves: the message must follow
            mon.retune(dataclasses.replace(mon.p, limit_gm=2.0))
        chans = sim.step(BLOCK)
        now = (k + 1) * BLOCK / FS
        for name, x in chans.items():
            if not (name == "equipment" and 70 <= k < 80):  # stalls, then delivers again
                mon.feed_block(name, x, now, seq=k)
        mon.set_speed(300 / 3.6, now)
        for t in (now, now + 0.5):  # a report between two blocks too
            mon.advance(t)
            rep = mon.report(t)
            kept = dict(mon._item_reports)
            mon._item_reports.clear()
            fresh = mon.report(t)
            mon._item_reports.update(kept)
            for name, it in rep.items.items():
                assert repr(it) == repr(fresh.items[name]), (k, t, name)
                reused += last is not None and it is last.items[name]
                states.add(it.status)
                messages.add(it.message)
            last = rep
    assert {"OK", "STALE", "ERROR"} <= states  # the changes went by
    assert any("> 2.4 g*m" in m for m in messages)  # the retuned limit (x 1.2 margin) reached the message
    assert reused > 200  # most reports between epochs are reused
