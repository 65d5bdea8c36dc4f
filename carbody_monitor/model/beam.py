"""Free–free Euler–Bernoulli beam modes of the car body.

References
----------
Blevins, R. D., *Formulas for Natural Frequency and Mode Shape*, Table 8-1 (free–free beam).
Docs: vertical-model.md, "Free–free beam modes".
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq


def _char(x: float) -> float:
    # cos(x)·cosh(x) − 1 = 0 written as cos(x) − 1/cosh(x): bounded, well conditioned.
    return math.cos(x) - 1.0 / math.cosh(x)


def free_free_roots(n: int) -> NDArray[np.float64]:
    """First ``n`` non-zero roots β_k·L of cos(βL)·cosh(βL) = 1.

    Root k (k = 1, 2, …) lies in (kπ, (k+1)π), where the characteristic function
    changes sign exactly once; it is found with :func:`scipy.optimize.brentq`.

    Returns
    -------
    ndarray, shape (n,)
        4.73004, 7.85320, 10.99561, 14.13717, …
    """
    if n < 0:
        raise ValueError(f"n = {n} must be >= 0")
    return np.array([brentq(_char, k * math.pi, (k + 1) * math.pi, xtol=1e-14, rtol=1e-15) for k in range(1, n + 1)])


def mode_shape(beta_l: float, s_over_l: ArrayLike) -> NDArray[np.float64]:
    """Free–free mode shape Y_k at ``s/L`` in [0, 1], normalised so that ∫₀ᴸ Y² ds = L.

    Y(s) = cosh(βs) + cos(βs) − σ·(sinh(βs) + sin(βs)),
    σ = (cosh βL − cos βL) / (sinh βL − sin βL).

    Evaluated as e^{−βs} + δ·sinh(βs) + cos(βs) − σ·sin(βs) with δ = 1 − σ computed
    without cancellation, so that high modes keep full precision at large βs.
    """
    u = beta_l * np.asarray(s_over_l, dtype=float)
    bl = beta_l
    denom = math.sinh(bl) - math.sin(bl)
    sigma = (math.cosh(bl) - math.cos(bl)) / denom
    delta = (math.cos(bl) - math.sin(bl) - math.exp(-bl)) / denom  # 1 − σ
    return np.exp(-u) + delta * np.sinh(u) + np.cos(u) - sigma * np.sin(u)  # type: ignore[no-any-return]


def mode_shapes(n: int, length: float, x: ArrayLike) -> NDArray[np.float64]:
    """Y_k(x + L/2) for k = 1…n at car-body positions ``x`` (m, from the centre).

    Returns
    -------
    ndarray, shape (n,) + shape of x
    """
    xs = (np.asarray(x, dtype=float) + length / 2) / length
    return np.array([mode_shape(bl, xs) for bl in free_free_roots(n)]).reshape((n, *np.shape(xs)))


def bending_frequencies(n: int, length: float, ei: float, rho_a: float) -> NDArray[np.float64]:
    """Bending frequencies f_k = β_k²·sqrt(EI/ρA) / (2π), Hz."""
    beta = free_free_roots(n) / length
    return beta**2 * math.sqrt(ei / rho_a) / (2 * math.pi)  # type: ignore[no-any-return]
