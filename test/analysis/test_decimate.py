"""Decimation to the analysis rate: the band kept flat, what would alias removed, the full rate untouched."""

import numpy as np
import pytest
from scipy import signal

from carbody_monitor.analysis.decimate import Decimator, anti_alias_taps, decimation_factor, usable_band_hz
from carbody_monitor.analysis.epochs import analysis_grid
from carbody_monitor.analysis.params import load_analysis_params


def test_the_factor_brings_any_rate_to_at_most_the_analysis_rate():
    assert decimation_factor(2048.0, 4096.0) == 1
    assert decimation_factor(12000.0, 4096.0) == 3
    assert decimation_factor(48000.0, 4096.0) == 12
    assert usable_band_hz(48000.0, 12) == pytest.approx(1600.0)


def test_a_tone_above_the_new_nyquist_is_removed_and_one_in_band_kept():
    fs, q = 48000.0, 12
    t = np.arange(2**17) / fs
    x = np.sin(2 * np.pi * 30.0 * t) + np.sin(2 * np.pi * 3900.0 * t)  # 3900 Hz would alias to 100 Hz at 4 kHz
    dec = Decimator(q)
    dec.restart(0)
    ys = [dec.feed(c)[1] for c in np.array_split(x, 37)]  # any block sizes
    y = np.concatenate(ys)
    f, p = signal.welch(y[1000:], fs / q, nperseg=4000)
    line = p[np.argmin(abs(f - 30.0))]
    alias = p[np.argmin(abs(f - 100.0))]
    assert 10 * np.log10(line / alias) > 70
    amp = np.sqrt(2 * line * (f[1] - f[0]) * 1.5)  # Hann: noise-equivalent bandwidth 1.5 bins
    assert amp == pytest.approx(1.0, rel=0.02)


def test_streamed_output_equals_the_filter_applied_at_once():
    q = 3
    rng = np.random.default_rng(1)
    x = rng.standard_normal(5000)
    h = anti_alias_taps(q)
    ref = np.convolve(x, h)[(h.size - 1) // 2 :: q]
    dec = Decimator(q)
    dec.restart(0)
    first, y = dec.feed(x)
    assert first * q >= (h.size - 1) // 2  # the first output with a full history of inputs
    n = min(y.size, ref.size - first) - 1
    assert n > 1500 and np.allclose(y[:n], ref[first : first + n], atol=1e-12)


def test_the_grid_is_set_in_hz_so_every_rate_gets_the_same_resolution():
    p = load_analysis_params()
    for fs in (100.0, 203.43, 500.0, 2048.0, 12000.0, 48000.0):
        g = analysis_grid(p, fs)
        assert g.welch.resolution_hz == pytest.approx(p.resolution_hz, rel=0.01)
        assert g.rate_hz <= p.max_analysis_rate_hz
        assert g.f_max_hz <= 0.45 * fs + 1e-9
    g = analysis_grid(p, 2048.0)
    assert (g.welch.nperseg, g.welch.noverlap) == (8192, 4096)  # what the shipped bags were analysed with
