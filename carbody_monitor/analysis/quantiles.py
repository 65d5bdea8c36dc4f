"""The distribution quantiles the detectors use, computed here in Python floats (no scipy).

- χ²_ν lower quantile: ``2·P⁻¹(ν/2, q)`` (P the regularized lower incomplete gamma function);
- F(d₁, d₂) upper quantile: with ``y = I⁻¹(d₂/2, d₁/2; p)`` (I the regularized incomplete beta function, X ~
  F ⇒ d₂/(d₂ + d₁X) ~ Beta(d₂/2, d₁/2)), ``X = d₂(1 − y)/(d₁y)`` — the small tail probability goes in as
  itself, not as ``1 − p``;
- Gamma(K, scale 1/K) upper quantile and median: ``Q⁻¹(K, p)/K`` and ``P⁻¹(K, ½)/K``;
- standard normal quantile: ``Φ⁻¹``.

The functions: P and Q by their series and continued fraction, I by its continued fraction (modified Lentz),
each inverted by Halley's iteration from the usual starting values (seeded by our Φ⁻¹), kept inside a bracket
that bisection narrows; Φ⁻¹ from Acklam's rational approximation (relative error < 1.2e-9) and two Halley steps on
``math.erfc``. Tested equal to scipy.special and scipy.stats to ~1e-12 relative on both scipy versions CI
runs, and the incomplete functions against closed forms.

Why our own: the detectors ask for a handful of these at a monitor's start (each cached by its caller), and
any scipy subpackage imports scipy's array-API layer (with numpy.testing and numpy.f2py), ~0.3 s of CPU at
every start-up of the CLI, a fleet worker or a node; these were the analysis's last use of scipy there.

References
----------
Press, W. H. et al., *Numerical Recipes*, 3rd ed., Cambridge (2007), 6.2 (incomplete gamma function, its
inverse), 6.4 (incomplete beta function, its inverse), 5.2 (Lentz's method). Acklam, P. J., "An algorithm
for computing the inverse normal cumulative distribution function" (2003).
"""

from __future__ import annotations

import math
from collections.abc import Callable

_EPS = 1e-16  #: a series term or a continued fraction's step below this share of the sum ends it
_TINY = 1e-300  #: Lentz's guard against a zero denominator
_MAX_TERMS = 100_000  #: an argument whose series or fraction has not converged by then is not one we use


class QuantileError(ArithmeticError):
    """A quantile's argument outside its domain, or an iteration that did not converge."""


def _gamma_pq(a: float, x: float) -> tuple[float, float]:
    """(P(a, x), Q(a, x)): the series of P below ``x = a + 1``, the continued fraction of Q above."""
    if x <= 0:
        return 0.0, 1.0
    front = math.exp(a * math.log(x) - x - math.lgamma(a))  # x^a e^(-x) / Γ(a)
    if x < a + 1:  # P = front · Σ x^n / (a (a+1) … (a+n))
        term = total = 1.0 / a
        ap = a
        for _ in range(_MAX_TERMS):
            ap += 1.0
            term *= x / ap
            total += term
            if term < total * _EPS:
                p = front * total
                return p, 1.0 - p
        raise QuantileError(f"incomplete gamma series: no convergence at a = {a:g}, x = {x:g}")
    b = x + 1.0 - a  # Q = front · 1/(x+1−a− 1·(1−a)/(x+3−a− 2·(2−a)/(x+5−a− …)))
    c, d = 1.0 / _TINY, 1.0 / b
    h = d
    for i in range(1, _MAX_TERMS):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = b + an / c
        c = c if abs(c) > _TINY else _TINY
        step = d * c
        h *= step
        if abs(step - 1.0) < _EPS:
            q = front * h
            return 1.0 - q, q
    raise QuantileError(f"incomplete gamma fraction: no convergence at a = {a:g}, x = {x:g}")


def _beta_cf(a: float, b: float, x: float) -> float:
    """The continued fraction of I_x(a, b) (converges fast for x < (a + 1)/(a + b + 2))."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    h = d
    for m in range(1, _MAX_TERMS):
        m2 = 2 * m
        for aa in (m * (b - m) * x / ((qam + m2) * (a + m2)), -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))):
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > _TINY else _TINY)
            c = 1.0 + aa / c
            c = c if abs(c) > _TINY else _TINY
            h *= d * c
        if abs(d * c - 1.0) < _EPS:
            return h
    raise QuantileError(f"incomplete beta fraction: no convergence at a = {a:g}, b = {b:g}, x = {x:g}")


def _log_beta_front(a: float, b: float, x: float) -> float:
    """ln(x^a (1−x)^b / B(a, b))."""
    return math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)


def beta_inc(a: float, b: float, x: float) -> float:
    """The regularized incomplete beta function I_x(a, b), for a, b > 0 and 0 ≤ x ≤ 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(_log_beta_front(a, b, x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_cf(a, b, x) / a
    return 1.0 - front * _beta_cf(b, a, 1.0 - x) / b


def gamma_inc(a: float, x: float) -> float:
    """The regularized lower incomplete gamma function P(a, x), for a > 0 and x ≥ 0."""
    return _gamma_pq(a, x)[0]


def _halley(
    err: Callable[[float], tuple[float, float]], curvature: Callable[[float], float], x: float, lo: float, hi: float
) -> float:
    """The root of ``err`` in (lo, hi) from ``x``: ``err(x)`` gives (error, derivative) and ``curvature(x)`` the
    second derivative over the first; a step out of the bracket, or a zero derivative, bisects it instead."""
    for _ in range(200):
        e, slope = err(x)
        if e == 0.0:
            return x
        if e > 0:  # err increases with x (every caller's does)
            hi = x
        else:
            lo = x
        u = e / slope if slope > 0 else math.inf
        step = u / (1.0 - 0.5 * min(1.0, u * curvature(x)))  # Halley's step; the denominator is >= 1/2
        new = x - step
        if abs(step) <= 1e-15 * abs(x):  # converged (a step this small may round onto the bracket's end)
            return new
        if not lo < new < hi:
            new = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * x
            if new in (lo, hi):  # the bracket is two neighbouring floats
                return new
        x = new
    raise QuantileError("quantile iteration: no convergence")


def _gamma_inv(a: float, p: float, upper: bool) -> float:
    """x with P(a, x) = p, or with Q(a, x) = p when ``upper`` (a tail probability taken as itself)."""
    if not (a > 0 and 0.0 < p < 1.0):
        raise QuantileError(f"gamma quantile of probability {p:g} at shape {a:g} (allowed: 0 < p < 1, a > 0)")
    if p > 0.5:  # the smaller tail, where P or Q is accurate to its last bits (1 − p is exact here)
        p, upper = 1.0 - p, not upper
    lower_p = 1.0 - p if upper else p  # only for the starting value
    if a > 1.0:
        z = norm_ppf(lower_p)  # Wilson and Hilferty's cube
        x = max(1e-3, a * (1.0 - 1.0 / (9.0 * a) + z / (3.0 * math.sqrt(a))) ** 3)
    else:
        t = 1.0 - a * (0.253 + a * 0.12)
        x = (lower_p / t) ** (1.0 / a) if lower_p < t else 1.0 - math.log1p(-(lower_p - t) / (1.0 - t))
    lg = math.lgamma(a)

    def err(x: float) -> tuple[float, float]:
        pv, qv = _gamma_pq(a, x)
        density = math.exp((a - 1.0) * math.log(x) - x - lg) if x > 0 else 0.0
        return (p - qv if upper else pv - p), density

    return _halley(err, lambda x: (a - 1.0) / x - 1.0, max(x, 1e-300), 0.0, math.inf)


def _beta_inv(a: float, b: float, p: float) -> float:
    """y with I_y(a, b) = p."""
    if not (a > 0 and b > 0 and 0.0 < p < 1.0):
        raise QuantileError(f"beta quantile of probability {p:g} at ({a:g}, {b:g}) (allowed: 0 < p < 1, a, b > 0)")
    if a >= 1.0 and b >= 1.0:
        z = -norm_ppf(p)  # (Numerical Recipes' sign: the upper quantile)
        al = (z * z - 3.0) / 6.0
        h = 2.0 / (1.0 / (2.0 * a - 1.0) + 1.0 / (2.0 * b - 1.0))
        skew = 1.0 / (2.0 * b - 1.0) - 1.0 / (2.0 * a - 1.0)
        w = z * math.sqrt(al + h) / h - skew * (al + 5.0 / 6.0 - 2.0 / (3.0 * h))
        y = a / (a + b * math.exp(2.0 * w))
    else:
        t = math.exp(a * math.log(a / (a + b))) / a
        u = math.exp(b * math.log(b / (a + b))) / b
        y = (a * (t + u) * p) ** (1.0 / a) if p < t / (t + u) else 1.0 - (b * (t + u) * (1.0 - p)) ** (1.0 / b)
    y = min(max(y, 1e-300), 1.0 - 1e-16)
    log_b = math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)

    def err(y: float) -> tuple[float, float]:
        density = math.exp((a - 1.0) * math.log(y) + (b - 1.0) * math.log1p(-y) - log_b)
        return beta_inc(a, b, y) - p, density

    return _halley(err, lambda y: (a - 1.0) / y - (b - 1.0) / (1.0 - y), y, 0.0, 1.0)


# Acklam's coefficients: the central region |q − ½| ≤ 0.47575 and the tails
_A = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
      -3.066479806614716e01, 2.506628277459239e00)
_B = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
      -1.328068155288572e01)
_C = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
      4.374664141464968e00, 2.938163982698783e00)
_D = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)


def _lower_normal(q: float) -> float:
    """Φ⁻¹(q) for 0 < q ≤ ½ (a lower tail, where ``erfc`` of a positive argument is accurate)."""
    if q < 0.02425:
        t = math.sqrt(-2.0 * math.log(q))
        x = (((((_C[0] * t + _C[1]) * t + _C[2]) * t + _C[3]) * t + _C[4]) * t + _C[5]) / (
            (((_D[0] * t + _D[1]) * t + _D[2]) * t + _D[3]) * t + 1.0)
    else:
        s = q - 0.5
        r = s * s
        x = (((((_A[0] * r + _A[1]) * r + _A[2]) * r + _A[3]) * r + _A[4]) * r + _A[5]) * s / (
            ((((_B[0] * r + _B[1]) * r + _B[2]) * r + _B[3]) * r + _B[4]) * r + 1.0)
    for _ in range(2):  # Halley on Φ(x) − q, Φ(x) = erfc(−x/√2)/2
        u = (0.5 * math.erfc(-x / math.sqrt(2.0)) - q) * math.sqrt(2.0 * math.pi) * math.exp(0.5 * x * x)
        x -= u / (1.0 + 0.5 * x * u)
    return x


def chi2_ppf(q: float, dof: float) -> float:
    """The ``q`` quantile of χ² with ``dof`` degrees of freedom."""
    return 2.0 * _gamma_inv(dof / 2.0, q, upper=False)


def f_isf(p: float, dof1: float, dof2: float) -> float:
    """The value an F(``dof1``, ``dof2``) variable exceeds with probability ``p``."""
    y = _beta_inv(dof2 / 2.0, dof1 / 2.0, p)
    return dof2 * (1.0 - y) / (dof1 * y)


def gamma_isf_over_median(shape: float, p: float) -> float:
    """For Gamma(``shape``, scale 1/shape): the value exceeded with probability ``p``, over the median."""
    return _gamma_inv(shape, p, upper=True) / _gamma_inv(shape, 0.5, upper=False)


def norm_ppf(q: float) -> float:
    """The ``q`` quantile of the standard normal distribution."""
    if not 0.0 < q < 1.0:
        raise QuantileError(f"normal quantile of probability {q:g} (allowed: 0 < q < 1)")
    return _lower_normal(q) if q <= 0.5 else -_lower_normal(1.0 - q)
