"""carbody_monitor: vibration monitoring of high-speed train car bodies with underframe rotating equipment.

One BLAS thread unless the environment says otherwise, set here before numpy loads: a multi-threaded BLAS
sums in an order that depends on its thread count, so the same bag analysed in a Dask worker (which Dask
starts with one thread) and in the serial fleet run, a node or ``analyze`` differed in the last bits of the
unbalance uncertainty — found on Ubuntu 24.04's numpy 1.26. The model's matrices are tens of rows: nothing
is lost. ``OMP_NUM_THREADS``/``OPENBLAS_NUM_THREADS``/``MKL_NUM_THREADS`` set by the user are kept.
"""

import os as _os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
