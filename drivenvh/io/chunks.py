"""Deflate the chunks of a result file's large datasets in worker threads, ahead of the writer.

A map's result file holds tens of MB of series (``rattle --rpm 700:6000:27``: 416 datasets, 87 MB,
about 7000 chunks), and HDF5 applies a dataset's filters (shuffle, then deflate) in the thread that
writes it, one chunk after the other while it holds the GIL: 1.8 s of CPU for that file. Here the
chunks are shuffled (numpy) and deflated (:func:`zlib.compress`; both release the GIL) by worker
threads, one dataset per task in file order, while the calling thread creates the datasets and
stores each dataset's finished chunks with ``write_direct_chunk``. The datasets are declared with
the same filters (``shuffle`` + ``gzip`` at the same level) and the chunk shape h5py would choose,
so any HDF5 reader decodes them exactly as before; the values read back are identical.
"""

from __future__ import annotations

import itertools
import math
import threading
import zlib
from collections.abc import Sequence

import numpy as np

PARALLEL_ABOVE = 4e6
"""Bytes of compressible data from which a result file's chunks are deflated in worker threads
(below it, starting the threads costs more than it saves). [B]"""


def chunk_shape(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """The chunk shape h5py picks for a compressed dataset of this shape (``chunks=None``).

    Parameters
    ----------
    shape : tuple of int
        Dataset shape. [-]
    itemsize : int
        Bytes per element. [B]

    Returns
    -------
    tuple of int
        Chunk shape. [-]
    """
    from h5py._hl.filters import guess_chunk

    return tuple(int(c) for c in guess_chunk(shape, None, itemsize))


def pack_chunks(data: np.ndarray, chunks: tuple[int, ...], level: int) -> list[tuple[tuple[int, ...], bytes]]:
    """Every chunk of ``data`` as HDF5's shuffle + deflate filters would store it.

    Parameters
    ----------
    data : ndarray
        C-contiguous array of a fixed-size numeric dtype in native byte order. [any]
    chunks : tuple of int
        Chunk shape (:func:`chunk_shape`). [-]
    level : int
        Deflate level. [-]

    Returns
    -------
    list of (tuple of int, bytes)
        Per chunk, in row-major chunk order: its offset (element index of its first corner) and
        its filtered bytes. Edge chunks are zero-padded to the full chunk shape, as HDF5 stores
        them.
    """
    nd = data.ndim
    grid = [-(-n // c) for n, c in zip(data.shape, chunks, strict=True)]
    full = tuple(g * c for g, c in zip(grid, chunks, strict=True))
    if full != data.shape:
        buf = np.zeros(full, dtype=data.dtype)
        buf[tuple(slice(0, n) for n in data.shape)] = data
    else:
        buf = data
    # (g0, c0, g1, c1, ...) -> (g0, g1, ..., c0, c1, ...): one row of elements per chunk
    split = buf.reshape([x for g, c in zip(grid, chunks, strict=True) for x in (g, c)])
    order = [*range(0, 2 * nd, 2), *range(1, 2 * nd, 2)]
    n_chunks, per_chunk = math.prod(grid), math.prod(chunks)
    rows = np.ascontiguousarray(split.transpose(order)).reshape(n_chunks, per_chunk)
    size = data.dtype.itemsize
    if size > 1:
        # HDF5's shuffle filter: byte 0 of every element of the chunk, then byte 1, ...
        rows = np.ascontiguousarray(rows.view(np.uint8).reshape(n_chunks, per_chunk, size).transpose(0, 2, 1))
    corners = itertools.product(*(range(0, g * c, c) for g, c in zip(grid, chunks, strict=True)))
    return [(corner, zlib.compress(rows[k], level)) for k, corner in enumerate(corners)]


class ChunkPacker:
    """:func:`pack_chunks` of several arrays in daemon worker threads, taken in the given order.

    Parameters
    ----------
    arrays : sequence of (str, ndarray, tuple of int)
        Key, data and chunk shape of every array to pack. [-]
    level : int
        Deflate level. [-]
    workers : int
        Worker threads. [-]
    """

    def __init__(self, arrays: Sequence[tuple[str, np.ndarray, tuple[int, ...]]], level: int, workers: int) -> None:
        self._todo = list(arrays)
        self._level = level
        self._next = 0
        self._lock = threading.Lock()
        self._index = {key: i for i, (key, _, _) in enumerate(self._todo)}
        self._done: dict[str, threading.Event] = {key: threading.Event() for key, _, _ in self._todo}
        self._packed: dict[str, list[tuple[tuple[int, ...], bytes]]] = {}
        self._failed: dict[str, BaseException] = {}
        self._stop = False
        self._threads = [threading.Thread(target=self._work, name=f"drivenvh-deflate-{i}", daemon=True)
                         for i in range(max(1, workers))]
        for thread in self._threads:
            thread.start()

    def __contains__(self, key: object) -> bool:
        return key in self._done

    def _work(self) -> None:
        while True:
            with self._lock:
                if self._stop or self._next >= len(self._todo):
                    return
                key, data, chunks = self._todo[self._next]
                self._next += 1
            try:
                self._packed[key] = pack_chunks(data, chunks, self._level)
            except BaseException as exc:  # noqa: BLE001 - re-raised by take() in the writing thread
                self._failed[key] = exc
            finally:
                self._done[key].set()

    def layout(self, key: str) -> tuple[tuple[int, ...], np.dtype, tuple[int, ...]]:
        """Shape, dtype and chunk shape of the array ``key``.

        Parameters
        ----------
        key : str
            Key given to the constructor. [-]

        Returns
        -------
        tuple
            ``(shape, dtype, chunks)``. [-]
        """
        _, data, chunks = self._todo[self._index[key]]
        return data.shape, data.dtype, chunks

    def take(self, key: str) -> list[tuple[tuple[int, ...], bytes]]:
        """The packed chunks of ``key``, once a worker has them (removed from the packer).

        Parameters
        ----------
        key : str
            Key given to the constructor. [-]

        Returns
        -------
        list of (tuple of int, bytes)
            As :func:`pack_chunks`.
        """
        self._done[key].wait()
        if key in self._failed:
            raise self._failed.pop(key)
        return self._packed.pop(key)

    def close(self) -> None:
        """Start no further array and wait for the ones being packed."""
        with self._lock:
            self._stop = True
        for thread in self._threads:
            thread.join()
