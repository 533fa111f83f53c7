"""The per-user cache folder of the CLI's start-up caches and their file format.

Files live in ``$XDG_CACHE_HOME/drivenvh/`` (default ``~/.cache/drivenvh/``). A file holds one
:mod:`marshal` tuple ``(interpreter key, entries)``: it is read only if it is a regular file owned
by the user and written for this interpreter, and written atomically (a temporary file renamed over
it, so a concurrent reader sees the old or the whole new file); a read-only or missing home only
costs speed. Used by :mod:`drivenvh.cli._regex_cache` and :mod:`drivenvh.cli._code_cache`.
"""

from __future__ import annotations

import contextlib
import marshal
import os
import stat
from pathlib import Path
from typing import Any


def folder() -> Path:
    """``$XDG_CACHE_HOME/drivenvh`` (default ``~/.cache/drivenvh``)."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "drivenvh"


def disabled(variable: str) -> bool:
    """Whether the environment variable ``variable`` turns a cache off (it is ``0``).

    Parameters
    ----------
    variable : str
        Name of the environment variable. [-]
    """
    return os.environ.get(variable, "1") == "0"


def read_marshal(path: Path, key: str) -> dict[Any, Any]:
    """The entries of the cache file ``path``, or none if it is missing, not the user's, of another
    interpreter (its key is not ``key``) or unreadable.

    Parameters
    ----------
    path : Path
        Cache file. [-]
    key : str
        The interpreter key the file must have been written with. [-]
    """
    try:
        with open(path, "rb") as handle:
            info = os.fstat(handle.fileno())
            if not stat.S_ISREG(info.st_mode) or (hasattr(os, "getuid") and info.st_uid != os.getuid()):
                return {}
            stored = marshal.load(handle)
    except Exception:           # missing, unreadable or not a file of ours: no entries
        return {}
    if not (isinstance(stored, tuple) and len(stored) == 2 and stored[0] == key and isinstance(stored[1], dict)):
        return {}
    return stored[1]


def write_marshal(path: Path, key: str, entries: dict[Any, Any]) -> bool:
    """Write ``(key, entries)`` to ``path`` atomically. Returns False if it could not.

    Parameters
    ----------
    path : Path
        Cache file. [-]
    key : str
        The interpreter key. [-]
    entries : dict
        Marshallable entries. [-]
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        with open(tmp, "wb") as handle:
            marshal.dump((key, entries), handle)
        os.replace(tmp, path)
    except (OSError, ValueError):
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        return False
    return True
