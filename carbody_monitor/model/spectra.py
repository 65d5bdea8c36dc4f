"""Track irregularity spectra, as a table: a new spectrum is one entry of :data:`SPECTRA`.

Every spectrum is one-sided, in m²/(1/m), against the spatial frequency ``f_s`` in cycles/m
(> 0). Spectra given in rad/m are converted with ``S(f_s) = 2π·S(Ω = 2π f_s)``.

References
----------
TB/T 3352-2014, *PSD of ballastless track irregularities of high-speed railway* (Chinese
high-speed ballastless track, the form used in vertical-model.md).
Claus, H. and Schiehlen, W., "Modeling and simulation of railway bogie structural vibrations",
Vehicle System Dynamics 29 (1998) — the German high-speed spectra.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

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


def german_psd(fs: ArrayLike, a_v: float = GERMAN_AV["german_low"]) -> Array:
    """German high-speed spectrum of level ``a_v`` (m·rad) converted to m²/(1/m)."""
    omega = 2 * np.pi * np.asarray(fs, dtype=float)
    s_omega = a_v * GERMAN_OMEGA_C**2 / ((omega**2 + GERMAN_OMEGA_R**2) * (omega**2 + GERMAN_OMEGA_C**2))
    return 2 * np.pi * s_omega  # type: ignore[no-any-return]


@dataclasses.dataclass(frozen=True)
class Spectrum:
    """A named irregularity spectrum: its PSD function and where it comes from."""

    psd: Callable[[ArrayLike], Array]
    description: str


SPECTRA: dict[str, Spectrum] = {
    "tbt3352": Spectrum(tbt3352_psd, "TB/T 3352-2014 Chinese high-speed ballastless track"),
    "german_low": Spectrum(
        functools.partial(german_psd, a_v=GERMAN_AV["german_low"]), "German high-speed, low interference"
    ),
    "german_high": Spectrum(
        functools.partial(german_psd, a_v=GERMAN_AV["german_high"]), "German high-speed, high interference"
    ),
}
