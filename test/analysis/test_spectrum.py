"""Streaming Welch PSD equals scipy.signal.welch on the same samples."""

import numpy as np
import pytest
from scipy.signal import welch

from carbody_monitor.analysis.spectrum import StreamingWelch, WelchParams, enbw_bins
from carbody_monitor.analysis.windows import periodic_window


@pytest.mark.parametrize(
    ("nperseg", "noverlap", "window"), [(1024, 512, "hann"), (999, 333, "flattop"), (256, 0, "boxcar")]
)
def test_streaming_equals_welch_for_any_block_sizes(nperseg, noverlap, window):
    rng = np.random.default_rng(1)
    x = rng.standard_normal(60_000) + 0.5 * np.sin(np.arange(60_000) * 0.3)
    p = WelchParams(2048.0, nperseg, noverlap, 6, window)
    sw = StreamingWelch(p)
    i = 0
    checked = 0
    for n in rng.integers(1, 3 * nperseg, 200):
        sw.feed(x[i : i + n])
        i += int(n)
        if i >= x.size:
            break
        if sw.n_segments:
            end = sw.end_sample()
            start = end - ((sw.n_segments - 1) * p.hop + p.nperseg)
            _, ref = welch(x[start:end], fs=2048.0, window=window, nperseg=nperseg, noverlap=noverlap)
            np.testing.assert_allclose(sw.psd(), ref, rtol=1e-10, atol=1e-12 * ref.max())
            checked += 1
    assert checked > 20


def test_reset_forgets_and_counts():
    p = WelchParams(100.0, 64, 32, 4)
    sw = StreamingWelch(p)
    assert sw.feed(np.ones(64 + 32 * 5)) == 6
    assert sw.n_segments == 4 and sw.segments_total == 6
    sw.reset()
    assert sw.n_segments == 0 and np.all(sw.psd() == 0)


def test_hann_enbw_and_resolution():
    assert enbw_bins(periodic_window("hann", 4096)) == pytest.approx(1.5, rel=1e-6)
    p = WelchParams(2048.0, 8192, 4096, 8)
    assert p.resolution_hz == 0.25 and p.span_samples == 7 * 4096 + 8192


def test_bad_params_are_refused():
    with pytest.raises(ValueError, match="noverlap"):
        WelchParams(100.0, 64, 64, 2)
