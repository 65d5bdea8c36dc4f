"""The spectrum stage's FFT equals scipy.fft's (numpy's on numpy 2: the same pocketfft code, no scipy import)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.fft

from carbody_monitor.analysis.fft import NUMPY_2, rfft


@pytest.mark.parametrize("shape", [(1, 256), (3, 2048), (4, 8192), (1, 1000), (1, 4097), (5, 12288)])
def test_the_fft_equals_scipy_fft(shape):
    x = np.random.default_rng(sum(shape)).standard_normal(shape)
    ref = scipy.fft.rfft(x, axis=1)
    got = rfft(x, axis=1)
    assert got.shape == ref.shape and got.dtype == np.complex128
    assert np.allclose(got, ref, rtol=0, atol=1e-14 * np.abs(ref).max())


def test_numpy_2_is_told_from_numpy_1():
    assert (int(np.__version__.split(".")[0]) >= 2) == NUMPY_2
    assert (rfft is np.fft.rfft) == NUMPY_2
