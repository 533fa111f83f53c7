"""A result file written while its run still goes: a map's series deflated, and stored, as its speeds finish.

A map's result file is mostly its speeds' series (``rattle --rpm 700:6000:27``: 416 datasets, 87 MB
raw). :class:`SeriesPacker` takes each speed's series as its main run ends and has their chunks
shuffled and deflated by worker threads (:mod:`drivenvh.io.chunks`) while the other speeds run;
given the result file's path it also opens the file under its temporary name
(:func:`drivenvh.io.hdf5.atomic_h5`'s) and one more thread stores the datasets, and each finished
speed's metrics in ``/summary``, as they are ready. :func:`drivenvh.io.hdf5.write_result` then
takes the open file, adds what is left and renames it; the file holds exactly what it holds when
written after the run. A file nobody takes (Ctrl-C, a failure) is removed by :meth:`SeriesPacker.close`.

h5py is imported only once there is something to deflate (not on a command's start-up path).
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drivenvh.io.chunks import ChunkPacker, cores
from drivenvh.results import Dataset, Metric, RunResult

if TYPE_CHECKING:
    import h5py

    from drivenvh.io.dims import DimensionPlan
    from drivenvh.io.hdf5 import _Layouts


class SeriesPacker:
    """Filters the chunks of a run's large datasets while the run is still going (a map's speeds
    hand theirs over as each finishes), so that the file's deflate overlaps the simulation; given
    the result file's ``path``, it also stores them, and the metrics handed over, in the file
    (under its temporary name) as they are ready.

    A runner calls :meth:`offer` (and :meth:`offer_metrics`) from any thread with the datasets
    (metrics) it will return; :func:`drivenvh.io.hdf5.write_result` then takes the file, or stores
    the chunks, of every dataset of the result that is one of the offered objects (``is``), if
    the file is deflated at all, and writes the rest itself. The stored bytes are those
    ``write_result`` writes without it. Nothing is deflated or written until the offered
    compressible arrays reach :data:`drivenvh.io.hdf5.COMPRESS_FILES_ABOVE` bytes (below, the
    file may stay uncompressed), nor with fewer than two cores. :meth:`close` ends the worker
    threads and removes a file ``write_result`` did not take.

    Parameters
    ----------
    path : path, optional
        The result file (default None: chunks only, nothing written before ``write_result``). [-]
    command : str, optional
        Command group the datasets are stored in (with ``path``). [-]
    """

    def __init__(self, path: str | os.PathLike[str] | None = None, command: str = "") -> None:
        self._lock = threading.Lock()
        self._offered: dict[str, Dataset | None] = {}
        self._waiting: list[tuple[str, np.ndarray, tuple[int, ...]]] = []
        self._bytes = 0
        self._packer: ChunkPacker | None = None
        self._closed = cores() < 2
        self._file = _EarlyFile(Path(path), command) if path is not None and command else None
        self._queue: list[tuple[str, Any]] = []       # datasets and metrics the file is to store, in order
        self._spent = False

    def offer(self, datasets: dict[str, Dataset]) -> None:
        """Start filtering the chunks of ``datasets`` (path in the command group -> Dataset).

        Parameters
        ----------
        datasets : dict of str to Dataset
            Datasets the run will return, the same objects. [-]
        """
        from drivenvh.io import hdf5

        if self._closed:
            return
        with self._lock:
            again = [name for name in datasets if name in self._offered]
        for name in again:                  # a path offered twice: neither object is used
            self._offered[name] = None
        datasets = {name: d for name, d in datasets.items() if name not in again}
        todo = hdf5._packable(datasets)
        with self._lock:
            if self._closed:
                return
            self._offered.update(datasets)
            self._bytes += sum(hdf5._compressed_bytes(np.asarray(d.data)) for d in datasets.values())
            self._queue += [("dataset", item) for item in datasets.items()]
            if self._packer is not None:
                self._packer.add(todo)
            else:
                self._waiting += todo
                if self._bytes < hdf5.COMPRESS_FILES_ABOVE:
                    return
                self._packer = ChunkPacker(self._waiting, hdf5.GZIP_LEVEL, cores(), more=True)
                self._waiting = []
            self._flush()

    def offer_metrics(self, metrics: dict[str, Metric], group: str | None = None) -> None:
        """Store ``metrics`` in the file's ``/summary`` once it is open; with ``group``, whose
        datasets have all been offered, also attach that group's dimension scales.

        Parameters
        ----------
        metrics : dict of str to Metric
            Metrics the run will return, the same objects. [-]
        group : str, optional
            Group (path in the command group) the run will return no further dataset in. [-]
        """
        with self._lock:
            if self._closed or self._file is None:
                return
            self._queue.append(("metrics", dict(metrics)))
            if group is not None:
                self._queue.append(("group", group))
            if self._packer is not None:
                self._flush()

    def _flush(self) -> None:
        """Hand the queue to the file's thread (the caller holds the lock, the packer runs)."""
        queue, self._queue = self._queue, []
        if self._file is not None and self._packer is not None:
            self._file.store(queue, self._packer, lambda name, d: self._offered.get(name) is d)

    def has(self, name: str, dataset: Dataset) -> bool:
        """Whether the chunks of ``dataset``, stored under ``name``, are being filtered here.

        Parameters
        ----------
        name : str
            Path in the command group. [-]
        dataset : Dataset
            The dataset of the result being written. [-]
        """
        return self._packer is not None and self._offered.get(name) is dataset and name in self._packer

    @property
    def packer(self) -> ChunkPacker | None:
        """The worker threads, once deflating started. [-]"""
        return self._packer

    def take_file(self, path: str | os.PathLike[str], result: RunResult, plan: DimensionPlan) -> _EarlyFile | None:
        """The open file holding what of ``result`` was stored so far (the caller finishes it), or
        None: no file, another path, or one the result cannot use (then removed).

        Parameters
        ----------
        path : path
            Result file being written. [-]
        result : RunResult
            The result being written. [-]
        plan : DimensionPlan
            The result's dimensions (:func:`drivenvh.io.dims.plan_dimensions`). [-]
        """
        with self._lock:
            early, self._file = self._file, None
        if early is None:
            return None
        if Path(path) != early.path or not early.settle(result, plan):
            early.discard()
            self._spent = early.started
            return None
        return early

    @property
    def spent(self) -> bool:
        """Whether a file :meth:`take_file` could not hand on took chunks of the packer: they are
        then to be packed again. [-]"""
        return self._spent

    def close(self) -> None:
        """Accept nothing more, start no further array, wait for the ones being packed and remove
        the file :meth:`take_file` did not hand on."""
        with self._lock:
            self._closed = True
            packer, self._packer = self._packer, None
            self._waiting = []
            early, self._file = self._file, None
        if early is not None:
            early.stop()
        if packer is not None:
            packer.close()
        if early is not None:
            early.discard()


class _EarlyFile:
    """A result file under its temporary name (:func:`drivenvh.io.hdf5.atomic_h5`'s), whose datasets
    and summary metrics one writer thread stores while the run goes: each dataset with its chunks
    from a :class:`ChunkPacker`, in the order given, as :func:`drivenvh.io.hdf5.write_dataset`
    stores them in ``write_result``."""

    def __init__(self, path: Path, command: str) -> None:
        self.path = path
        self._command = command
        self._tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        self._ready = threading.Condition()
        self._todo: list[tuple[str, Any, ChunkPacker, Callable[[str, Dataset], bool]]] = []
        self._stop = False
        self._drain = False
        self._failed: BaseException | None = None
        self.handle: h5py.File | None = None
        self.group: h5py.Group | None = None
        self.layouts: _Layouts | None = None
        self.written: dict[str, Dataset] = {}
        self.metrics: dict[str, Metric] = {}
        self.scaled: dict[str, DimensionPlan] = {}        # group -> the dimensions attached in it
        self._thread: threading.Thread | None = None

    def store(self, items: list[tuple[str, Any]], packer: ChunkPacker, current: Callable[[str, Dataset], bool]) -> None:
        """Queue ``items`` (``("dataset", (name, Dataset))`` or ``("metrics", {name: Metric})``) for the
        writer thread, started at the first call; ``current(name, dataset)`` says at its turn
        whether the dataset is still the one offered under ``name``."""
        with self._ready:
            self._todo += [(kind, item, packer, current) for kind, item in items]
            self._ready.notify_all()
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name="drivenvh-file", daemon=True)
                self._thread.start()

    def _work(self) -> None:
        from drivenvh.io import hdf5

        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.handle = hdf5.h5py.File(self._tmp, "w", libver=hdf5.LIBVER)
            self.group = self.handle.create_group(self._command)
            self.layouts = hdf5._Layouts(self.group)
            while True:
                with self._ready:
                    while not self._todo and not self._stop and not self._drain:
                        self._ready.wait()
                    if self._stop or not self._todo:
                        return
                    kind, item, packer, current = self._todo.pop(0)
                if kind == "metrics":
                    summary = self.handle.require_group("summary")
                    hdf5.set_scalar_attrs(summary, hdf5.summary_items(item))
                    self.metrics.update(item)
                    continue
                if kind == "group":
                    self._attach(item)
                    continue
                name, dataset = item
                if not current(name, dataset):
                    continue
                hdf5.write_dataset(self.group, name, dataset, packer if name in packer else None, compress=True,
                                   layouts=self.layouts)
                self.written[name] = dataset
        except BaseException as exc:  # noqa: BLE001 - the file is then rewritten or the error re-raised
            self._failed = exc

    def _attach(self, group: str) -> None:
        """Attach the dimension scales of the datasets stored in ``group`` (all it will hold)."""
        from drivenvh.io.dims import attach_scales, plan_dimensions

        assert self.group is not None
        mine = {name: d for name, d in self.written.items() if name.startswith(group + "/")}
        if not mine or any(np.asarray(d.data).dtype.names for d in mine.values()):
            return
        plan = plan_dimensions({name: (np.shape(d.data), d.attrs) for name, d in mine.items()})
        attach_scales(self.group, plan)
        self.scaled[group] = plan

    @property
    def started(self) -> bool:
        """Whether the writer thread ran (it may have taken chunks from the packer). [-]"""
        return self._thread is not None

    def stop(self) -> None:
        """Store nothing further (the item being stored completes)."""
        with self._ready:
            self._stop = True
            self._ready.notify_all()

    def settle(self, result: RunResult, plan: DimensionPlan) -> bool:
        """Store what is queued and unlink any dataset that is not the object ``result`` holds under
        its name; False when the file cannot be used (a failure, an uncompressed result, a stored
        metric that is not the result's, a group whose dimension scales are attached that does not
        hold exactly the result's datasets there, or not along ``plan``'s dimensions)."""
        from drivenvh.io.dims import restrict

        from drivenvh.io import hdf5

        with self._ready:
            self._drain = True
            self._ready.notify_all()
        if self._thread is not None:
            self._thread.join()
        if self._failed is not None or self.group is None or not hdf5.compresses(result):
            return False
        if any(result.metrics.get(name) is not metric for name, metric in self.metrics.items()):
            return False
        for group, attached in self.scaled.items():
            inside = [name for name in result.datasets if name.startswith(group + "/")]
            if (sorted(inside) != sorted(n for n in self.written if n.startswith(group + "/"))
                    or any(result.datasets[n] is not self.written[n] for n in inside)
                    or restrict(plan, group) != attached):
                return False
        wrong = [name for name, d in self.written.items() if result.datasets.get(name) is not d]
        for name in wrong:
            del self.written[name]
            _unlink(self.group, name)
        if wrong and self.layouts is not None:
            self.layouts.forget_parents()
        return True

    @contextlib.contextmanager
    def finish(self) -> Iterator[h5py.File]:
        """The open file; on success closed and renamed onto the result's path, else removed."""
        assert self.handle is not None
        try:
            with self.handle:
                yield self.handle
            os.replace(self._tmp, self.path)
        finally:
            self.handle = None
            if self._tmp.exists():
                self._tmp.unlink()

    def discard(self) -> None:
        """End the writer and remove the temporary file."""
        self.stop()
        if self._thread is not None:
            self._thread.join()
        if self.handle is not None:
            with contextlib.suppress(Exception):
                self.handle.close()
            self.handle = None
        if self._tmp.exists():
            self._tmp.unlink()


def _unlink(group: h5py.Group, name: str) -> None:
    """Remove the dataset ``name`` and the groups it leaves empty (they are created again by
    whatever is stored in them later)."""
    del group[name]
    parent = name.rpartition("/")[0]
    while parent and len(group[parent]) == 0 and not len(group[parent].attrs):
        del group[parent]
        parent = parent.rpartition("/")[0]
