"""Mount transmissibility: H1 from cross-spectra against the analytic SDOF, the fit, the mount's own state."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from carbody_monitor.analysis.mount import MountWatch, Transmissibility, fit_mount, sdof_transmissibility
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
