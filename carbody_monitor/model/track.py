"""Vertical track irregularity: spectra and seeded realisations.

Spectra are one-sided, in m²/(1/m) against the spatial frequency ``f_s`` in cycles/m.

References
----------
TB/T 3352-2014, *PSD of ballastless track irregularities of high-speed railway* (Chinese
high-speed ballastless track, the form used in vertical-model.md).
Claus, H. and Schiehlen, W., "Modeling and simulation of railway bogie structural vibrations",
Vehicle System Dynamics 29 (1998) — the German high-speed spectra.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from carbody_monitor.model.parameters import TrackParams

Array = NDArray[np.float64]

# TB/T 3352-2014 vertical profile: S = A / f_s^n (mm²/(1/m)), pieces split at the break points.
_TBT_BREAKS = (0.0187, 0.0474, 0.1533)
_TBT_A = (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4)
_TBT_N = (3.3891, 1.9271, 1.3643, 3.4516)

GERMAN_AV = {"german_low": 4.032e-7, "german_high": 1.080e-6}  # m·rad
GERMAN_OMEGA_C = 0.8246  # rad/m
GERMAN_OMEGA_R = 0.0206  # rad/m


def tbt3352_psd(fs: ArrayLike) -> Array:
    """TB/T 3352-2014 ballastless-track vertical PSD, m²/(1/m), at ``fs`` in 1/m (> 0)."""
    f = np.asarray(fs, dtype=float)
    piece = np.searchsorted(_TBT_BREAKS, f)
    a = np.take(_TBT_A, piece)
    n = np.take(_TBT_N, piece)
    with np.errstate(divide="ignore"):
        return 1e-6 * a / f**n  # type: ignore[no-any-return]


def german_psd(fs: ArrayLike, level: str = "german_low") -> Array:
    """German high-speed spectrum converted to m²/(1/m): S(f_s) = 2π·S(Ω = 2π f_s)."""
    omega = 2 * np.pi * np.asarray(fs, dtype=float)
    av = GERMAN_AV[level]
    s_omega = av * GERMAN_OMEGA_C**2 / ((omega**2 + GERMAN_OMEGA_R**2) * (omega**2 + GERMAN_OMEGA_C**2))
    return 2 * np.pi * s_omega  # type: ignore[no-any-return]


def spatial_psd(track: TrackParams, fs: ArrayLike) -> Array:
    """The configured spectrum at ``fs`` (1/m), zero outside the wavelength band."""
    f = np.asarray(fs, dtype=float)
    inside = (f >= 1 / track.wavelength_max_m) & (f <= 1 / track.wavelength_min_m)
    safe = np.where(inside, f, 1.0)
    s = tbt3352_psd(safe) if track.spectrum == "tbt3352" else german_psd(safe, track.spectrum)
    return np.where(inside, s, 0.0)


def temporal_psd(track: TrackParams, f: ArrayLike, speed_mps: float) -> Array:
    """Temporal PSD m²/Hz of the irregularity under a wheel at ``speed_mps``: S(f/v)/v."""
    if speed_mps <= 0:
        return np.zeros(np.shape(f))
    return spatial_psd(track, np.asarray(f, dtype=float) / speed_mps) / speed_mps


def band_rms(track: TrackParams, n: int = 200_000) -> float:
    """RMS (m) of the irregularity over its wavelength band, by integration of the PSD."""
    f = np.geomspace(1 / track.wavelength_max_m, 1 / track.wavelength_min_m, n)
    return math.sqrt(float(np.trapezoid(spatial_psd(track, f), f)))


@dataclasses.dataclass(frozen=True)
class TrackProfile:
    """A seeded, periodic realisation z_0(s) of the track profile and its slope dz_0/ds.

    The profile is a sum of cosines at the spatial frequencies m/(N·ds) of a periodic grid,
    amplitude ``sqrt(2·S(f_m)·Δf)`` and uniform random phase, made with one inverse real
    FFT. Being periodic (period ``N·ds``, 524 km by default) it can be sampled for ever with
    no seam. Between grid points it is evaluated by cubic Hermite interpolation with the
    exact slope, 4th-order accurate (error at most 6.2e-5 of the amplitude at the shortest wavelength, h = λ_min/16).
    """

    ds: float
    z: Array
    dz: Array

    @property
    def period_m(self) -> float:
        return self.ds * self.z.size

    def evaluate(self, s: Array) -> tuple[Array, Array]:
        """Profile ``z_0`` (m) and slope ``dz_0/ds`` (m/m) at positions ``s`` (m)."""
        u = np.asarray(s, dtype=float) / self.ds
        i0 = np.floor(u)
        t = u - i0
        n = self.z.size
        i = i0.astype(np.int64) % n
        j = (i + 1) % n
        z0, z1 = self.z[i], self.z[j]
        d0, d1 = self.dz[i] * self.ds, self.dz[j] * self.ds
        t2 = t * t
        t3 = t2 * t
        z = (2 * t3 - 3 * t2 + 1) * z0 + (t3 - 2 * t2 + t) * d0 + (3 * t2 - 2 * t3) * z1 + (t3 - t2) * d1
        dz = ((6 * t2 - 6 * t) * (z0 - z1) + (3 * t2 - 4 * t + 1) * d0 + (3 * t2 - 2 * t) * d1) / self.ds
        return z, dz


def realise(track: TrackParams, seed: int, n_points: int = 1 << 22, ds: float | None = None) -> TrackProfile:
    """Seeded periodic realisation of the configured track spectrum.

    Parameters
    ----------
    track : TrackParams
        Spectrum and wavelength band.
    seed : int
        Seed of the phases (``numpy.random.default_rng``).
    n_points : int
        Grid points (even); the period is ``n_points·ds``.
    ds : float, optional
        Grid spacing (m); default 1/16 of the shortest wavelength.
    """
    if n_points < 16 or n_points % 2:
        raise ValueError(f"n_points = {n_points} (allowed: even, >= 16)")
    step = track.wavelength_min_m / 16 if ds is None else ds
    rng = np.random.default_rng(seed)
    m = np.arange(n_points // 2 + 1)
    dfs = 1.0 / (n_points * step)
    fs = m * dfs
    amp = np.sqrt(2 * spatial_psd(track, fs) * dfs)
    phase = rng.uniform(0, 2 * np.pi, fs.size)
    spec = (n_points / 2) * amp * np.exp(1j * phase)
    spec[0] = 0.0
    spec[-1] = 0.0
    z = np.fft.irfft(spec, n_points)
    dz = np.fft.irfft(spec * (2j * np.pi * fs), n_points)
    return TrackProfile(ds=step, z=z, dz=dz)
