"""The line test: its false-detection rate on noise and on broadband humps, its power, its upper bound."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from carbody_monitor.analysis.line_test import DetectionParams, bin_fraction, detect_line, welch_dof

FS, N, K = 2048.0, 8192, 8
SPAN = (K - 1) * N // 2 + N


def _psd(x):
    return welch(x, FS, nperseg=N, noverlap=N // 2)


def test_degrees_of_freedom_and_scalloping_of_hann():
    assert welch_dof("hann", N, N // 2, 8) == pytest.approx(15.26, abs=0.05)  # 1.89 K (Welch 1967)
    assert welch_dof("boxcar", N, 0, 8) == pytest.approx(16.0)  # independent segments: 2 K
    assert bin_fraction("hann", N, 0.0) == pytest.approx(2 / 3)  # 1 / ENBW (1.5 bins)
    assert 10 * np.log10(bin_fraction("hann", N, 0.0) / bin_fraction("hann", N, 0.5)) == pytest.approx(1.42, abs=0.02)


def test_false_detections_on_white_noise_stay_at_the_chosen_probability():
    rng = np.random.default_rng(11)
    dof = welch_dof("hann", N, N // 2, K)
    hits = 0
    trials = 300
    for _ in range(trials):
        f, p = _psd(rng.standard_normal(SPAN))
        hits += detect_line(f, p, 37.5, 1.0, dof, "hann", N, DetectionParams(false_detection=0.01)).detected
    assert hits <= 9  # 1 % per window: 3 expected; 9 is beyond 3.5 sigma of a binomial(300, 0.01)


def test_a_broadband_hump_is_not_a_line():
    rng = np.random.default_rng(12)
    dof = welch_dof("hann", N, N // 2, K)
    b = np.fft.rfftfreq(SPAN, 1 / FS)
    shape = 1 + 30 * np.exp(-0.5 * ((b - 38.5) / 0.8) ** 2)  # a 2 Hz wide hump, 15 dB high
    hits = 0
    for _ in range(100):
        x = np.fft.irfft(np.fft.rfft(rng.standard_normal(SPAN)) * np.sqrt(shape), SPAN)
        f, p = _psd(x)
        hits += detect_line(f, p, 37.5, 1.5, dof, "hann", N).detected
    assert hits <= 2


@pytest.mark.parametrize("snr_db", [6.0, 12.0])
def test_a_line_above_the_noise_is_detected_with_its_amplitude(snr_db):
    rng = np.random.default_rng(13)
    dof = welch_dof("hann", N, N // 2, K)
    sigma = 0.01
    df = FS / N
    # tone power over the noise power in one bin, in dB
    a = np.sqrt(2 * sigma**2 / (FS / 2) * df * 1.5 * 10 ** (snr_db / 10))
    t = np.arange(SPAN) / FS
    found, amps, bounds = 0, [], []
    for _ in range(50):
        x = sigma * rng.standard_normal(SPAN) + a * np.cos(2 * np.pi * 37.43 * t + rng.uniform(0, 6.28))
        f, p = _psd(x)
        r = detect_line(f, p, 37.5, 1.0, dof, "hann", N)
        found += r.detected
        if r.detected:
            amps.append(r.amplitude)
        bounds.append(r.upper_bound)
    assert found >= (20 if snr_db == 6.0 else 50)  # 6 dB per bin is near the threshold (F ~ 4.3 at p = 1e-3)
    assert np.median(amps) == pytest.approx(a, rel=0.1)
    assert np.mean(np.array(bounds) >= 0.95 * a) >= 0.9  # the bound holds the true amplitude


def test_not_detected_gives_a_bound_and_no_amplitude():
    rng = np.random.default_rng(14)
    f, p = _psd(0.01 * rng.standard_normal(SPAN))
    r = detect_line(f, p, 37.5, 1.0, welch_dof("hann", N, N // 2, K), "hann", N)
    assert not r.detected and r.amplitude == 0.0 and 0 < r.upper_bound < 0.01
