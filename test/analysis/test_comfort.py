"""ISO 2631-1 Wk weighting and ISO 10816-1 velocity severity."""

import numpy as np
import pytest
from scipy.signal import welch

from carbody_monitor.analysis.comfort import iso10816_zone, velocity_rms, weighted_rms, wk_weighting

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
