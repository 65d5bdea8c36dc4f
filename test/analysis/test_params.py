"""Parameters with what a bag says added: the same answer, and the same refusals, as loading them with it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from carbody_monitor.analysis.params import load_analysis_params, with_overrides
from carbody_monitor.errors import ConfigError


@pytest.mark.parametrize(
    "values",
    [{}, {"sample_rate_hz": 4096.0, "format": "imu", "channels": ("floor", "equipment")}, {"channels": ["center"]},
     {"n_averages": 16, "f_max_hz": 150}],
)
def test_values_added_equal_a_load_with_them(values):
    base = load_analysis_params(overrides={"n_averages": 4})
    assert with_overrides(base, values) == load_analysis_params(overrides={"n_averages": 4, **values})


@pytest.mark.parametrize(
    ("values", "words"),
    [({"sample_rate_hz": 5e6}, "sample_rate_hz"), ({"channels": ()}, "channels has 0 items"),
     ({"format": "csv"}, "format"), ({"f_min_hz": 300.0}, "must be < f_max_hz"), ({"nope": 1}, "unknown key")],
)
def test_a_bad_value_is_refused_as_a_load_refuses_it(values, words):
    base = load_analysis_params()
    with pytest.raises(ConfigError) as loaded:
        load_analysis_params(overrides=values)
    with pytest.raises(ConfigError, match=words) as added:
        with_overrides(base, values)
    assert str(added.value) == str(loaded.value)


def test_values_added_again_give_the_answer_made_before_for_the_same_parameters_and_values_only():
    """The fleet adds the same values at every bag: the same parameters object, values of the same types, file and
    section give the object made before; any of them different gives its own answer or error, every time."""
    base = load_analysis_params()
    said = {"format": "block", "channels": ("floor", "center", "equipment"), "sample_rate_hz": 2048.0}
    first = with_overrides(base, said)
    assert with_overrides(base, dict(said)) is first and first.sample_rate_hz == 2048.0
    twin = dataclasses.replace(base)  # equal parameters, another object: an equal answer of its own
    assert twin is not base and with_overrides(twin, said) is not first and with_overrides(twin, said) == first
    other = with_overrides(base, {**said, "sample_rate_hz": 1024.0})
    assert other is not first and other.sample_rate_hz == 1024.0
    as_int = with_overrides(base, {**said, "sample_rate_hz": 2048})  # another type: kept apart, equal in value
    assert as_int is not first and as_int == first
    other_base = load_analysis_params(overrides={"n_averages": 4})
    assert with_overrides(other_base, said).n_averages == 4
    assert with_overrides(base, said, "elsewhere.yaml") is not first
    for _ in range(2):  # a refused value is refused every time, with its message
        with pytest.raises(ConfigError, match="sample_rate_hz"):
            with_overrides(base, {**said, "sample_rate_hz": 5e6})
    topics = with_overrides(base, {"topics": ["floor=/imu/data:z"]})  # a list is keyed by its items
    assert with_overrides(base, {"topics": ["floor=/imu/data:z"]}) is topics and topics.topics == ("floor=/imu/data:z",)
    for _ in range(2):  # a value with no exact key (numpy's int, refused): made, and refused, each time
        with pytest.raises(ConfigError, match=r"n_averages = .*must be an integer"):
            with_overrides(base, {"n_averages": np.int64(6)})
