"""The spectrum stage's FFT: numpy's on numpy 2, scipy.fft's on numpy 1.

numpy 2's :mod:`numpy.fft` is pocketfft's C++ code, as :mod:`scipy.fft` is: here (numpy 2.4, scipy 1.17) the two
give the same bits on every size tried (powers of two and 800 to 16,000 samples), numpy's with less overhead a call
on the Welch segments' batches (115 against 151 µs for four 8192-sample segments). Why not scipy.fft: importing any
scipy subpackage imports scipy's array-API layer (with numpy.testing and numpy.f2py), ~0.3 s of CPU at every start
of the CLI, a fleet worker or a node — a tenth of ``analyze``'s CPU for a recorded hour of blocks. numpy plans every
call where scipy keeps a plan cache, so the envelope analysis, with its many inverse FFTs of varying sizes, keeps
scipy.fft (imported at its first window: :mod:`~carbody_monitor.analysis.envelope`). numpy 1's FFT is its older C
pocketfft, 30 % slower on the segments' batches: on Jazzy's numpy 1.26 the spectrum keeps scipy.fft (1.11, whose
import is lighter), as before.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

NUMPY_2 = int(np.__version__.split(".")[0]) >= 2  #: numpy's FFT is pocketfft's C++ code from numpy 2.0 on

rfft: Callable[..., Any]
if NUMPY_2:
    rfft = np.fft.rfft
else:  # pragma: no cover - the noble lane's
    import scipy.fft

    rfft = scipy.fft.rfft
