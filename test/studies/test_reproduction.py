"""The reproduction report's computations: checked against independent paths and physical limits,
and the tables of docs/reproduction.md against what the code computes today."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from testpaths import ROOT

from carbody_monitor.model.assembly import assemble, carbody
from carbody_monitor.model.frf import rms_response
from carbody_monitor.studies import reproduction as rp
from carbody_monitor.studies.parameter_studies import study_item, validation_study


@pytest.fixture(scope="module")
def reach(cfg):
    return rp.unbalance_reachability(cfg)


@pytest.fixture(scope="module")
def rows(cfg):
    return rp.band_sensitivity(cfg)


def test_the_published_line_share_follows_from_the_published_totals(reach):
    # by hand: sqrt(R_U^2 - R_0^2) = 0.02606, 0.04964, 0.07446 m/s^2 for 5, 10, 15 g*m
    assert reach.published_line[1:] == pytest.approx((0.026058, 0.049639, 0.074458), abs=2e-6)
    slope = (5 * 0.026058 + 10 * 0.049639 + 15 * 0.074458) / (25 + 100 + 225)
    assert reach.published_per_gm == pytest.approx(slope, rel=1e-5)


def test_the_model_line_per_gm_agrees_with_the_rms_line_path(cfg, reach):
    item = study_item(cfg, unbalance_gm=1.0, harmonic2_ratio=0.0)
    r = rms_response(assemble(cfg.vehicle, [item]), [carbody(0.0)], cfg.track, 0.0)
    assert reach.model_per_gm == pytest.approx(float(r.lines[0]), rel=1e-9)
    assert reach.needed_gm == pytest.approx(reach.published_line[-1] / reach.model_per_gm)
    # the unbalance does not move the study's RMS: the line is four orders below the track response
    assert max(reach.model_total) - min(reach.model_total) < 1e-4 * reach.model_total[0]


def test_an_isolating_mount_can_never_beat_the_rigid_fixing_at_its_resonance(reach):
    rigid, mount = reach.best["rigid"], reach.best["6 Hz mount"]
    assert rigid[0] > mount[0] > reach.model_per_gm
    # both peaks sit at the car body's third bending (free-free ratio 5.404 x 10 Hz, lowered by the item)
    assert 50.0 < rigid[1] < 56.0 and 50.0 < mount[1] < 56.0


def _row(rows, parameter, value):
    return next(r for r in rows if r.parameter == parameter and r.value == value)


def test_band_reduction_tends_to_the_line_isolation_as_the_track_leaves_the_band(cfg, rows):
    ks = [r for r in rows if r.parameter.startswith("series stiffness")]
    by_value = {r.value: r for r in ks}
    # softer series stiffness: less track in the band, reduction rising monotonically to the line's isolation
    soft_to_stiff = [by_value[v].reduction_percent for v in ("1e+06", "2e+06", "5e+06", "1e+07", "2e+07", "rigid")]
    assert soft_to_stiff == sorted(soft_to_stiff, reverse=True)
    assert by_value["1e+06"].reduction_percent == pytest.approx(by_value["1e+06"].line_isolation_percent, abs=0.5)
    # rigid series stiffness is the Kelvin-Voigt model (at 300 km/h the band is above 2 m: no extension effect)
    kv = validation_study(rp.fidelity_off(cfg)).extra["bands"][0]["reduction_percent"]
    assert by_value["rigid"].reduction_percent == pytest.approx(kv, abs=0.05)
    # track level scales the track part only; unbalance the line part only, in proportion
    lv = {r.value: r for r in rows if r.parameter.startswith("track level")}
    assert lv["2"].track_initial == pytest.approx(2 * lv["1"].track_initial, rel=1e-12)
    assert lv["0.25"].reduction_percent > lv["1"].reduction_percent > lv["2"].reduction_percent
    un = {r.value: r for r in rows if r.parameter.startswith("unbalance")}
    assert un["20"].line_initial == pytest.approx(4 * un["5"].line_initial, rel=1e-9)
    # one row by hand: both mounts' band RMS, track and line added in power
    from carbody_monitor.studies.parameter_studies import KMH, validation_items

    total = []
    for item in validation_items(cfg):
        r = rms_response(assemble(cfg.vehicle, [item]), [carbody(item.x_m)], cfg.track, 300 * KMH, (35.0, 40.0))
        total.append(math.hypot(float(r.track[0]), float(r.lines[0])))
    assert un["10"].reduction_percent == pytest.approx(100 * (1 - total[1] / total[0]), abs=1e-9)


def test_the_fidelity_defaults_are_what_the_report_calls_before_and_after(cfg):
    off = rp.fidelity_off(cfg)
    assert off.vehicle.k1_series is None and off.vehicle.k2_series is None and off.track.extend_to_m is None
    assert cfg.vehicle.k2_series == 5e6 and cfg.track.extend_to_m == 0.5  # the packaged config's ASSUMPTIONs
    assert dataclasses.replace(off, vehicle=cfg.vehicle, track=cfg.track) == cfg


def test_the_report_tables_are_the_ones_the_code_computes(cfg, reach, rows):
    """docs/reproduction.md quotes `carbody-monitor reproduce`; a model change must update it."""
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    before = rp.unbalance_reachability(rp.fidelity_off(cfg))
    for table in (rp.unbalance_table(before, reach), rp.sensitivity_table(rows)):
        for line in table.splitlines()[2:]:
            assert line in text, f"docs/reproduction.md lacks the row {line!r} (rerun carbody-monitor reproduce)"


def test_reproduce_cli_writes_its_figures_and_json(tmp_path):
    import json
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "carbody_monitor.cli", "reproduce", "--no-advisor", "--json", "--out", str(tmp_path)],
        capture_output=True, text=True,
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert {Path(p).name for p in doc["figures"]} == {"reproduction_unbalance.png", "reproduction_sensitivity.png"}
    assert all(Path(p).stat().st_size > 10_000 for p in doc["figures"])
    assert doc["advisor"] == [] and len(doc["sensitivity"]) == len(rp.SERIES_STIFFNESS_N_PER_M) + 4 + 5 + 4 + 10
    assert np.isfinite([r["reduction_percent"] for r in doc["sensitivity"]]).all()
