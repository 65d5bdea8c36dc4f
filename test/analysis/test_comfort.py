"""ISO 2631-1 Wk weighting and ISO 10816-1 velocity severity."""

import numpy as np
import pytest
from scipy.signal import welch

from carbody_monitor.analysis.comfort import (
    band_weights,
    iso10816_zone,
    velocity_gain2,
    velocity_rms,
    weighted_rms,
    wk_weighting,
)

# ISO 2631-1:1997 Table 3, W_k weighting factors (x 1000) at the one-third-octave centres
ISO_TABLE = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 6.3: 1054, 8.0: 1036, 16.0: 768, 31.5: 405, 63.0: 186, 80.0: 132}


@pytest.mark.parametrize(("f", "w"), ISO_TABLE.items())
def test_wk_matches_iso_table(f, w):
    assert wk_weighting(f) * 1000 == pytest.approx(w, abs=3)


def test_weighted_and_velocity_rms_of_a_sine():
    fs = 1024.0
    t = np.arange(int(64 * fs)) / fs
    a, f0 = 0.3, 20.0
    f, p = welch(a * np.sin(2 * np.pi * f0 * t), fs=fs, nperseg=4096)
    assert weighted_rms(f, p) == pytest.approx(a / np.sqrt(2) * wk_weighting(f0), rel=0.01)
    assert velocity_rms(f, p, (10.0, 500.0)) == pytest.approx(a / (2 * np.pi * f0) / np.sqrt(2), rel=0.01)


def test_iso10816_zones():
    assert [iso10816_zone(v, "I") for v in (0.5, 1.0, 3.0, 5.0)] == ["A", "B", "C", "D"]
    assert iso10816_zone(1.0, "IV") == "A"
    with pytest.raises(ValueError, match="machine_class"):
        iso10816_zone(1.0, "V")


def test_the_weights_kept_per_grid_are_each_grids_own():
    from carbody_monitor.analysis.lines import LineAnalysis
    from carbody_monitor.analysis.params import load_analysis_params

    p = load_analysis_params()
    grids = [np.arange(4097) * 0.25, np.arange(4097) * 0.5, np.arange(2049) * 0.25, np.arange(4097) * 0.25]
    for f in grids:  # the same size with another step, another size, the first again
        la = LineAnalysis(f, p, [], 0.5)
        np.testing.assert_array_equal(la._w_comfort, band_weights(f, wk_weighting(f) ** 2, (0.4, 100.0)))
        np.testing.assert_array_equal(la._w_velocity, band_weights(f, velocity_gain2(f), (10.0, 1000.0)))
        assert not la._w_comfort.flags.writeable
