"""Envelope analysis of a window of full-rate samples: the band from spectral kurtosis, the squared envelope
spectrum, the indicators users expect.

Impacts of a rolling-bearing defect excite a structural resonance of the housing, kHz above the rotor lines;
they are invisible in the low-frequency PSD and clear in the spectrum of the envelope of the right band.

- **The band** (:func:`kurtogram`): the spectral kurtosis of sub-band complex envelopes on a tree of band
  widths (fs/4, fs/6, fs/8, fs/12: the binary and 1/3 levels of Antoni's fast kurtogram, J. Antoni, "Fast
  computation of the kurtogram for the detection of transient faults", MSSP 21 (2007) 108–124). Each
  sub-band envelope is taken in the frequency domain: one FFT of the window, then per band the inverse FFT
  of its bins alone (the band's complex envelope, decimated to the band width), so a level costs about one
  FFT. Kurtosis of a complex envelope: E|c|⁴ / (E|c|²)² − 2 (0 for Gaussian noise, −1 for a steady tone,
  large for impacts). Why our own: no maintained Python package gives the kurtogram (pyfftw-based ports
  copy the MATLAB code with its filters); this is the same statistic on FFT-domain bands.
- **The envelope** of the chosen band: the kurtogram's own complex envelope of it (the band's bins, inverse
  FFT: decimated to the band width, enough for lines up to half of it), squared magnitude, mean removed,
  Hann, rFFT: the squared envelope spectrum (SES, R. B. Randall and J. Antoni, "Rolling element bearing
  diagnostics — A tutorial", MSSP 25 (2011) 485–520), in (m/s²)⁴/Hz.
- **Indicators**: kurtosis and crest factor of the raw window, RMS in bands (10–1000 Hz, 1–10 kHz).

Cost: one rFFT of the window, the bands' inverse FFTs (≈ half an FFT per level), one short rFFT for the
SES — against ``scipy.signal.hilbert`` + ``scipy.fft.rfft`` (three FFTs) in ``bench/bench_bearing.py``.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
DIVISORS = (4, 6, 8, 12)  #: band widths fs/d of the kurtogram's levels


@dataclasses.dataclass(frozen=True)
class Band:
    """A demodulation band (Hz) and the spectral kurtosis of its envelope."""

    lo_hz: float
    hi_hz: float
    kurtosis: float

    @property
    def centre_hz(self) -> float:
        return 0.5 * (self.lo_hz + self.hi_hz)

    @property
    def width_hz(self) -> float:
        return self.hi_hz - self.lo_hz


@dataclasses.dataclass(frozen=True)
class EnvelopeWindow:
    """One window's envelope analysis: the band, the SES on ``frequency`` (Hz), the raw indicators."""

    t_end_s: float  # data time of the window's end (s)
    band: Band
    ses: Array  # squared envelope spectrum, (m/s²)⁴/Hz, on df = 1/duration
    df_hz: float
    kurtosis: float  # of the raw window (excess: 0 for Gaussian)
    crest_factor: float
    rms_bands: dict[str, float]  # "10-1000" and "1000-10000" Hz, m/s²


def _complex_kurtosis(c: NDArray[np.complex128]) -> float:
    p = np.abs(c) ** 2
    m2 = float(np.mean(p))
    return float(np.mean(p**2)) / (m2 * m2) - 2.0 if m2 > 0 else math.nan


def kurtogram(
    spectrum: NDArray[np.complex128], fs: float, min_width_hz: float = 0.0, max_lo_hz: float | None = None
) -> tuple[list[Band], Band | None, NDArray[np.complex128] | None]:
    """Spectral kurtosis of every band of the tree (widths fs/4 ... fs/12, at least ``min_width_hz``, starting
    at or below ``max_lo_hz``); the band of highest (finite) kurtosis and its complex envelope (at the band's
    rate), None when no band has one.

    ``spectrum`` is the rFFT of the window (length n // 2 + 1).
    """
    import scipy.fft as sfft  # here, not at the top (see analyse_window)
    nbins = spectrum.size
    nyq = fs / 2
    hz_per_bin = fs / (2 * (nbins - 1))
    out: list[Band] = []
    best: Band | None = None
    best_c: NDArray[np.complex128] | None = None
    for d in DIVISORS:
        width = fs / d
        if width < min_width_hz:
            continue
        per = max(2, round(width / nyq * (nbins - 1)))  # bins per band
        for k in range(int(nyq // width)):
            a, b = k * per + 1, min((k + 1) * per + 1, nbins - 1)  # DC and Nyquist left out
            if b - a < 8 or (max_lo_hz is not None and a * hz_per_bin > max_lo_hz):
                continue
            c = sfft.ifft(spectrum[a:b])
            band = Band(a * hz_per_bin, b * hz_per_bin, _complex_kurtosis(c))
            out.append(band)
            if math.isfinite(band.kurtosis) and (best is None or band.kurtosis > best.kurtosis):
                best, best_c = band, c
    return out, best, best_c


def analyse_window(
    x: Array, fs: float, t_end_s: float, min_width_hz: float, max_lo_hz: float | None = None
) -> EnvelopeWindow:
    """The envelope analysis of one window ``x`` (m/s², mean included) at ``fs`` (Hz).

    The band is the kurtogram's maximum among bands at least ``min_width_hz`` wide (the envelope must carry
    the defect's harmonics and sidebands) starting at or below ``max_lo_hz`` (default: anywhere). Its complex
    envelope (decimated to the band's width, from the kurtogram) gives the squared envelope spectrum on the
    window's resolution up to half the band width.
    """
    # scipy.fft, imported at the first window, not at the analysis's start (see analysis/fft.py): its plan cache
    # makes the kurtogram's inverse FFTs of a few hundred bins and the 12,000-sample window's ~25 % cheaper
    # than numpy's, which plans every call (1.17 against 1.43 ms a window)
    import scipy.fft as sfft
    x = np.asarray(x, dtype=float)
    n = x.size
    xc = x - float(np.mean(x))
    spec = sfft.rfft(xc)
    _, best, c = kurtogram(spec, fs, min_width_hz, max_lo_hz)
    band = best if best is not None else Band(0.0, fs / 2, math.nan)
    if c is None:
        c = sfft.ifft(spec[1:-1]) if spec.size > 2 else np.zeros(8, dtype=np.complex128)
    env = np.abs(c) ** 2
    env -= float(np.mean(env))
    rate = env.size / (n / fs)  # the envelope's sample rate: its samples over the window's duration
    win = _hann(env.size)
    es = sfft.rfft(env * win)
    ses = (es.real**2 + es.imag**2) / (rate * float(np.sum(win**2)))
    ses[1:] *= 2.0
    x2 = xc * xc
    m2 = float(np.mean(x2))
    rms = math.sqrt(m2)
    kurt = float(np.dot(x2, x2)) / n / (m2 * m2) - 3.0 if m2 > 0 else math.nan
    crest = max(float(xc.max()), -float(xc.min())) / rms if rms > 0 else math.nan

    def band_rms(lo: float, hi: float) -> float:
        a, b = max(1, round(lo * n / fs)), min(spec.size, round(hi * n / fs))
        part = spec[a:b]
        return float(np.sqrt(2.0 * np.sum(part.real**2 + part.imag**2))) / n if b > a else math.nan

    return EnvelopeWindow(t_end_s, band, ses, fs / n, kurt, crest,
                          {"10-1000": band_rms(10.0, 1000.0), "1000-10000": band_rms(1000.0, 10000.0)})


@functools.lru_cache(maxsize=16)
def _hann(n: int) -> Array:
    return np.hanning(n)
