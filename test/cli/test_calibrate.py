"""carbody-monitor calibrate on recorded runs: with phase (rotor reference), commissioning, and its use by analyze."""

from __future__ import annotations

import cmath
import json
import math
from pathlib import Path

import pytest
from clitools import cli
from testpaths import ROOT


def _car(tmp: Path, name: str, u: complex) -> Path:
    """The packaged vehicle.yaml with the validation ventilator's unbalance set to ``u`` (g*m, angle)."""
    text = (ROOT / "config" / "vehicle.yaml").read_text()
    entry = f"{{item: ventilator_980, unbalance_gm: {abs(u):.6f}, phase_deg: {math.degrees(cmath.phase(u)):.6f}}}"
    p = tmp / f"{name}.yaml"
    p.write_text(text.replace("  validation: [ventilator_980]", f"  validation: [{entry}]"))
    return p


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    u, trial = cmath.rect(6.0, math.radians(40)), cmath.rect(5.0, math.radians(90))
    out = {}
    for name, z, seed in (("original", u, 1), ("trial", u + trial, 2)):
        bag = tmp / name
        res = cli("dataset", "constant-300", "--duration", "30", "--seed", str(seed), "--config",
                  str(_car(tmp, name, z)), "--out", str(bag))
        assert res.returncode == 0, res.stderr
        out[name] = bag
    return tmp, out


def test_with_phase_finds_the_unbalance_its_angle_and_the_correction(runs):
    tmp, bags = runs
    cal = tmp / "phase.yaml"
    res = cli("calibrate", "ventilator_980", "--trial-run", str(bags["original"]), str(bags["trial"]),
              "--trial-gm", "5", "--trial-angle-deg", "90", "--radius-m", "0.25", "--out", str(cal), "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["method"] == "with_phase"
    assert doc["original_unbalance_gm"] == pytest.approx(6.0, rel=0.03)
    assert doc["original_angle_deg"] == pytest.approx(40.0, abs=2.0)
    assert doc["correction_angle_deg"] == pytest.approx(220.0, abs=2.0)
    assert doc["correction_mass_g"] == pytest.approx(24.0, rel=0.03)
    assert cal.is_file()


def test_commissioning_then_analyze_uses_the_calibration(runs):
    tmp, bags = runs
    cal = tmp / "comm.yaml"
    res = cli("calibrate", "ventilator_980", "--commissioning", str(bags["original"]), "--unbalance-gm", "6.0",
              "--unbalance-std-gm", "0.1", "--out", str(cal))
    assert res.returncode == 0, res.stderr
    res = cli("analyze", str(bags["trial"]), "--calibration", str(cal), "--json")
    assert res.returncode == 0, res.stderr
    eq = json.loads(res.stdout)["bags"][0]["equipment"]["ventilator_980"]
    assert eq["uncertainty"]["calibrated"] is True
    truth = abs(cmath.rect(6.0, math.radians(40)) + cmath.rect(5.0, math.radians(90)))
    assert eq["unbalance_gm"] == pytest.approx(truth, rel=0.05)


def test_calibrate_mistakes_are_one_line(runs, tmp_path):
    _, bags = runs
    res = cli("calibrate", "ventilator_980", "--commissioning", str(bags["original"]), "--out", str(tmp_path / "x"))
    assert res.returncode == 2 and "needs --unbalance-gm" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    res = cli("calibrate", "ventilator_980", "--out", str(tmp_path / "x"))
    assert res.returncode == 2 and "one of the arguments" in res.stderr
