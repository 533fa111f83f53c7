"""Keep freed heap memory in the process between tip-in calls (glibc's ``M_TOP_PAD``).

A tip-in call allocates and frees a few MB of series (the demand samples, two 0.34 MB output
blocks of the cascade kernel per run, the metrics' temporaries). When they are freed, glibc's
``free`` gives the top of the heap back to the operating system as soon as more than its trim
threshold is free there (by default twice the largest block it has unmapped, here about 0.7 MB).
So every later call in the same process grew the heap again and took a page fault on the first
write to each new 4 KiB page: about 130 faults per T1 call, roughly a quarter of its CPU time on the
virtual machine of the benchmarks (``bench/README.md``, tip-in). ``mallopt(M_TOP_PAD, 4 MiB)``
makes glibc keep 4 MiB more than it needs at the top of the heap, when it grows it and when it
trims it, so those pages stay mapped from one call to the next.

Setting any ``mallopt`` parameter also freezes glibc's otherwise adaptive mmap threshold at the value
earlier frees in the process happened to leave (128 kB at the least), and a block above it is mapped
afresh, and faulted in, on every call. The threshold is therefore set as well, to
:data:`MMAP_THRESHOLD`, so that the series of a call always come from the heap, whatever the process
did before its first call.

It changes how much memory the process keeps (at most :data:`TOP_PAD` more), never a result. A
process's first call still faults its pages in. Nothing is changed on a C library without
``mallopt`` (not glibc), or when the user set glibc's own ``MALLOC_TOP_PAD_`` or
``GLIBC_TUNABLES``, which then stay in charge.
"""

from __future__ import annotations

import ctypes
import os

M_TOP_PAD = -2
"""glibc's ``mallopt`` parameter number of the top pad (``<malloc.h>``). [-]"""

TOP_PAD = 4 * 1024 * 1024
"""Bytes kept at the top of the heap beyond what is in use. [B]"""

M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter number of the mmap threshold (``<malloc.h>``). [-]"""

MMAP_THRESHOLD = 16 * 1024 * 1024
"""Blocks up to this size come from the heap, larger ones are mapped on their own. [B]"""

_done: list[bool] = []


def keep_freed_heap() -> bool:
    """Set glibc's top pad to :data:`TOP_PAD` and its mmap threshold to :data:`MMAP_THRESHOLD` once per process.

    Returns
    -------
    bool
        True if ``mallopt`` was called now and accepted both values; False if it was done before,
        the C library has no ``mallopt``, or the environment configures glibc's allocator. [-]
    """
    if _done:
        return False
    _done.append(True)
    if "MALLOC_TOP_PAD_" in os.environ or "GLIBC_TUNABLES" in os.environ:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return mallopt(M_TOP_PAD, TOP_PAD) == 1 and mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
