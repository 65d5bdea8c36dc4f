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


def _char(x: float) -> float:
    # cos(x)·cosh(x) − 1 = 0 written as cos(x) − 1/cosh(x): bounded, well conditioned.
    return math.cos(x) - 1.0 / math.cosh(x)


def free_free_roots(n: int) -> NDArray[np.float64]:
    """First ``n`` non-zero roots β_k·L of cos(βL)·cosh(βL) = 1.

    Root k (k = 1, 2, …) lies in (kπ, (k+1)π), near (k + ½)π where cos vanishes (1/cosh(βL) is 0.018 at the
    first root and falls as e^(−βL)). Newton's iteration on :func:`_char` from (k + ½)π converges to it in one to
    four steps. Not :func:`scipy.optimize.brentq`: this is scipy.optimize's only use at start-up of the analysis,
    whose import cost ~0.11 s of CPU in every process (the values agree to 1e-15, tested).

    Returns
    -------
    ndarray, shape (n,)
        4.73004, 7.85320, 10.99561, 14.13717, …
    """
    if n < 0:
        raise ValueError(f"n = {n} must be >= 0")
    return np.array([_root(k) for k in range(1, n + 1)])


def _root(k: int) -> float:
    x = (k + 0.5) * math.pi
    for _ in range(20):  # 1 to 4 steps reach one below 1e-16·x (k = 1…200); a root dithering by an ulp stops at 20
        step = _char(x) / (-math.sin(x) + math.tanh(x) / math.cosh(x))
        x -= step
        if abs(step) <= 1e-16 * x:
            break
    if not k * math.pi < x < (k + 1) * math.pi:  # pragma: no cover - not for k = 1…200 (tested)
        raise ArithmeticError(f"free-free root {k}: Newton's iteration left ({k}π, {k + 1}π) at {x!r}")
    return x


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
