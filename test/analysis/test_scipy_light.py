"""The analysis's own windows, quantiles and peak finding equal scipy's (which the analysis no longer imports), and
the scipy packages it uses rarely are not imported at its start."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import signal, stats

from carbody_monitor.analysis.fft import NUMPY_2
from carbody_monitor.analysis.peak_finding import find_peaks_prominence, local_maxima
from carbody_monitor.analysis.quantiles import chi2_ppf, f_isf, gamma_isf_over_median, norm_ppf
from carbody_monitor.analysis.windows import COSINE_COEFFICIENTS, periodic_window


@pytest.mark.parametrize("name", [*COSINE_COEFFICIENTS, "boxcar"])
@pytest.mark.parametrize("n", [1, 2, 7, 256, 8192])
def test_the_windows_equal_scipy_get_window_bit_for_bit(name, n):
    assert np.array_equal(periodic_window(name, n), signal.get_window(name, n, fftbins=True))


def test_a_window_the_analysis_does_not_declare_still_comes_from_scipy():
    assert np.array_equal(periodic_window("bartlett", 64), signal.get_window("bartlett", 64, fftbins=True))
    w = periodic_window("hann", 16)
    w *= 2.0  # a copy: the cached one is not changed
    assert np.array_equal(periodic_window("hann", 16), signal.get_window("hann", 16))


def test_the_quantiles_equal_scipy_stats():
    for dof in (2.0, 7.3, 16.0, 95.0, 1e4):
        for q in (1e-9, 0.05, 0.5, 0.95):
            assert chi2_ppf(q, dof) == pytest.approx(stats.chi2.ppf(q, dof), rel=1e-10)
    for d1, d2 in [(2.0, 2.0), (2.0, 30.0), (4.5, 61.2), (30.0, 300.0)]:
        for p in (1e-4, 0.05, 0.5):  # scipy goes through 1 - p: ~1e-16/p of relative error
            assert f_isf(p, d1, d2) == pytest.approx(stats.f.isf(p, d1, d2), rel=1e-10)
    # far in the tail, against the closed form: F(2, d) exceeds x with probability (1 + 2x/d)^(-d/2)
    for d in (2.0, 30.0):
        for p in (1e-6, 1e-9, 1e-12):
            assert f_isf(p, 2.0, d) == pytest.approx(d / 2 * (p ** (-2 / d) - 1), rel=1e-12)
    for k in (1, 4, 8, 64):
        for p in (1e-8, 1e-4, 0.01):
            dist = stats.gamma(k, scale=1.0 / k)
            assert gamma_isf_over_median(k, p) == pytest.approx(dist.isf(p) / dist.median(), rel=1e-10)
    for q in (1e-6, 0.5, 0.9, 0.999):
        assert norm_ppf(q) == pytest.approx(stats.norm.ppf(q), rel=1e-14, abs=1e-300)


def _cases() -> list[np.ndarray]:
    rng = np.random.default_rng(27)
    out = [10 * np.log10(rng.exponential(size=n)) for n in (3, 4, 50, 781, 4097)]
    quant = np.round(rng.normal(size=600), 1)  # many flat runs, some flat tops of two and more samples
    out += [quant, np.r_[0.0, 1.0, 1.0, 0.0, 2.0, 2.0, 2.0, 2.0, 1.0, 3.0, 3.0], np.zeros(10), np.arange(9.0)]
    f = np.arange(781) * 0.25
    tones = 1e-6 * rng.exponential(size=781) + 1e-3 * np.exp(-0.5 * ((f - 47.3) / 0.3) ** 2)
    out.append(10 * np.log10(tones))
    return out


@pytest.mark.filterwarnings("ignore:some peaks have a prominence of 0")  # scipy's, on flat runs
@pytest.mark.parametrize("wlen", [3, 5, 33, 101])
def test_the_peaks_and_prominences_equal_scipy_find_peaks(wlen):
    for x in _cases():
        for minimum in (0.0, 3.0, 10.0):
            idx, prom = find_peaks_prominence(x, minimum, wlen)
            ref, props = signal.find_peaks(x, prominence=minimum, wlen=wlen)
            assert np.array_equal(idx, ref)
            assert np.array_equal(prom, props["prominences"])


def test_local_maxima_equal_scipy_on_flat_tops():
    x = np.array([0, 2, 2, 1, 3, 3, 3, 0, 5, 5, 5, 5, 4, 1, 1], dtype=float)
    assert np.array_equal(local_maxima(x), signal.find_peaks(x)[0])
    assert local_maxima(x).tolist() == [1, 5, 9]


def test_the_analysis_and_the_cli_start_without_scipy_signal_stats_optimize_integrate_or_ndimage():
    # optimize, integrate and ndimage are imported where they are used (a bounded mount fit, an integral, a
    # stamped stream's clock, an order test): ~0.2 s of CPU at every start otherwise
    assert _scipy_at_start(("scipy.signal", "scipy.stats", "scipy.optimize", "scipy.integrate", "scipy.ndimage")) == []


@pytest.mark.skipif(not NUMPY_2, reason="numpy 1's FFT is slower than scipy's: the analysis imports scipy.fft there")
def test_on_numpy_2_the_analysis_and_the_cli_start_without_any_of_scipy():
    # the FFTs are numpy's, the quantiles and the undamped modes our own: scipy's array-API layer, which any of
    # its subpackages imports, cost ~0.3 s of CPU at every start
    assert _scipy_at_start(("scipy",)) == []


def _scipy_at_start(prefixes: tuple[str, ...]) -> list[str]:
    """The modules of ``prefixes`` a fresh interpreter holds once it imported the CLI, the monitor and the fleet."""
    code = ("import json, sys, carbody_monitor.cli.analyze, carbody_monitor.analysis.monitor,"
            "carbody_monitor.fleet.run, carbody_monitor.offline.analyze;"
            f"print(json.dumps(sorted(m for m in sys.modules if m.startswith({prefixes!r}))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return list(json.loads(out))
