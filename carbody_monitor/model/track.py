"""Vertical track irregularity: the configured spectrum in its band, and seeded realisations.

The spectra themselves are the table :data:`carbody_monitor.model.spectra.SPECTRA`; spectra are
one-sided, in m²/(1/m) against the spatial frequency ``f_s`` in cycles/m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from carbody_monitor.model.spectra import SPECTRA
from carbody_monitor.model.vehicle import TrackParams

Array = NDArray[np.float64]

def spatial_psd(track: TrackParams, fs: ArrayLike) -> Array:
    """The configured spectrum at ``fs`` (1/m), zero outside the wavelength band.

    Below ``wavelength_min_m`` (the spectrum's published end, 2 m for TB/T 3352) it is continued down to
    ``extend_to_m`` when that is set: ASSUMPTION, the published spectrum's own power law at its end,
    ``S(f) = S(f_e)·(f/f_e)^−n`` with ``n`` its local log-log slope there (for TB/T 3352 the last piece's
    3.45) — the smooth continuation, not a measured short-wave spectrum. The wheel–rail contact patch of
    length ``contact_patch_m`` averages the profile seen by the wheel: ``|sinc(f·l)|²`` (a rectangular
    moving average, the first approximation of Remington's contact filter, J. Sound Vib. 116 (1987)).
    """
    f = np.asarray(fs, dtype=float)
    f_end = 1 / track.wavelength_min_m
    f_top = 1 / track.shortest_m
    inside = (f >= 1 / track.wavelength_max_m) & (f <= f_top)
    spec = SPECTRA[track.spectrum].psd
    safe = np.where(inside, np.minimum(f, f_end), 1.0)
    s = spec(safe)
    if track.extend_to_m is not None:
        n = -math.log(float(spec(f_end)) / float(spec(f_end / 1.01))) / math.log(1.01)  # local slope at the end
        beyond = inside & (f > f_end)
        s = np.where(beyond, float(spec(f_end)) * (np.maximum(f, f_end) / f_end) ** (-n), s)
    if track.contact_patch_m > 0:
        s = s * np.sinc(f * track.contact_patch_m) ** 2  # numpy's sinc is sin(πx)/(πx)
    return np.where(inside, s, 0.0)


def temporal_psd(track: TrackParams, f: ArrayLike, speed_mps: float) -> Array:
    """Temporal PSD m²/Hz of the irregularity under a wheel at ``speed_mps``: S(f/v)/v."""
    if speed_mps <= 0:
        return np.zeros(np.shape(f))
    return spatial_psd(track, np.asarray(f, dtype=float) / speed_mps) / speed_mps


def band_rms(track: TrackParams, n: int = 200_000) -> float:
    """RMS (m) of the irregularity over its wavelength band, by integration of the PSD."""
    # imported here, not at the module's top: np.trapezoid needs numpy 2 (Jazzy, Ubuntu 24.04, has 1.26), and
    # scipy.integrate at every start of `analyze`, which never integrates, cost ~45 ms of CPU
    from scipy.integrate import trapezoid

    f = np.geomspace(1 / track.wavelength_max_m, 1 / track.shortest_m, n)
    return math.sqrt(float(trapezoid(spatial_psd(track, f), f)))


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
    step = track.shortest_m / 16 if ds is None else ds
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
