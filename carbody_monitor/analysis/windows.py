"""The Welch windows the analysis allows, computed as :func:`scipy.signal.get_window` defines them.

Periodic (DFT-even) generalized cosine windows ``w[n] = Σ_k a_k cos(k·φ_n)``, ``φ = linspace(-π, π, N + 1)``
without its last point, with the published coefficients (Hann [0.5, 0.5], Hamming [0.54, 0.46], Blackman
[0.42, 0.5, 0.08], the HFT flat top of scipy's ``flattop``; boxcar: ones), evaluated in the same order of
operations, so the values equal scipy's bit for bit (tested).

Why not scipy.signal: importing it takes ~1 s on current scipy (its array-API back-end layer; 0.3 s on
Ubuntu 24.04's 1.11), paid by every ``carbody-monitor analyze``, fleet worker and node at start-up, for five
formulas. Other window names still go to scipy.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

COSINE_COEFFICIENTS: dict[str, tuple[float, ...]] = {
    "hann": (0.5, 0.5),
    "hamming": (0.54, 1.0 - 0.54),  # scipy: general_hamming(alpha) = [alpha, 1 - alpha]
    "blackman": (0.42, 0.50, 0.08),
    "flattop": (0.21557895, 0.41663158, 0.277263158, 0.083578947, 0.006947368),
}


@functools.lru_cache(maxsize=64)
def _periodic(name: str, n: int) -> Array:
    if name == "boxcar":
        return np.ones(n)
    if name not in COSINE_COEFFICIENTS:
        from scipy.signal import get_window  # a window the analysis does not declare: scipy's own

        return np.asarray(get_window(name, n, fftbins=True), dtype=float)
    if n == 1:
        return np.ones(1)
    phi = np.linspace(-np.pi, np.pi, n + 1)
    w = np.zeros(n + 1)
    for k, a in enumerate(COSINE_COEFFICIENTS[name]):
        w += a * np.cos(k * phi)
    return w[:-1]


def periodic_window(name: str, n: int) -> Array:
    """The periodic window ``name`` of length ``n`` (a new array: callers may scale it)."""
    if n < 1:
        raise ValueError(f"window length {n} (allowed: >= 1)")
    return _periodic(name, n).copy()
