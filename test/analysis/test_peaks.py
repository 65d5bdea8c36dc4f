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


def _array_form(f, psd, params, n_averages):
    """The finder's formulas on whole arrays of peaks (np.median for the floor), as a reference."""
    from carbody_monitor.analysis.peak_finding import find_peaks_prominence

    df, lobe = f[1] - f[0], params.lobe_bins
    sel = np.flatnonzero((f >= params.f_min_hz) & (f <= params.f_max_hz))
    lo, hi = sel[0], sel[-1] + 1
    wlen = max(round(params.wlen_hz / df) | 1, 3)
    half = max(wlen // 2, 2 * lobe + 4)
    idx, prom = find_peaks_prominence(10 * np.log10(np.maximum(psd[lo:hi], 1e-300)), params.prominence_db, wlen)
    k = idx + lo
    at = lambda offsets: np.clip(k[:, None] + offsets, 0, f.size - 1)  # noqa: E731
    floor = np.median(psd[at(np.r_[np.arange(-half, -2 * lobe), np.arange(2 * lobe + 1, half + 1)])], axis=1)
    p_noise = floor * (2 * lobe + 1) * df
    p_tone = np.maximum(psd[at(np.arange(-lobe, lobe + 1))].sum(axis=1) * df - p_noise, 0.0)
    amp = np.sqrt(2 * p_tone)
    with np.errstate(invalid="ignore", divide="ignore"):
        keep = (amp >= params.min_amplitude) & (p_tone > 0)
        k, amp, p_tone, p_noise, floor, prom = (v[keep] for v in (k, amp, p_tone, p_noise, floor, prom))
        rel = 0.5 * np.sqrt((2 * p_tone * p_noise + p_noise**2) / max(n_averages, 1)) / p_tone
        snr = 10 * np.log10(p_tone / np.maximum(p_noise, 1e-300))
        la, lb, lc = (np.log(np.maximum(psd[np.clip(k + d, 0, f.size - 1)], 1e-300)) for d in (-1, 0, 1))
        den = la - 2 * lb + lc
        delta = np.clip(0.5 * (la - lc) / np.where(den < 0, den, -np.inf), -0.5, 0.5)
    order = np.argsort(-amp, kind="stable")[: params.max_peaks]
    return np.array([(k + delta) * df, amp, prom, floor, snr, rel]).T[order]


@pytest.mark.parametrize("params", [PeakParams(), PeakParams(f_min_hz=0.0, f_max_hz=1024.0, max_peaks=3),
                                    PeakParams(lobe_bins=5, prominence_db=3.0, wlen_hz=2.0)])
def test_each_peak_is_what_the_formulas_give_on_arrays(params):
    rng = np.random.default_rng(17)
    f = np.arange(4097) * 0.25
    for case in range(60):
        psd = rng.exponential(1e-6, f.size) * (1 + 1e4 * (rng.random(f.size) < 0.01))  # noise and tones
        if case % 3 == 1:
            psd[rng.integers(0, f.size, 5)] = np.inf
        if case % 3 == 2:
            psd[rng.integers(0, f.size, 300)] = 0.0
        want = _array_form(f, psd, params, 8)
        got = np.array([[p.frequency_hz, p.amplitude, p.prominence_db, p.noise_floor, p.snr_db, p.amplitude_rel_std]
                        for p in find_tones(f, psd, params, 8)]).reshape(-1, 6)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def test_an_epochs_psds_found_at_once_give_each_psds_own_tones():
    from carbody_monitor.analysis.peaks import ToneFinder

    rng = np.random.default_rng(23)
    f = np.arange(4097) * 0.25
    finder = ToneFinder(f, PeakParams())
    for case in range(40):
        psds = [rng.exponential(1e-6, f.size) * (1 + 1e4 * (rng.random(f.size) < 0.01)) for _ in range(3)]
        if case % 4 == 1:
            psds[1][20:801] = 0.0  # a band with nothing in it: no tones
        if case % 4 == 2:
            psds[2] = np.round(psds[2], 6)  # flat runs: the rows with them follow their runs
        if case % 4 == 3:
            psds.insert(1, psds[0][:-1])  # a PSD of another grid: no tones
        n_avg = [8, 3, 1, 8][: len(psds)]
        assert finder.find_many(psds, n_avg) == [finder.find(p, n) for p, n in zip(psds, n_avg, strict=True)]
    assert finder.find_many([], []) == []


def test_the_rows_peaks_equal_each_rows_own():
    from carbody_monitor.analysis.peak_finding import find_peaks_prominence, peaks_of_rows

    rng = np.random.default_rng(29)
    x = 10 * np.log10(rng.exponential(size=(4, 781)))
    x[2] = np.round(x[2], 0)  # flat runs and flat tops in one row
    x[3, 100:140] = np.nan
    for wlen in (3, 33):
        rows, idx, prom = peaks_of_rows(x, 3.0, wlen)
        for r in range(x.shape[0]):
            ref_idx, ref_prom = find_peaks_prominence(x[r], 3.0, wlen)
            assert np.array_equal(idx[rows == r], ref_idx) and np.array_equal(prom[rows == r], ref_prom)
        assert np.all(np.diff(rows) >= 0)
