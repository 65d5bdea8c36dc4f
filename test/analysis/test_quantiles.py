"""The quantiles' own incomplete gamma and beta functions and their inverses: against closed forms, against
scipy.special over the arguments the detectors use and beyond, and their domain errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special

from carbody_monitor.analysis.quantiles import (
    QuantileError,
    beta_inc,
    chi2_ppf,
    f_isf,
    gamma_inc,
    gamma_isf_over_median,
    norm_ppf,
)


def test_the_incomplete_functions_equal_their_closed_forms():
    for x in (1e-8, 0.3, 1.0, 2.5, 7.0, 40.0):
        assert gamma_inc(1.0, x) == pytest.approx(-math.expm1(-x), rel=1e-14)
        # integer shape: P(n, x) = e^(−x) Σ_{k≥n} x^k/k! (Poisson's tail; no cancellation at any x)
        ref = math.exp(-x) * math.fsum(math.exp(k * math.log(x) - math.lgamma(k + 1)) for k in range(4, 400))
        assert gamma_inc(4.0, x) == pytest.approx(ref, rel=1e-12)
    for y in (1e-9, 0.01, 0.37, 0.5, 0.93, 1 - 1e-9):
        assert beta_inc(3.5, 1.0, y) == pytest.approx(y**3.5, rel=1e-13)
        assert beta_inc(1.0, 2.5, y) == pytest.approx(-math.expm1(2.5 * math.log1p(-y)), rel=1e-13)
        arcsine = 2 / math.pi * math.atan2(math.sqrt(y), math.sqrt(1 - y))  # (accurate at both ends)
        assert beta_inc(0.5, 0.5, y) == pytest.approx(arcsine, rel=1e-13)
    assert gamma_inc(2.0, 0.0) == 0.0 and beta_inc(2.0, 3.0, 0.0) == 0.0 and beta_inc(2.0, 3.0, 1.0) == 1.0


def test_the_quantiles_equal_their_closed_forms():
    for q in (1e-12, 0.05, 0.5, 0.95, 1 - 1e-9):
        assert chi2_ppf(q, 2.0) == pytest.approx(-2 * math.log1p(-q), rel=1e-13)  # χ²₂ is exponential
    for k, p in [(1, 1e-8), (1, 0.3), (1, 0.9)]:  # Gamma(1, 1): exceeds ln(1/p), median ln 2
        assert gamma_isf_over_median(k, p) == pytest.approx(-math.log(p) / math.log(2), rel=1e-13)
    assert norm_ppf(0.5) == 0.0
    for q in (2.0**-50, 2.0**-20, 2.0**-6, 0.25, 0.375):  # 1 − q exact: the two tails mirror each other
        assert norm_ppf(1 - q) == -norm_ppf(q)
    for q in (1e-300, 1e-20, 1e-6, 0.02, 0.3, 0.49):
        assert 0.5 * math.erfc(-norm_ppf(q) / math.sqrt(2)) == pytest.approx(q, rel=1e-14)


@pytest.mark.parametrize("dof", [0.3, 1.0, 2.0, 7.3, 16.0, 95.0, 1e3, 1e4, 2e5])
def test_the_chi2_and_gamma_quantiles_equal_scipy_special(dof):
    for q in (1e-12, 1e-9, 1e-6, 1e-3, 0.05, 0.5, 0.84, 0.95, 0.999, 1 - 1e-9):
        assert chi2_ppf(q, dof) == pytest.approx(2 * special.gammaincinv(dof / 2, q), rel=1e-11)
    k = max(round(dof), 1)
    for p in (1e-14, 1e-12, 1e-8, 1e-4, 0.01, 0.3, 0.7, 0.99):
        ref = special.gammainccinv(k, p) / special.gammaincinv(k, 0.5)
        assert gamma_isf_over_median(k, p) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("d1", [1.0, 2.0, 3.0, 4.5, 10.0, 30.0, 300.0])
def test_the_f_quantiles_put_their_tail_probability_where_scipy_special_says(d1):
    # against scipy's incomplete beta function, not its inverse: scipy 1.11's betaincinv is off by up to 2 % in
    # the far tail (p = 1e-12, d₂ = 300: 30.312 where the closed form of F(2, d) gives 30.340, as f_isf does)
    for d2 in (1.0, 2.0, 5.0, 30.0, 61.2, 300.0, 3000.0):
        for p in (1e-12, 1e-9, 1e-6, 1e-4, 0.01, 0.05, 0.5, 0.9):
            x = f_isf(p, d1, d2)
            assert special.betainc(d2 / 2, d1 / 2, d2 / (d2 + d1 * x)) == pytest.approx(p, rel=1e-10)
            assert beta_inc(d2 / 2, d1 / 2, 0.37) == pytest.approx(special.betainc(d2 / 2, d1 / 2, 0.37), rel=1e-12)


def test_the_f_quantiles_equal_scipy_special_where_it_is_accurate():
    for d1, d2 in [(2.0, 2.0), (2.0, 30.0), (4.5, 61.2), (30.0, 300.0)]:
        for p in (1e-6, 1e-4, 0.05, 0.5, 0.9):
            y = special.betaincinv(d2 / 2, d1 / 2, p)
            assert f_isf(p, d1, d2) == pytest.approx(d2 * (1 - y) / (d1 * y), rel=1e-10)


def test_the_normal_quantile_equals_scipy_ndtri_to_an_ulp_or_two():
    for q in [*np.logspace(-300, -1, 60), 0.2, 0.45, 0.5, 0.55, 0.84, 0.95, 0.999, 1 - 1e-12]:
        assert norm_ppf(float(q)) == pytest.approx(special.ndtri(q), rel=2e-15, abs=1e-300)


@pytest.mark.parametrize("call", [lambda: chi2_ppf(0.0, 3.0), lambda: chi2_ppf(1.0, 3.0), lambda: chi2_ppf(0.5, 0.0),
                                  lambda: f_isf(1.5, 2.0, 3.0), lambda: f_isf(0.1, -1.0, 3.0),
                                  lambda: gamma_isf_over_median(4, 0.0), lambda: norm_ppf(1.0),
                                  lambda: norm_ppf(math.nan)])
def test_an_argument_outside_the_domain_is_a_quantile_error(call):
    with pytest.raises(QuantileError, match="allowed"):
        call()
