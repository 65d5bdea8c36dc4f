"""Tone detection: a pure sine of known amplitude comes back within 2 %, frequency within 0.1 bin."""

import numpy as np
import pytest
from scipy.signal import welch

from carbody_monitor.analysis.peaks import PeakParams, find_tones

FS = 2048.0
T = np.arange(int(40 * FS)) / FS


@pytest.mark.parametrize("f0", [24.5, 37.55, 37.625, 52.46, 99.96])
@pytest.mark.parametrize("amp", [0.01, 0.4])
def test_sine_amplitude_and_frequency_recovered(f0, amp):
    rng = np.random.default_rng(7)
    x = amp * np.sin(2 * np.pi * f0 * T + 1.0) + 1e-3 * rng.standard_normal(T.size)
    f, p = welch(x, fs=FS, nperseg=8192)
    peaks = find_tones(f, p, PeakParams(), n_averages=19)
    assert peaks, "no peak found"
    top = peaks[0]
    assert top.amplitude == pytest.approx(amp, rel=0.02)  # peak (0-pk) amplitude
    assert top.amplitude_rms == pytest.approx(amp / np.sqrt(2), rel=0.02)
    assert abs(top.frequency_hz - f0) < 0.1 * (FS / 8192)


def test_amplitude_in_noise_and_uncertainty_shrinks_with_averages():
    rng = np.random.default_rng(3)
    x = 0.02 * np.sin(2 * np.pi * 40.1 * T) + 0.05 * rng.standard_normal(T.size)
    f, p = welch(x, fs=FS, nperseg=8192)
    a = find_tones(f, p, PeakParams(), n_averages=19)[0]
    assert a.amplitude == pytest.approx(0.02, rel=0.05)
    b = find_tones(f, p, PeakParams(), n_averages=1)[0]
    assert b.amplitude_rel_std == pytest.approx(a.amplitude_rel_std * np.sqrt(19), rel=1e-9)


def test_noise_alone_gives_no_peak_and_band_is_respected():
    rng = np.random.default_rng(5)
    f, p = welch(rng.standard_normal(T.size), fs=FS, nperseg=8192)
    assert find_tones(f, p, PeakParams(prominence_db=10.0), 19) == []
    x = np.sin(2 * np.pi * 300.0 * T)
    f, p = welch(x, fs=FS, nperseg=8192)
    assert find_tones(f, p, PeakParams(f_max_hz=200.0), 19) == []
