"""The analysis's FFTs: numpy's on numpy 2, scipy.fft's on numpy 1.

numpy 2's :mod:`numpy.fft` is pocketfft's C++ code, as :mod:`scipy.fft` is: on the analysis's sizes here (numpy
2.4, scipy 1.17) the two give the same bits, numpy's with less overhead a call (115 against 151 µs for four
8192-sample segments). Why not scipy.fft everywhere: importing any scipy subpackage imports scipy's array-API
layer (with numpy.testing and numpy.f2py), ~0.3 s of CPU at every start of the CLI, a fleet worker or a node —
a tenth of ``analyze``'s CPU for a recorded hour of blocks. numpy 1's FFT is its older C pocketfft; on Jazzy's
numpy 1.26 the analysis keeps scipy.fft (1.11, whose import is lighter), as before.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

NUMPY_2 = int(np.__version__.split(".")[0]) >= 2  #: numpy's FFT is pocketfft's C++ code from numpy 2.0 on

rfft: Callable[..., Any]
ifft: Callable[..., Any]
if NUMPY_2:
    rfft, ifft = np.fft.rfft, np.fft.ifft
else:  # pragma: no cover - the noble lane's
    import scipy.fft

    rfft, ifft = scipy.fft.rfft, scipy.fft.ifft
