"""The command line takes the compiled code of its regular expressions from a per-user cache.

Every start of the program compiles about 60 regular expressions, nearly all at the import of
yaml, typer's click, pydantic, numpy, logging and the standard library modules they pull in (yaml's
check for printable characters alone is one class of ~1.1 million code points). Python compiles a
pattern in pure Python (``re._parser`` and ``re._compiler``) into a list of integers that the C
regular expression engine runs, ``_sre.compile(pattern, flags, code, groups, groupindex,
indexgroup)``: about 2 % of the instructions of a whole ``drivenvh rattle`` process. This module
keeps those arguments in one per-user file, ``$XDG_CACHE_HOME/drivenvh/regex-<tag>.marshal``, and
while the CLI runs, :func:`re.compile` (through ``re._compiler.compile``) builds a pattern found in
it straight from the stored code.

A pattern is stored only after the one built from its stored arguments compared equal to the one
the standard compiler built (same code, flags and pattern text: ``Pattern.__eq__``) with the same
groups, so a pattern from the file is the pattern Python would compile. The file records the
interpreter's full version and the engine's ``MAGIC``; a file of another interpreter is ignored and
replaced. It is read only if it is a regular file owned by the user, written atomically (rename)
when a process compiled a pattern the file lacked, and a read-only or missing home only costs
speed. ``DRIVENVH_REGEX_CACHE=0`` turns it off. The Python API (``import drivenvh``) is not
affected: only :mod:`drivenvh.cli` installs the hook, before it imports anything else.
"""

from __future__ import annotations

import _sre
import atexit
import contextlib
import marshal
import os
import stat
import sys
from pathlib import Path
from typing import Any

CACHE_VARIABLE = "DRIVENVH_REGEX_CACHE"
"""Environment variable: ``0`` compiles every pattern with Python's compiler and neither reads nor writes the file."""

MAX_ENTRIES = 4000
"""Most patterns the file keeps (a long process, e.g. a test session, adds no more beyond it). [-]"""

MAX_PATTERN = 20_000
"""Longest pattern (characters or bytes) stored. [-]"""

_DEBUG = 128
"""``re.DEBUG``: a pattern compiled with it prints its parse tree, so it is never taken from the file."""

_state: dict[str, Any] = {}
"""This process's view of the file: ``entries`` ((pattern, flags) -> ``_sre.compile`` arguments),
``added`` (a pattern was stored that the file lacked), ``original`` (the standard compiler)."""


def interpreter_key() -> str:
    """What a stored pattern depends on: the interpreter's full version and the engine's code format."""
    return f"{sys.version}\0{sys.hexversion}\0{_sre.MAGIC}\0{_sre.CODESIZE}\0{sys.maxunicode}"


def cache_path() -> Path:
    """The cache file of this interpreter."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "drivenvh" / f"regex-{sys.implementation.cache_tag}-{_sre.MAGIC}.marshal"


def _read(path: Path) -> dict[tuple[Any, int], tuple[Any, ...]]:
    """The entries of the cache file, or none if it is missing, not ours, of another interpreter or unreadable."""
    try:
        with open(path, "rb") as handle:
            info = os.fstat(handle.fileno())
            if not stat.S_ISREG(info.st_mode) or (hasattr(os, "getuid") and info.st_uid != os.getuid()):
                return {}
            stored = marshal.load(handle)
    except Exception:           # missing, unreadable or not a file of ours: compile as Python does
        return {}
    if not (isinstance(stored, tuple) and len(stored) == 2 and stored[0] == interpreter_key()
            and isinstance(stored[1], dict)):
        return {}
    return stored[1]


def _arguments(pattern: Any, flags: int) -> tuple[Any, ...]:
    """``_sre.compile``'s arguments after the pattern (flags, code, groups, groupindex, indexgroup),
    computed as ``re._compiler.compile`` computes them."""
    from re import _compiler, _parser  # type: ignore[attr-defined]

    parsed = _parser.parse(pattern, flags)
    code = _compiler._code(parsed, flags)
    groupindex = dict(parsed.state.groupdict)
    indexgroup: list[str | None] = [None] * parsed.state.groups
    for name, index in groupindex.items():
        indexgroup[index] = name
    # plain ints: the compiler's opcodes are int subclasses (named constants), which marshal does not store
    return (int(flags | parsed.state.flags), [int(c) for c in code], int(parsed.state.groups - 1), groupindex,
            tuple(indexgroup))


def _same(a: Any, b: Any) -> bool:
    return a == b and a.groups == b.groups and a.groupindex == b.groupindex and a.flags == b.flags


def compile_pattern(pattern: Any, flags: int = 0) -> Any:
    """``re._compiler.compile`` with the code of patterns seen before taken from the cache file.

    Parameters
    ----------
    pattern : str, bytes or parsed pattern
        What ``re._compile`` passes on. [-]
    flags : int
        The pattern's flags. [-]
    """
    original = _state["original"]
    if not isinstance(pattern, str | bytes) or not isinstance(flags, int) or flags & _DEBUG:
        return original(pattern, flags)
    entries = _state["entries"]
    key = (pattern, flags)
    stored = entries.get(key)
    if stored is not None:
        try:
            return _sre.compile(pattern, *stored)
        except Exception:       # an entry that does not fit this engine: compile as Python does
            entries.pop(key, None)
    compiled = original(pattern, flags)
    if len(pattern) <= MAX_PATTERN and len(entries) < MAX_ENTRIES:
        try:
            arguments = _arguments(pattern, flags)
            if _same(_sre.compile(pattern, *arguments), compiled):
                entries[key] = arguments
                _state["added"] = True
        except Exception:       # a compiler this module does not know: that pattern is not stored
            pass
    return compiled


def install() -> bool:
    """Route ``re._compiler.compile`` through :func:`compile_pattern` and save new patterns at exit.
    Returns True if it did (cache not turned off, hook not yet installed)."""
    from re import _compiler  # type: ignore[attr-defined]

    if os.environ.get(CACHE_VARIABLE, "1") == "0" or "original" in _state:
        return False
    _state["original"] = _compiler.compile
    _state["entries"] = _read(cache_path())
    _state["added"] = False
    _compiler.compile = compile_pattern
    atexit.register(save)
    return True


def save() -> bool:
    """Write the cache file if this process stored a pattern it lacked. Returns True if it did."""
    if not _state.get("added"):
        return False
    path = cache_path()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        with open(tmp, "wb") as handle:
            marshal.dump((interpreter_key(), dict(_state["entries"])), handle)
        os.replace(tmp, path)   # atomic: a concurrent reader sees the old file or the whole new one
    except (OSError, ValueError):
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        return False            # a read-only home only costs speed
    _state["added"] = False
    return True


install()
