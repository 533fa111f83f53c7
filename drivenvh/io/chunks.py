"""Deflate the chunks of a result file's large datasets in worker threads, ahead of the writer.

A map's result file holds tens of MB of series (``rattle --rpm 700:6000:27``: 416 datasets, 87 MB,
about 7000 chunks), and HDF5 applies a dataset's filters (shuffle, then deflate) in the thread that
writes it, one chunk after the other while it holds the GIL: 1.8 s of CPU for that file. Here the
chunks are shuffled (numpy) and deflated (:func:`zlib.compress`; both release the GIL) by worker
threads, one dataset per task in file order, while the calling thread creates the datasets and
stores each dataset's finished chunks with ``write_direct_chunk``. The datasets are declared with
the same filters (``shuffle`` + ``gzip`` at the same level) and the chunk shape h5py would choose,
so any HDF5 reader decodes them exactly as before; the values read back are identical.

A :class:`ChunkPacker` may also take arrays while a run is still going (``more=True``; see
:class:`drivenvh.io.early_file.SeriesPacker`), and packs an array equal to one given before only once.
"""

from __future__ import annotations

import itertools
import math
import threading
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

PARALLEL_ABOVE = 4e6
"""Bytes of compressible data from which a result file's chunks are deflated in worker threads
(below it, starting the threads costs more than it saves). [B]"""


DEFLATE_PAYS_BELOW = 0.7
"""Stored / raw bytes of a dataset's first chunk, shuffled and deflated, above which the dataset is
stored without filters: deflate would save too little for its CPU time. (A map's relative mesh
velocities, noise-like, deflate to 0.78: 0.29 s of CPU to save 3.5 of 44 MB.) [-]"""


def cores() -> int:
    """Cores this process may use. [-]"""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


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


def pack_chunks(data: np.ndarray, chunks: tuple[int, ...], level: int, pays_below: float | None = None
                ) -> list[tuple[tuple[int, ...], bytes]] | None:
    """Every chunk of ``data`` as HDF5's shuffle + deflate filters would store it; None when the
    first chunk deflates to more than ``pays_below`` of its bytes.

    Parameters
    ----------
    data : ndarray
        C-contiguous array of a fixed-size numeric dtype in native byte order. [any]
    chunks : tuple of int
        Chunk shape (:func:`chunk_shape`). [-]
    level : int
        Deflate level. [-]
    pays_below : float, optional
        Largest stored / raw size of the first chunk for which the chunks are returned (default
        None: always). [-]

    Returns
    -------
    list of (tuple of int, bytes) or None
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
    corners = list(itertools.product(*(range(0, g * c, c) for g, c in zip(grid, chunks, strict=True))))
    first = zlib.compress(rows[0], level)
    if pays_below is not None and len(first) > pays_below * rows[0].nbytes:
        return None
    return [(corners[0], first), *((corner, zlib.compress(rows[k], level)) for k, corner in enumerate(corners)
                                   if k > 0)]


def deflate_pays(data: np.ndarray, chunks: tuple[int, ...], level: int) -> bool:
    """Whether the first chunk of ``data``, shuffled and deflated, keeps at most
    :data:`DEFLATE_PAYS_BELOW` of its bytes (the rule :class:`ChunkPacker` applies).

    Parameters
    ----------
    data : ndarray
        Array of a fixed-size numeric dtype in native byte order. [any]
    chunks : tuple of int
        Chunk shape (:func:`chunk_shape`). [-]
    level : int
        Deflate level. [-]
    """
    first = np.ascontiguousarray(data[tuple(slice(0, c) for c in chunks)])
    return pack_chunks(first, chunks, level, DEFLATE_PAYS_BELOW) is not None


class ChunkPacker:
    """:func:`pack_chunks` of several arrays in daemon worker threads, taken in the order given.

    Arrays may be given at construction and, with ``more=True``, later with :meth:`add` (from any
    thread) until :meth:`close`; the workers then wait for further arrays instead of ending when
    the queue runs dry. An array whose bytes, shape, dtype and chunk shape equal those of an array
    given before (a map's time axes: the same output times at every speed) is not packed again:
    it gets the same chunks, which are the bytes packing it would give.

    Parameters
    ----------
    arrays : sequence of (str, ndarray, tuple of int)
        Key, data and chunk shape of every array to pack. [-]
    level : int
        Deflate level. [-]
    workers : int
        Worker threads. [-]
    more : bool, optional
        Accept further arrays with :meth:`add` (default False). [-]
    """

    def __init__(self, arrays: Sequence[tuple[str, np.ndarray, tuple[int, ...]]], level: int, workers: int,
                 more: bool = False) -> None:
        self._todo: list[tuple[str, np.ndarray, tuple[int, ...]]] = []
        self._level = level
        self._next = 0
        self._ready = threading.Condition()
        self._layout: dict[str, tuple[tuple[int, ...], np.dtype, tuple[int, ...]]] = {}
        self._done: dict[str, threading.Event] = {}
        self._packed: dict[str, list[tuple[tuple[int, ...], bytes]] | None] = {}
        self._failed: dict[str, BaseException] = {}
        self._source: dict[str, str] = {}          # key -> key of the array whose chunks it takes
        self._takers: dict[str, int] = {}          # key packed -> takes still to come
        self._last: dict[tuple[Any, ...], tuple[str, np.ndarray]] = {}   # layout -> latest array packed
        self._more = more
        self._stop = False
        self.add(arrays)
        self._threads = [threading.Thread(target=self._work, name=f"drivenvh-deflate-{i}", daemon=True)
                         for i in range(max(1, workers))]
        for thread in self._threads:
            thread.start()

    def __contains__(self, key: object) -> bool:
        return key in self._done

    def add(self, arrays: Sequence[tuple[str, np.ndarray, tuple[int, ...]]]) -> None:
        """Queue further arrays (keys not given before; ``more=True``, or at construction).

        Parameters
        ----------
        arrays : sequence of (str, ndarray, tuple of int)
            As the constructor's. [-]
        """
        with self._ready:
            for key, data, chunks in arrays:
                self._layout[key] = (data.shape, data.dtype, chunks)
                layout = (data.shape, data.dtype.str, chunks)
                same = self._last.get(layout)
                if same is not None and _same_bytes(same[1], data):
                    self._source[key] = same[0]
                    self._done[key] = self._done[same[0]]
                    self._takers[same[0]] += 1
                    continue
                if same is not None and self._takers[same[0]] == 0:
                    self._packed.pop(same[0], None)      # taken by all, and no later array takes it
                self._last[layout] = (key, data)
                self._source[key] = key
                self._done[key] = threading.Event()
                self._takers[key] = 1
                self._todo.append((key, data, chunks))
            self._ready.notify_all()

    def _work(self) -> None:
        while True:
            with self._ready:
                while not self._stop and self._next >= len(self._todo) and self._more:
                    self._ready.wait()
                if self._stop or self._next >= len(self._todo):
                    return
                key, data, chunks = self._todo[self._next]
                self._todo[self._next] = (key, _EMPTY, chunks)    # the array is not kept once packed
                self._next += 1
            try:
                self._packed[key] = pack_chunks(data, chunks, self._level, DEFLATE_PAYS_BELOW)
            except BaseException as exc:  # noqa: BLE001 - re-raised by take() in the writing thread
                self._failed[key] = exc
            finally:
                self._done[key].set()

    def layout(self, key: str) -> tuple[tuple[int, ...], np.dtype, tuple[int, ...]]:
        """Shape, dtype and chunk shape of the array ``key``.

        Parameters
        ----------
        key : str
            Key given to the constructor or to :meth:`add`. [-]

        Returns
        -------
        tuple
            ``(shape, dtype, chunks)``. [-]
        """
        return self._layout[key]

    def take(self, key: str) -> list[tuple[tuple[int, ...], bytes]] | None:
        """The packed chunks of ``key``, once a worker has them (each key taken once); None where
        deflate does not pay (:data:`DEFLATE_PAYS_BELOW`): the array is to be stored unfiltered.

        Parameters
        ----------
        key : str
            Key given to the constructor or to :meth:`add`. [-]

        Returns
        -------
        list of (tuple of int, bytes) or None
            As :func:`pack_chunks`.
        """
        source = self._source[key]
        self._done[key].wait()
        with self._ready:
            if source in self._failed:
                raise self._failed[source]
            self._takers[source] -= 1
            if self._takers[source] == 0 and not self._may_match(source):
                return self._packed.pop(source)
            return self._packed[source]

    def _may_match(self, key: str) -> bool:
        """Whether an array given later may take the chunks of ``key`` (it is the latest array of
        its layout and further arrays are accepted); the caller holds the lock."""
        shape, dtype, chunks = self._layout[key]
        latest = self._last.get((shape, dtype.str, chunks))
        return self._more and not self._stop and latest is not None and latest[0] == key

    def close(self) -> None:
        """Start no further array and wait for the ones being packed; a :meth:`take` of an array
        not packed then raises RuntimeError instead of waiting."""
        with self._ready:
            self._stop = True
            self._ready.notify_all()
        for thread in self._threads:
            thread.join()
        with self._ready:
            for key, done in self._done.items():
                if not done.is_set() and self._source[key] == key:
                    self._failed[key] = RuntimeError("chunk packing stopped before this array")
                    done.set()


_EMPTY = np.zeros(0)


def _same_bytes(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two C-contiguous arrays of one shape and dtype hold the same bytes (-0.0 is not 0.0)."""
    return bool(np.array_equal(a.reshape(-1).view(np.uint8), b.reshape(-1).view(np.uint8)))
