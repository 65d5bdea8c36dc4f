"""The distribution quantiles the detectors use, from :mod:`scipy.special` (the inverse incomplete gamma and beta
functions and the inverse normal CDF) rather than :mod:`scipy.stats`.

- χ²_ν lower quantile: ``2·P⁻¹(ν/2, q)`` (P the regularized lower incomplete gamma function);
- F(d₁, d₂) upper quantile: with ``y = I⁻¹(d₂/2, d₁/2; p)`` (I the regularized incomplete beta function, X ~
  F ⇒ d₂/(d₂ + d₁X) ~ Beta(d₂/2, d₁/2)), ``X = d₂(1 − y)/(d₁y)`` — the small tail probability goes in as
  itself, not as ``1 − p``;
- Gamma(K, scale 1/K) upper quantile and median: ``Q⁻¹(K, p)/K`` and ``P⁻¹(K, ½)/K``;
- standard normal quantile: ``Φ⁻¹``.

Equal to scipy.stats to ~1e-12 relative (tested on both scipy versions CI runs). Why not scipy.stats: its
import builds every distribution's documentation, ~0.8 s on current scipy at every start-up of the CLI, a fleet
worker or a node, for four one-line formulas.
"""

from __future__ import annotations

from scipy import special


def chi2_ppf(q: float, dof: float) -> float:
    """The ``q`` quantile of χ² with ``dof`` degrees of freedom."""
    return float(2.0 * special.gammaincinv(dof / 2.0, q))


def f_isf(p: float, dof1: float, dof2: float) -> float:
    """The value an F(``dof1``, ``dof2``) variable exceeds with probability ``p``."""
    y = float(special.betaincinv(dof2 / 2.0, dof1 / 2.0, p))
    return dof2 * (1.0 - y) / (dof1 * y)


def gamma_isf_over_median(shape: float, p: float) -> float:
    """For Gamma(``shape``, scale 1/shape): the value exceeded with probability ``p``, over the median."""
    return float(special.gammainccinv(shape, p) / special.gammaincinv(shape, 0.5))


def norm_ppf(q: float) -> float:
    """The ``q`` quantile of the standard normal distribution."""
    return float(special.ndtri(q))
