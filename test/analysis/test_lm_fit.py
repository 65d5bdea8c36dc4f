"""Levenberg–Marquardt: the minimum scipy's MINPACK finds, a linear problem's exact solution, and no success
claimed where there is none."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from carbody_monitor.analysis.lm_fit import levenberg_marquardt
from carbody_monitor.analysis.mount import sdof_jacobian, sdof_transmissibility


def _mount_problem(seed: int):
    """Weighted residuals of a noisy SDOF transmissibility, as the mount fit makes them."""
    rng = np.random.default_rng(seed)
    fe, xi, gain = rng.uniform(6, 16), rng.uniform(0.03, 0.3), rng.uniform(0.8, 1.2)
    f = np.arange(0.4 * fe, 2.5 * fe, 0.25)
    h = sdof_transmissibility(f, fe, xi, gain)
    h = h + 0.02 * np.abs(h) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    w = 1 / (0.02 * np.abs(h))

    def resid(p):
        d = (h - sdof_transmissibility(f, np.exp(p[0]), p[1], p[2])) * w
        return np.concatenate([d.real, d.imag])

    def jac(p):
        d = sdof_jacobian(f, np.exp(p[0]), p[1], p[2]) * -w
        return np.concatenate([d.real, d.imag], axis=1).T

    start = [np.log(fe * rng.uniform(0.85, 1.15)), 0.1, 1.0]
    return resid, jac, start


@pytest.mark.parametrize("seed", range(12))
def test_finds_the_minimum_minpack_finds(seed):
    resid, jac, x0 = _mount_problem(seed)
    ours = levenberg_marquardt(resid, jac, x0)
    ref = least_squares(resid, x0=x0, jac=jac, method="lm", xtol=1e-12, ftol=1e-12)
    assert ours.success and ref.success
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-7)
    np.testing.assert_allclose(ours.fun, resid(ours.x))
    np.testing.assert_allclose(ours.jac, jac(ours.x))


def test_a_linear_problem_is_solved_exactly():
    rng = np.random.default_rng(4)
    a, b = rng.standard_normal((40, 3)), rng.standard_normal(40)
    sol = levenberg_marquardt(lambda x: a @ x - b, lambda x: a, np.zeros(3))
    assert sol.success
    np.testing.assert_allclose(sol.x, np.linalg.lstsq(a, b, rcond=None)[0], rtol=1e-9)


def test_rosenbrock_from_the_classic_start():
    sol = levenberg_marquardt(lambda p: np.array([10 * (p[1] - p[0] ** 2), 1 - p[0]]),
                              lambda p: np.array([[-20 * p[0], 10.0], [-1.0, 0.0]]), [-1.2, 1.0])
    assert sol.success
    np.testing.assert_allclose(sol.x, [1.0, 1.0], rtol=1e-9)


def test_no_success_without_finite_residuals_or_within_the_steps_allowed():
    nan = levenberg_marquardt(lambda p: np.array([np.nan, p[0]]), lambda p: np.array([[0.0], [1.0]]), [1.0])
    assert not nan.success
    slow = levenberg_marquardt(lambda p: np.array([10 * (p[1] - p[0] ** 2), 1 - p[0]]),
                               lambda p: np.array([[-20 * p[0], 10.0], [-1.0, 0.0]]), [-1.2, 1.0], max_iter=3)
    assert not slow.success and slow.iterations == 3
