"""What a process reads once (the fleet's many bags of one series) is still each caller's own answer."""

from __future__ import annotations

import os

import numpy as np
import pytest

from carbody_monitor.errors import ConfigError
from carbody_monitor.model.assembly import assemble, assemble_shared
from carbody_monitor.model.config import load_vehicle_config, vehicle_config_from_yaml
from carbody_monitor.paths import config_path
from carbody_monitor.schema import load_yaml


def test_an_embedded_configuration_read_twice_names_each_source_and_equals_a_fresh_read():
    text = config_path("vehicle.yaml").read_text()
    a = vehicle_config_from_yaml(text, "bag_a/metadata.yaml")
    b = vehicle_config_from_yaml(text, "bag_b/metadata.yaml")
    assert (a.source, b.source) == ("bag_a/metadata.yaml", "bag_b/metadata.yaml")
    assert a == b.__class__(**{**b.__dict__, "source": "bag_a/metadata.yaml"})
    bad = text.replace("mass_kg:", "mass_kg: -1 #", 1)
    for src in ("bag_c", "bag_d"):  # a failing text is never kept: each source gets its own error
        with pytest.raises(ConfigError, match=src):
            vehicle_config_from_yaml(bad, src)


def test_a_parameter_file_changed_on_disk_is_read_again(tmp_path):
    p = tmp_path / "params.yaml"
    p.write_text("/**/analysis_node:\n  ros__parameters:\n    n_averages: 8\n")
    first = load_yaml(p)
    first["/**/analysis_node"]["ros__parameters"]["n_averages"] = 99  # the caller's copy, not the kept one
    assert load_yaml(p)["/**/analysis_node"]["ros__parameters"]["n_averages"] == 8
    p.write_text("/**/analysis_node:\n  ros__parameters:\n    n_averages: 16\n")
    os.utime(p, ns=(p.stat().st_atime_ns, p.stat().st_mtime_ns + 1_000_000))
    assert load_yaml(p)["/**/analysis_node"]["ros__parameters"]["n_averages"] == 16


def test_a_shared_model_equals_a_fresh_assembly_and_cannot_be_changed():
    cfg = load_vehicle_config()
    shared = assemble_shared(cfg.vehicle, tuple(cfg.equipment))
    fresh = assemble(cfg.vehicle, cfg.equipment)
    assert assemble_shared(cfg.vehicle, tuple(cfg.equipment)) is shared
    for name in ("M", "C", "K"):
        np.testing.assert_array_equal(getattr(shared, name), getattr(fresh, name))
    with pytest.raises(ValueError):
        shared.K[0, 0] = 0.0
