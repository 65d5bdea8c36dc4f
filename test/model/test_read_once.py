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


def test_parameters_built_once_are_each_files_and_overrides_own(tmp_path):
    """Built from a file unchanged since, the parameters are the object built then — for the same overrides
    only, of the same types (a value it cannot key is built afresh); a changed file, a bad value or another
    path is built again, with its own answer or error."""
    from carbody_monitor.analysis.catalogue import load_catalogue
    from carbody_monitor.analysis.params import load_analysis_params

    p = tmp_path / "analysis.yaml"
    p.write_text("/**/analysis_node:\n  ros__parameters:\n    n_averages: 8\n")
    a = load_analysis_params(p)
    assert load_analysis_params(p) is a and a.n_averages == 8
    b = load_analysis_params(p, overrides={"n_averages": 4})
    assert b is not a and b.n_averages == 4 and load_analysis_params(p, overrides={"n_averages": 4}) is b
    as_int = load_analysis_params(p, overrides={"analysis_interval_s": 4})
    as_float = load_analysis_params(p, overrides={"analysis_interval_s": 4.0})  # another type: keyed apart
    assert as_int is not as_float and as_int == as_float
    with pytest.raises(ConfigError, match="n_averages"):
        load_analysis_params(p, overrides={"n_averages": 0})
    with pytest.raises(ConfigError, match="n_averages"):  # a failed build is not kept
        load_analysis_params(p, overrides={"n_averages": 0})
    for _ in range(2):  # a value with no exact key (numpy's int, refused): built, and refused, each time
        with pytest.raises(ConfigError, match=r"n_averages = .*must be an integer"):
            load_analysis_params(p, overrides={"n_averages": np.int64(6)})
    p.write_text("/**/analysis_node:\n  ros__parameters:\n    n_averages: 16\n")
    os.utime(p, ns=(p.stat().st_atime_ns, p.stat().st_mtime_ns + 1_000_000))
    assert load_analysis_params(p).n_averages == 16
    cat = load_catalogue()
    assert load_catalogue() is cat
    copy = tmp_path / "catalogue.yaml"
    copy.write_text(config_path("catalogue.yaml").read_text())
    other = load_catalogue(copy)
    assert other is not cat and other.source == str(copy) and other.items == cat.items
