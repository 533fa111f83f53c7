"""Checks on output paths before a run starts: never onto an input, never two outputs on one file,
an existing result replaced only by a result of the same command (or ``--force``), writable.

Every problem raises :class:`~drivenvh.errors.ScenarioError` with one line naming the file, so the
CLI exits 2 before any simulation time is spent.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from drivenvh.errors import ScenarioError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _result_command(path: Path) -> str | None:
    """The ``command`` attribute of a drivenvh result file, or None for any other file."""
    try:
        with path.open("rb") as handle:
            if handle.read(len(HDF5_SIGNATURE)) != HDF5_SIGNATURE:
                return None
        import h5py

        with h5py.File(path, "r") as handle:
            command = handle.attrs.get("command")
            if "drivenvh_version" not in handle.attrs:
                return None
    except (OSError, ValueError):
        return None
    if isinstance(command, bytes):
        command = command.decode(errors="replace")
    return command if isinstance(command, str) else None


def check_outputs(outputs: dict[str, Path | None], inputs: Iterable[Path], *, command: str,
                  results: Iterable[str] = (), force: bool = False) -> None:
    """Refuse output paths that would clobber something, before the run starts.

    Parameters
    ----------
    outputs : dict
        Option name (``"-o"``, ``"--csv"``) -> path (None: not written).
    inputs : iterable of Path
        Files the run reads (scenario, ``extends`` chain, sweep file, data files).
    command : str
        The command; an existing result file of the same command may be replaced.
    results : iterable of str
        Which of ``outputs`` are HDF5 result files (the others, e.g. CSV, are plain exports).
    force : bool
        Replace an existing result file of another command (or any other file) anyway.

    Raises
    ------
    ScenarioError
        One line naming the option and file.
    """
    inputs = [Path(p) for p in inputs]
    results = set(results)
    given = [(name, Path(path)) for name, path in outputs.items() if path is not None]
    for i, (name, path) in enumerate(given):
        for other_name, other in given[:i]:
            if _same(path, other):
                raise ScenarioError(f"{name} {path}: the same file as {other_name} {other}; give them different "
                                    "names")
        for source in inputs:
            if _same(path, source):
                raise ScenarioError(f"{name} {path}: is an input of this run; choose another output file")
        if path.is_dir():
            raise ScenarioError(f"{name} {path}: is a directory, expected a file name")
        if path.exists() and name in results and not force:
            found = _result_command(path)
            if found != command:
                what = f"a `{found}` result file" if found else "not a drivenvh result file"
                raise ScenarioError(f"{name} {path}: exists and is {what}; only a `{command}` result is replaced "
                                    "(add --force to replace it anyway)")
        _check_writable(name, path)


def _check_writable(name: str, path: Path) -> None:
    parent = path.parent
    existing = parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ScenarioError(f"{name} {path}: cannot create folder {parent}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        where = path if path.exists() else existing
        raise ScenarioError(f"{name} {path}: cannot write here: permission denied on {where}")
