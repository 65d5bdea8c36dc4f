"""Free-free beam modes: roots, frequency ratios, normalisation and orthogonality."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from carbody_monitor.model.beam import bending_frequencies, free_free_roots, mode_shape, mode_shapes

L = 24.275


def test_roots_satisfy_characteristic_equation_and_known_values():
    roots = free_free_roots(6)
    np.testing.assert_allclose(roots[:4], [4.73004, 7.85320, 10.99561, 14.13717], atol=1e-5)
    residual = np.cos(roots) - 1.0 / np.cosh(roots)
    assert np.max(np.abs(residual)) < 1e-13
    # asymptotically (k + 1/2)·π
    assert abs(roots[-1] - 6.5 * math.pi) < 1e-6



def test_roots_are_those_a_bracketing_solver_finds_in_each_interval():
    from scipy.optimize import brentq

    roots = free_free_roots(200)
    want = [brentq(lambda x: math.cos(x) - 1.0 / math.cosh(x), k * math.pi, (k + 1) * math.pi, xtol=1e-14,
                   rtol=1e-15) for k in range(1, 201)]
    np.testing.assert_allclose(roots, want, rtol=1e-15, atol=0)
    assert all(k * math.pi < r < (k + 1) * math.pi for k, r in enumerate(roots, start=1))

def test_frequency_ratios_of_free_free_beam():
    f = bending_frequencies(3, L, ei=5.0e9, rho_a=44000 / L)
    assert f[1] / f[0] == pytest.approx(2.757, abs=1e-3)
    assert f[2] / f[0] == pytest.approx(5.404, abs=1e-3)


@pytest.mark.parametrize("k", range(5))
def test_mode_normalised_to_length_and_two_at_ends(k):
    bl = free_free_roots(5)[k]
    norm, _ = quad(lambda s: mode_shape(bl, s / L) ** 2, 0, L, limit=200)
    assert norm == pytest.approx(L, rel=1e-9)
    assert abs(mode_shape(bl, 0.0)) == pytest.approx(2.0, rel=1e-9)
    assert abs(mode_shape(bl, 1.0)) == pytest.approx(2.0, rel=1e-9)


def test_modes_orthogonal_to_rigid_shapes_and_each_other():
    roots = free_free_roots(4)
    for i, bi in enumerate(roots):
        assert abs(quad(lambda s, b=bi: mode_shape(b, s / L), 0, L)[0]) < 1e-8 * L
        assert abs(quad(lambda s, b=bi: (s - L / 2) * mode_shape(b, s / L), 0, L)[0]) < 1e-7 * L**2
        for bj in roots[i + 1 :]:
            val = quad(lambda s, a=bi, b=bj: mode_shape(a, s / L) * mode_shape(b, s / L), 0, L, limit=200)[0]
            assert abs(val) < 1e-8 * L


def test_high_mode_keeps_symmetry_and_end_values():
    # Y_k(L - s) = (-1)^(k+1) Y_k(s); the textbook cosh - sigma*sinh form loses this to
    # cancellation at large beta*s, the stable form must not.
    roots = free_free_roots(12)
    s = np.linspace(0, 1, 41)
    for k, bl in enumerate(roots, start=1):
        y = mode_shape(bl, s)
        np.testing.assert_allclose(y[::-1], (-1) ** (k + 1) * y, atol=1e-9)
        assert abs(y[-1]) == pytest.approx(2.0, abs=1e-9)


def test_mode_shapes_at_centre_positions():
    y = mode_shapes(3, L, [0.0, -L / 2])
    assert y.shape == (3, 2)
    assert abs(y[1, 0]) < 1e-12  # antisymmetric second mode is zero at the centre
    np.testing.assert_allclose(np.abs(y[:, 1]), 2.0, rtol=1e-9)
