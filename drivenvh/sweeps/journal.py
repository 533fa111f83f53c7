"""The append-only journal of finished cases that ``--resume`` continues from."""

from __future__ import annotations

import contextlib
import json
import os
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


def read_journal(path: Path, sha256: str) -> tuple[dict[int, dict[str, Any]], int]:
    """Finished cases of a journal and the byte length of its valid part (a torn last line is dropped)."""
    records: dict[int, dict[str, Any]] = {}
    valid = 0
    with path.open("rb") as handle:
        header_line = handle.readline()
        try:
            header = json.loads(header_line)
        except ValueError:
            header = {}
        if header.get("drivenvh_sweep_journal") != JOURNAL_FORMAT:
            raise ScenarioError(f"{path}: not a drivenvh sweep journal; remove it or choose another --output")
        if header.get("sha256") != sha256:
            raise ScenarioError(f"{path}: was written by a different sweep definition (sha256 "
                                f"{str(header.get('sha256'))[:12]}..., this sweep {sha256[:12]}...); remove it "
                                "to start over, or run the sweep it belongs to")
        valid = len(header_line)
        for line in handle:
            if not line.endswith(b"\n"):
                break                      # torn write of a crash: the case reruns
            try:
                record = json.loads(line)
            except ValueError:
                break
            records[int(record["case"])] = record
            valid += len(line)
    return records, valid


class Journal:
    """Append-only record of finished cases; one writer at a time (flock)."""

    def __init__(self, path: Path, series_dir: Path, sha256: str, n_cases: int, resume: bool):
        self.path = path
        self.series_dir = series_dir
        self.records: dict[int, dict[str, Any]] = {}
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists() and not resume:
            raise ScenarioError(f"{path}: a journal of an unfinished sweep exists; add --resume to continue it, "
                                "or remove it to start over")
        if path.exists():
            self.records, valid = read_journal(path, sha256)
            self.handle = path.open("r+b")
            self.handle.truncate(valid)
            self.handle.seek(valid)
        else:
            self.handle = path.open("wb")
            header = {"drivenvh_sweep_journal": JOURNAL_FORMAT, "sha256": sha256, "n_cases": n_cases}
            self.handle.write((json.dumps(header) + "\n").encode())
            self._sync()
        try:
            import fcntl

            fcntl.flock(self.handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:   # not POSIX: no lock
            pass
        except OSError:
            self.handle.close()
            raise ScenarioError(f"{path}: another drivenvh sweep is writing this journal") from None

    def _sync(self) -> None:
        self.handle.flush()
        os.fsync(self.handle.fileno())

    def add(self, records: list[dict[str, Any]]) -> None:
        """Write finished cases (their series first, then the journal lines), then fsync."""
        for record in records:
            datasets = record.pop("datasets", None)
            if datasets:
                self._write_series(record["case"], datasets)
                record["series"] = True
            self.handle.write((json.dumps(record, allow_nan=True) + "\n").encode())
            self.records[record["case"]] = record
        self._sync()

    def _write_series(self, case: int, datasets: dict[str, Any]) -> None:
        from drivenvh.io.hdf5 import atomic_h5, write_dataset

        self.series_dir.mkdir(exist_ok=True)
        with atomic_h5(self.series_dir / f"case_{case:06d}.h5") as handle:
            for name, dataset in datasets.items():
                write_dataset(handle, name, dataset)

    def close(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.handle.close()

    def remove(self) -> None:
        self.close()
        self.path.unlink(missing_ok=True)
        if self.series_dir.exists():
            for item in self.series_dir.iterdir():
                item.unlink()
            self.series_dir.rmdir()
