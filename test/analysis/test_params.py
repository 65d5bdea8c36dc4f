"""Parameters with what a bag says added: the same answer, and the same refusals, as loading them with it."""

from __future__ import annotations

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
