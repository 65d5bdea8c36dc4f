"""Mount transmissibility: H1 from cross-spectra against the analytic SDOF, the fit, the mount's own state."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from carbody_monitor.analysis.mount import (
    MountWatch,
    Transmissibility,
    fit_mount,
    sdof_jacobian,
    sdof_transmissibility,
)
from carbody_monitor.analysis.spectrum import WelchParams, segment_periodograms
from carbody_monitor.analysis.windows import periodic_window
from carbody_monitor.contract import ERROR, OK, WARN


def _sdof_response(base: np.ndarray, fs: float, fe: float, xi: float) -> np.ndarray:
    """Item acceleration of a base-excited SDOF: the bilinear discretisation of T(s) = (2ξωs + ω²)/(s² + 2ξωs + ω²)."""
    from scipy.signal import bilinear

    w = 2 * np.pi * fe
    b, a = bilinear([2 * xi * w, w * w], [1, 2 * xi * w, w * w], fs)
    return lfilter(b, a, base)


def test_sdof_transmissibility_is_one_at_zero_and_peaks_near_the_mount():
    f = np.array([0.0, 10.0, 100.0])
    t = sdof_transmissibility(f, 10.0, 0.1)
    assert t[0] == pytest.approx(1.0)
    assert abs(t[1]) == pytest.approx(np.sqrt(1 + 0.2**2) / 0.2)  # at r = 1: sqrt(1 + 4xi^2) / (2 xi)
    assert abs(t[2]) < 0.05


def test_the_analytic_jacobian_matches_central_differences():
    f = np.linspace(2.0, 40.0, 50)
    p = np.array([np.log(12.3), 0.08, 1.04])
    jac = sdof_jacobian(f, np.exp(p[0]), p[1], p[2])
    for i in range(3):
        h = 1e-6 * max(abs(p[i]), 1.0)
        up, dn = p.copy(), p.copy()
        up[i] += h
        dn[i] -= h
        num = (sdof_transmissibility(f, np.exp(up[0]), up[1], up[2])
               - sdof_transmissibility(f, np.exp(dn[0]), dn[1], dn[2])) / (2 * h)
        assert np.allclose(jac[i], num, rtol=1e-6, atol=1e-6 * np.abs(num).max())


def _noisy_h1(fe, xi, gain, n=32, seed=3):
    """An H1 estimate of a known mount with coherence-consistent noise on each bin."""
    rng = np.random.default_rng(seed)
    f = np.arange(0, 60, 0.25)
    coh = np.full(f.size, 0.9)
    t = sdof_transmissibility(f, fe, xi, gain)
    sd = np.sqrt((1 - coh) / (2 * n * coh)) * np.abs(t)
    return f, t + sd * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)), coh, n


def test_the_fit_equals_scipys_bounded_fit_with_numerical_derivatives():
    from scipy.optimize import least_squares

    f, h1, coh, n = _noisy_h1(11.0, 0.09, 0.97)
    fit = fit_mount(f, h1, coh, n, 12.0, 0.1, [])
    assert fit is not None
    sel = (f >= 4.8) & (f <= 30.0) & (coh > 0.05) & (coh < 0.9999)
    ff, hh = f[sel], h1[sel]
    w = 1 / np.sqrt((1 - coh[sel]) / (2 * n * coh[sel]) * np.abs(hh) ** 2)

    def resid(p):
        d = (hh - sdof_transmissibility(ff, np.exp(p[0]), p[1], p[2])) * w
        return np.concatenate([d.real, d.imag])

    ref = least_squares(resid, x0=[np.log(12.0), 0.1, 1.0],
                        bounds=([np.log(3.6), 1e-3, 0.5], [np.log(36.0), 0.9, 2.0]))
    assert fit.frequency_hz == pytest.approx(np.exp(ref.x[0]), rel=1e-6)
    assert fit.damping == pytest.approx(ref.x[1], rel=1e-5)
    assert fit.gain == pytest.approx(ref.x[2], rel=1e-6)


def test_a_fit_pressed_against_a_bound_stays_inside_it():
    f, h1, coh, n = _noisy_h1(11.0, 0.05, 2.6)  # a sensor ratio beyond the allowed 0.5..2
    fit = fit_mount(f, h1, coh, n, 11.0, 0.05, [])
    assert fit is not None
    assert fit.gain == pytest.approx(2.0)
    assert fit.frequency_hz == pytest.approx(11.0, rel=0.02)


@pytest.mark.parametrize(("fe", "xi"), [(12.3, 0.1), (7.1, 0.05)])
def test_the_fit_recovers_a_known_mount_from_noisy_signals(fe, xi):
    fs = 2048.0
    rng = np.random.default_rng(5)
    base = rng.standard_normal(int(300 * fs))
    item = _sdof_response(base, fs, fe, xi) * 1.03 + 0.05 * rng.standard_normal(base.size)  # gain +3 %, noise
    wp = WelchParams(fs, 8192, 4096, 8)
    win = periodic_window("hann", 8192)
    f = wp.frequencies()
    tr = Transmissibility(f, 64, wp.hop)
    specs = {}
    for role, x in (("base", base), ("item", item)):  # the channels' own Welch segments, paired by start
        spectra: list = []
        segment_periodograms(x, wp, win, spectra=spectra)
        specs[role] = spectra[0]
    for i in range(specs["base"].shape[0]):  # as the streams arrive: interleaved
        tr.add("item", specs["item"][i : i + 1], i * wp.hop)
        tr.add("base", specs["base"][i : i + 1], i * wp.hop)
    assert tr.n == 64
    f, h1, coh = tr.estimate()
    fit = fit_mount(f, h1, coh, tr.n, fe * 1.15, 0.1, [37.5, 75.0])  # started 15 % off
    assert fit is not None
    assert fit.frequency_hz == pytest.approx(fe, rel=0.02)
    assert fit.damping == pytest.approx(xi, rel=0.25)
    assert fit.gain == pytest.approx(1.03, rel=0.03)
    assert abs(fit.frequency_hz / fe - 1) < 4 * fit.frequency_rel_std + 0.005


def test_a_band_kept_estimates_its_bins_as_the_whole_spectrum_does():
    rng = np.random.default_rng(8)
    f = np.arange(513) * 0.25
    full, band = Transmissibility(f, 16, 4096), Transmissibility(f, 16, 4096, (4.9, 30.75))
    assert band.f[0] == 5.0 and band.f[-1] == 30.75
    for i in range(24):  # more pairs than kept, arriving in both orders, one left waiting
        x, y = (rng.standard_normal((2, f.size)) + 1j * rng.standard_normal((2, f.size)) for _ in range(2))
        first, second = (("base", x), ("item", y)) if i % 2 else (("item", y), ("base", x))
        for tr in (full, band):
            tr.add(*first, i * 2 * 4096)
            if i < 23:
                tr.add(*second, i * 2 * 4096)
    sel = (f >= 4.9) & (f <= 30.75)
    for whole, kept in zip(full.estimate(), band.estimate(), strict=True):
        np.testing.assert_array_equal(whole[sel], kept)
    assert band.n == full.n == 16


def test_the_mount_state_follows_its_baseline():
    from carbody_monitor.analysis.mount import MountFit

    w = MountWatch(12.3, 0.06, baseline_s=100.0, change=0.05, broken=0.3)
    for t in range(0, 200, 10):
        w.update(float(t), MountFit(12.3 * (1 + 0.002 * np.sin(t)), 0.1, 1.0, 0.005, 0.01, 64))
    assert w.status == OK and w.baseline_hz == pytest.approx(12.3, rel=0.01)
    w.update(210.0, MountFit(12.3 * 1.095, 0.1, 1.0, 0.005, 0.01, 64))  # +20 % stiffness: +9.5 % frequency
    assert w.status == WARN and "hardening" in w.message
    w.update(220.0, MountFit(12.3 * 0.6, 0.1, 1.0, 0.005, 0.01, 64))
    assert w.status == ERROR and "broken" in w.message
