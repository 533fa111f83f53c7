"""One BLAS thread for the small dense problems of the linear analyses.

The matrices of a network's linear analysis are small (tens to a few hundred coordinates).
Multi-threaded BLAS gains nothing on them and, on a machine whose cores are busy, loses a lot: an
OpenBLAS worker thread that waits for a core makes every call of an eigen-solve wait with it (a
50-body ``modes`` run measured 4-5x slower in wall time with two BLAS threads than with one on a
loaded two-core machine, bench/bench_modes.py).  :func:`single_threaded_blas` limits every BLAS
library loaded in the process (numpy's and scipy's) to one thread for the ``with`` block and
restores the previous limits afterwards.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


@functools.lru_cache(maxsize=1)
def _controller() -> Any:
    import scipy.linalg  # noqa: F401  (its BLAS must be loaded before the libraries are listed)
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Context manager: numpy's and scipy's BLAS on one thread inside the block.

    Yields
    ------
    None
        Nothing; the limit holds until the block ends (also on an exception).
    """
    with _controller().limit(limits=1, user_api="blas"):
        yield
