"""The shipped diagnostic_aggregator analyzers file groups every status the analysis node publishes.

Matching is GenericAnalyzer's (ros/diagnostics, ros2-jazzy, diagnostic_aggregator/src/generic_analyzer.cpp,
``GenericAnalyzer::match``: ``regex`` by std::regex_match, ``expected``/``name`` by equality, ``startswith``
by prefix, ``contains`` by substring); the statuses are those of a real monitor report.
"""

from __future__ import annotations

import re

import pytest
import yaml
from testpaths import ROOT

from carbody_monitor.analysis.catalogue import load_catalogue
from carbody_monitor.analysis.monitor import Monitor
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.sim.car import CarSimulation
from carbody_monitor.wire.report_status import report_statuses, stream_problem_status

FILE = ROOT / "config" / "analyzers.yaml"
MATCHERS = ("regex", "expected", "name", "startswith", "contains", "find_and_remove_prefix")


def leaves(node: dict, path: str) -> list[tuple[str, dict]]:
    out = []
    for key, a in node.items():
        if not isinstance(a, dict):
            continue
        if a["type"] == "diagnostic_aggregator/AnalyzerGroup":
            out += leaves(a["analyzers"], f"{path}/{a['path']}")
        else:
            assert a["type"] == "diagnostic_aggregator/GenericAnalyzer", key
            out.append((f"{path}/{a['path']}", a))
    return out


def matches(a: dict, name: str) -> bool:
    return (
        any(re.fullmatch(r, name) for r in a.get("regex", []))
        or name in a.get("expected", []) + a.get("name", [])
        or any(name.startswith(s) for s in a.get("startswith", []) + a.get("find_and_remove_prefix", []))
        or any(s in name for s in a.get("contains", []))
    )


@pytest.fixture(scope="module")
def report(cfg):
    params = load_analysis_params(overrides={"resolution_hz": 1.0, "n_averages": 2, "baseline_s": 5.0})
    mon = Monitor(params, cfg, load_catalogue())
    sim = CarSimulation(cfg, 2048.0, seed=3, speed_kmh=300.0, track_points=1 << 18)
    rep = None
    for k in range(6):
        for ch, x in sim.step(2048).items():
            mon.feed_block(ch, x, k + 1.0, seq=k)
        mon.set_speed(300 / 3.6, k + 1.0)
        rep = mon.update(k + 1.0)
    return rep


def test_the_file_is_an_aggregator_parameter_file():
    data = yaml.safe_load(FILE.read_text())
    params = data["analyzers"]["ros__parameters"]  # aggregator_node's node is named "analyzers"
    assert isinstance(params["path"], str)
    for _, a in leaves(params, params["path"]):
        assert any(a.get(m) for m in MATCHERS)  # else GenericAnalyzer logs "not initialized with any way of checking"
        assert all(isinstance(v, list) for m, v in a.items() if m in MATCHERS)  # as_string_array


@pytest.mark.parametrize("namespace", ["", "/car05", "/train3/car12"])
def test_every_published_status_falls_in_exactly_one_group(report, namespace):
    params = yaml.safe_load(FILE.read_text())["analyzers"]["ros__parameters"]
    groups = leaves(params, params["path"])
    statuses = [*report_statuses(report, namespace), stream_problem_status(namespace, "x")]
    assert len(statuses) >= 5
    for s in statuses:
        hit = [path for path, a in groups if matches(a, s.name)]
        assert len(hit) == 1, (s.name, hit)
        assert s.name.startswith(f"{namespace.strip('/')}/analysis_node: " if namespace else "analysis_node: ")
        assert s.hardware_id.startswith(namespace.strip("/")), s.hardware_id
    # hardware_id names car and sensor: distinct per channel and item, the same on no two cars
    ids = [s.hardware_id for s in statuses]
    assert len(set(ids)) == len(ids), ids
    prefix = f"{namespace.strip('/')}/" if namespace else ""
    assert {f"{prefix}accel/{c}" for c in report.channels} <= set(ids), ids
