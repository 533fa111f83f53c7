"""The command line starts numpy's BLAS (OpenBLAS) with one thread.

OpenBLAS starts a pool of worker threads, one per core, when numpy is imported. On the 2-core test
machine that costs ~60 ms of CPU per process (``import numpy``: 0.142 against 0.084 s of CPU,
median of 10 interleaved runs; a whole ``drivenvh rattle bench/r1.yaml``: 0.521 against 0.458 s),
more than the R1 kernel run itself. drivenvh's matrices are small (tens to a few hundred
coordinates): its linear analyses already run on one BLAS thread (:mod:`drivenvh.analysis.blas`),
and sweeps run cases in parallel instead. So, unless the environment gives OpenBLAS a thread count
(``OPENBLAS_NUM_THREADS``, ``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS``), the CLI sets
``OPENBLAS_NUM_THREADS=1`` before numpy is imported; the processes it starts (sweep workers)
inherit it. This module is imported by :mod:`drivenvh.cli` before anything that imports numpy;
the Python API (``import drivenvh``) is not affected.
"""

from __future__ import annotations

import os
import sys

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""Environment variables OpenBLAS reads its thread count from, in its order of precedence."""


def one_blas_thread() -> bool:
    """Set ``OPENBLAS_NUM_THREADS=1`` unless a thread count is configured or numpy is loaded already.

    Returns True if it set the variable, False otherwise.
    """
    if any(name in os.environ for name in THREAD_VARIABLES) or "numpy" in sys.modules:
        return False
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    return True


one_blas_thread()
