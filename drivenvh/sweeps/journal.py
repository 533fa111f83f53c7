"""The append-only journal of finished cases that ``--resume`` continues from."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from drivenvh.errors import ScenarioError

JOURNAL_FORMAT = 1


# --------------------------------------------------------------------------------------------
# journal
# --------------------------------------------------------------------------------------------
def journal_paths(output: Path) -> tuple[Path, Path]:
    """``<output>.journal`` (JSON lines) and ``<output>.journal.d/`` (per-case series, store full)."""
    return output.with_name(output.name + ".journal"), output.with_name(output.name + ".journal.d")


def record_checksum(record: dict[str, Any]) -> str:
    """First 16 hex digits of the SHA-256 of a record's JSON without its ``crc`` field."""
    body = {k: v for k, v in record.items() if k != "crc"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, allow_nan=True).encode()).hexdigest()[:16]


def _record_problem(record: Any, n_cases: int | None) -> str | None:
    """Why a parsed journal line is not a usable record (None if it is)."""
    if not isinstance(record, dict):
        return f"not a record ({type(record).__name__})"
    if record.get("crc") != record_checksum(record):
        return "checksum mismatch (edited or corrupted)"
    case = record.get("case")
    if not isinstance(case, int) or isinstance(case, bool):
        return "no integer case index"
    if n_cases is not None and not 0 <= case < n_cases:
        return f"case index {case} out of range 0..{n_cases - 1}"
    if not isinstance(record.get("success"), bool) or not isinstance(record.get("metrics"), dict) \
            or not isinstance(record.get("message", ""), str):
        return "missing success/metrics/message"
    return None


def scan_journal(path: Path, sha256: str, n_cases: int | None, problems: list[str],
                 visit: Callable[[dict[str, Any], int], None]) -> int:
    """Call ``visit(record, offset)`` for every valid record of a journal, in file order; return the
    byte length of its valid part (a torn last line is dropped).

    A complete line that is not a valid record (malformed JSON, wrong shape, checksum mismatch,
    case index out of range, a duplicate) is skipped and described in ``problems``: its case reruns.
    Only the case indices seen so far are kept (one bit per case), so a scan of any size takes
    constant memory beyond that.
    """
    seen = bytearray(n_cases) if n_cases is not None else None
    seen_set: set[int] = set()
    try:
        handle = path.open("rb")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the journal ({exc.strerror or exc})") from None
    with handle:
        header_line = handle.readline(MAX_LINE_BYTES)
        try:
            header = json.loads(header_line)
        except ValueError:
            header = {}
        if not isinstance(header, dict) or header.get("drivenvh_sweep_journal") != JOURNAL_FORMAT:
            raise ScenarioError(f"{path}: not a drivenvh sweep journal; remove it or choose another --output")
        if header.get("sha256") != sha256:
            raise ScenarioError(f"{path}: was written by a different sweep definition (sha256 "
                                f"{str(header.get('sha256'))[:12]}..., this sweep {sha256[:12]}...); remove it "
                                "to start over, or run the sweep it belongs to")
        valid = len(header_line)
        for number, line in enumerate(iter(lambda: handle.readline(MAX_LINE_BYTES), b""), start=2):
            if not line.endswith(b"\n"):
                break                      # torn write of a crash: the case reruns
            offset = valid
            valid += len(line)
            try:
                record = json.loads(line)
            except ValueError:
                record = None
                problem: str | None = "not valid JSON"
            else:
                problem = _record_problem(record, n_cases)
            if problem is None:
                case = record["case"]
                if (seen[case] if seen is not None else case in seen_set):
                    problem = f"duplicate record of case {case}"
                elif seen is not None:
                    seen[case] = 1
                else:
                    seen_set.add(case)
            if problem is not None:
                problems.append(f"{path.name} line {number}: {problem}; the case reruns")
                continue
            visit(record, offset)
    return valid


def read_journal(path: Path, sha256: str, n_cases: int | None = None,
                 problems: list[str] | None = None) -> tuple[dict[int, dict[str, Any]], int]:
    """Finished cases of a journal (case -> record) and the byte length of its valid part.

    See :func:`scan_journal` (which this collects into a dict) for what is skipped.
    """
    records: dict[int, dict[str, Any]] = {}
    valid = scan_journal(path, sha256, n_cases, problems if problems is not None else [],
                         lambda record, _offset: records.__setitem__(record["case"], record))
    return records, valid


SYNC_INTERVAL_S = 1.0
"""Longest time finished records stay in the OS cache before the journal is fsynced (a power
loss may lose the cases of that last second; a crash or kill of drivenvh loses nothing). [s]"""

MAX_LINE_BYTES = 16 * 1024 * 1024
"""Longest journal line read; a longer one is treated as corrupt. [byte]"""


class JournalLock:
    """``<journal>.lock``: a POSIX record lock held by the sweep's parent process only.

    ``fcntl.lockf`` locks belong to the process, so forked pool workers never hold them (an
    orphaned worker cannot block ``--resume``) and the kernel drops the lock when the parent
    dies, even by SIGKILL. The file records the owner's pid; a lock file left by a dead process
    is taken over with a message (``previous``).
    """

    def __init__(self, path: Path):
        self.path = path
        self.previous: str | None = None
        self.handle = path.open("a+b")
        try:
            import fcntl
        except ImportError:                       # not POSIX: the pid file alone
            fcntl = None  # type: ignore[assignment]
        if fcntl is not None:
            try:
                fcntl.lockf(self.handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                owner = self._owner()
                self.handle.close()
                raise ScenarioError(f"{path.with_suffix('')}: another drivenvh sweep{owner} is writing this "
                                    "journal") from None
        holder = self._read()
        if holder.get("pid") not in (None, os.getpid()):
            self.previous = (f"took over the journal lock of process {holder.get('pid')} on {holder.get('host')}, "
                             "which is no longer running")
        self.handle.seek(0)
        self.handle.truncate()
        self.handle.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname()}).encode())
        self.handle.flush()

    def _read(self) -> dict[str, Any]:
        try:
            self.handle.seek(0)
            data = json.loads(self.handle.read(4096) or b"{}")
        except (OSError, ValueError):
            return {}
        return data if isinstance(data, dict) else {}

    def _owner(self) -> str:
        pid = self._read().get("pid")
        return f" (process {pid})" if pid is not None else ""

    def release(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.handle.close()

    def remove(self) -> None:
        self.release()
        self.path.unlink(missing_ok=True)


class Journal:
    """Append-only record of finished cases; one writer at a time (:class:`JournalLock`).

    The finished records stay on disk: in memory the journal keeps, per case, only the byte
    offset of its line (8 bytes; -1 = not finished) and running counts, so the sweep process's
    memory does not grow with the records. :meth:`records` reads them back in case order.
    """

    def __init__(self, path: Path, series_dir: Path, sha256: str, n_cases: int, resume: bool):
        import numpy as np

        self.path = path
        self.series_dir = series_dir
        self.n_cases = n_cases
        self.offsets = np.full(n_cases, -1, dtype=np.int64)
        self.n_done = 0
        self.n_failed = 0
        self.first_success: dict[str, Any] | None = None
        self.added_elapsed = 0.0           # sum of the case times of the records added by this process [s]
        self.added_cpu = 0.0               # [s]
        self.problems: list[str] = []
        self._synced = 0.0
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists() and not resume:
            raise ScenarioError(f"{path}: a journal of an unfinished sweep exists; add --resume to continue it, "
                                "or remove it to start over")
        self.lock = JournalLock(path.with_name(path.name + ".lock"))
        if self.lock.previous:
            self.problems.append(self.lock.previous)
        try:
            if path.exists():
                valid = scan_journal(path, sha256, n_cases, self.problems, self._count)
                if self.problems[1 if self.lock.previous else 0:]:
                    valid = self._compact(sha256, n_cases)      # drop the bad lines for good
                self.handle = path.open("r+b")
                self.handle.truncate(valid)
                self.handle.seek(valid)
                self.size = valid
            else:
                self.handle = path.open("wb")  # type: ignore[assignment]
                header = {"drivenvh_sweep_journal": JOURNAL_FORMAT, "sha256": sha256, "n_cases": n_cases}
                data = (json.dumps(header) + "\n").encode()
                self.handle.write(data)
                self.size = len(data)
                self._sync()
        except BaseException:
            self.lock.release()
            raise

    def _count(self, record: dict[str, Any], offset: int) -> None:
        """Take one finished record into the offsets and counts."""
        self.offsets[record["case"]] = offset
        self.n_done += 1
        if not record["success"]:
            self.n_failed += 1
        elif self.first_success is None:
            self.first_success = record

    def _compact(self, sha256: str, n_cases: int) -> int:
        """Rewrite the journal with only its valid records, in case order (atomically); return its length."""
        header = {"drivenvh_sweep_journal": JOURNAL_FORMAT, "sha256": sha256, "n_cases": n_cases}
        data = (json.dumps(header) + "\n").encode()
        tmp = self.path.with_name(self.path.name + ".tmp")
        size = len(data)
        with self.path.open("rb") as src, tmp.open("wb") as handle:
            handle.write(data)
            for case in range(n_cases):
                offset = int(self.offsets[case])
                if offset < 0:
                    continue
                src.seek(offset)
                line = src.readline(MAX_LINE_BYTES)
                self.offsets[case] = size
                handle.write(line)
                size += len(line)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, self.path)
        return size

    def _sync(self, force: bool = True) -> None:
        """Hand the lines to the OS (they then survive a crash of this process); fsync them to the
        disk (surviving a crash of the machine) if forced or SYNC_INTERVAL_S has passed."""
        import time

        self.handle.flush()
        now = time.monotonic()
        if force or now - self._synced >= SYNC_INTERVAL_S:
            os.fsync(self.handle.fileno())
            self._synced = now

    def add(self, records: list[dict[str, Any]]) -> None:
        """Write finished cases (their series first, then the journal lines), then flush (fsync at
        most every SYNC_INTERVAL_S: one per batch cost about 0.3 ms per case)."""
        for record in records:
            datasets = record.pop("datasets", None)
            if datasets:
                self._write_series(record["case"], datasets)
                record["series"] = True
            record["crc"] = record_checksum(record)
            line = (json.dumps(record, allow_nan=True) + "\n").encode()
            self.handle.write(line)
            self._count(record, self.size)
            self.size += len(line)
            self.added_elapsed += float(record.get("elapsed", 0.0))
            self.added_cpu += float(record.get("cpu", 0.0))
        self._sync(force=False)

    def done(self, case: int) -> bool:
        """True if case ``case`` is finished (its record is in the journal). [-]"""
        return bool(self.offsets[case] >= 0)

    def records(self) -> Iterator[dict[str, Any]]:
        """The finished records in case order, read back from the journal file one at a time."""
        self.handle.flush()
        with self.path.open("rb") as src:
            for case in range(self.n_cases):
                offset = int(self.offsets[case])
                if offset < 0:
                    continue
                src.seek(offset)
                yield json.loads(src.readline(MAX_LINE_BYTES))

    def _write_series(self, case: int, datasets: dict[str, Any]) -> None:
        from drivenvh.io.hdf5 import atomic_h5, write_dataset

        self.series_dir.mkdir(exist_ok=True)
        with atomic_h5(self.series_dir / f"case_{case:06d}.h5") as handle:
            for name, dataset in datasets.items():
                write_dataset(handle, name, dataset)

    def close(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self._sync()
        with contextlib.suppress(OSError, ValueError):
            self.handle.close()
        self.lock.release()

    def remove(self) -> None:
        self.close()
        self.path.unlink(missing_ok=True)
        self.lock.path.unlink(missing_ok=True)
        if self.series_dir.exists():
            for item in self.series_dir.iterdir():
                item.unlink()
            self.series_dir.rmdir()
