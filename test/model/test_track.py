"""Track spectra and realisations: RMS of the documented spectra, continuity, realisation statistics."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import trapezoid

from carbody_monitor.model.spectra import tbt3352_psd
from carbody_monitor.model.track import band_rms, realise, spatial_psd, temporal_psd
from carbody_monitor.model.vehicle import TrackParams


def test_tbt3352_rms_over_2_to_200_m():
    assert band_rms(TrackParams()) * 1e3 == pytest.approx(1.22, abs=0.01)


def test_german_low_interference_rms_over_1_to_120_m():
    assert band_rms(TrackParams("german_low", 1.0, 120.0)) * 1e3 == pytest.approx(2.57, abs=0.01)


def test_german_high_is_scaled_low():
    f = np.geomspace(0.01, 0.5, 9)
    ratio = spatial_psd(TrackParams("german_high"), f) / spatial_psd(TrackParams("german_low"), f)
    np.testing.assert_allclose(ratio, 1.080e-6 / 4.032e-7)


@pytest.mark.parametrize("fb", [0.0187, 0.0474, 0.1533])
def test_tbt3352_pieces_meet_at_breaks(fb):
    lo, hi = tbt3352_psd([fb * (1 - 1e-9), fb * (1 + 1e-9)])
    assert lo == pytest.approx(hi, rel=0.02)


def test_temporal_psd_preserves_variance():
    tr = TrackParams()
    v = 83.3
    f = np.linspace(v / 200, v / 2, 400_001)
    var_t = trapezoid(temporal_psd(tr, f, v), f)
    assert np.sqrt(var_t) == pytest.approx(band_rms(tr), rel=1e-3)
    assert np.all(temporal_psd(tr, f, 0.0) == 0)


def test_realisation_variance_and_seed():
    tr = TrackParams()
    p = realise(tr, seed=3, n_points=1 << 20)
    assert np.std(p.z) == pytest.approx(band_rms(tr), rel=0.02)
    q = realise(tr, seed=3, n_points=1 << 20)
    np.testing.assert_array_equal(p.z, q.z)
    assert not np.array_equal(p.z, realise(tr, seed=4, n_points=1 << 20).z)


def test_hermite_evaluation_matches_exact_sum_of_cosines():
    # one cosine at the shortest wavelength: compare interpolated z and slope to the exact ones
    tr = dataclasses.replace(TrackParams(), wavelength_min_m=2.0)
    p = realise(tr, seed=0, n_points=1 << 12)
    lam = 2.0
    k = 2 * np.pi / lam
    grid = np.arange(p.z.size) * p.ds
    single = dataclasses.replace(p, z=np.cos(k * grid), dz=-k * np.sin(k * grid))
    s = np.random.default_rng(1).uniform(0, 100, 1000)
    z, dz = single.evaluate(s)
    # cubic Hermite bound h^4/384·max|f⁗| = (λ/16)^4·k^4/384 = 6.2e-5
    np.testing.assert_allclose(z, np.cos(k * s), atol=6.5e-5)
    np.testing.assert_allclose(dz, -k * np.sin(k * s), atol=2e-3 * k)


def test_profile_is_periodic_without_seam():
    p = realise(TrackParams(), seed=2, n_points=1 << 14)
    s = np.array([p.period_m - 0.01, p.period_m, p.period_m + 0.01])
    z, _ = p.evaluate(s)
    z0, _ = p.evaluate(s - p.period_m)
    np.testing.assert_allclose(z, z0, atol=1e-15)


def test_the_spectrum_continued_below_2_m_follows_its_own_slope_and_is_zero_by_default():
    plain = TrackParams()
    ext = dataclasses.replace(plain, extend_to_m=0.5)
    f_end = 1 / plain.wavelength_min_m
    f = np.array([0.9 * f_end, f_end, 1.5 * f_end, 1.99])
    s_plain, s_ext = spatial_psd(plain, f), spatial_psd(ext, f)
    assert s_plain[2] == 0 and s_plain[3] == 0  # today: nothing below 2 m
    np.testing.assert_allclose(s_ext[:2], s_plain[:2])  # unchanged in the published band
    # the continuation: TB/T 3352's last piece, n = 3.4516, continued
    assert s_ext[2] == pytest.approx(s_plain[1] * 1.5**-3.4516, rel=1e-3)
    assert spatial_psd(ext, np.array([2.1]))[0] == 0  # and nothing below the extension's end
    assert band_rms(ext) > band_rms(plain)


def test_the_contact_patch_filters_only_the_shortest_wavelengths():
    tr = dataclasses.replace(TrackParams(), extend_to_m=0.01, contact_patch_m=0.013)
    bare = dataclasses.replace(tr, contact_patch_m=0.0)
    f = np.array([0.1, 1.0, 10.0, 1 / 0.013, 60.0])
    ratio = spatial_psd(tr, f) / np.maximum(spatial_psd(bare, f), 1e-300)
    assert ratio[0] == pytest.approx(1.0, abs=1e-4) and ratio[1] == pytest.approx(1.0, abs=1e-3)
    assert ratio[3] == pytest.approx(0.0, abs=1e-12)  # the first zero: a wavelength equal to the patch
    assert 0 < ratio[2] < 1


def test_a_realisation_of_the_extended_spectrum_has_its_variance():
    tr = dataclasses.replace(TrackParams(), extend_to_m=0.5)
    prof = realise(tr, seed=3, n_points=1 << 20)
    assert prof.ds == pytest.approx(0.5 / 16)
    assert np.std(prof.z) == pytest.approx(band_rms(tr), rel=0.05)
