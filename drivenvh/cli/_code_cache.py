"""The command line takes the code that the standard library generates at import time from a per-user cache.

Three standard library modules write Python source at run time and compile it: :mod:`dataclasses`
(``__init__``, ``__repr__``, ``__eq__``, ... of every dataclass: ~340 functions at the start of a
command, most of them pydantic's and annotated-types'), :mod:`typing` (every string annotation,
``ForwardRef``: ~780) and :mod:`collections` (``namedtuple``'s ``__new__``: ~30). Compiling that
source is ~10 % of a whole ``drivenvh engine`` process. This module keeps the compiled code objects
(the format of ``.pyc`` files, :mod:`marshal`) in one per-user file,
``$XDG_CACHE_HOME/drivenvh/code-<tag>.marshal``, and while the CLI runs those three modules compile
through :func:`cached_compile`: the source text, file name, mode and compiler flags are the key, so
a code object found is the one ``compile`` returns for that source.

It is installed by replacing the names ``exec`` (dataclasses), ``eval`` (collections) and
``compile`` (typing) in those modules' namespaces (module globals come before builtins), with
functions that compile as the builtin would, including the ``__future__`` flags the builtin takes
from its caller, then run the code as the builtin would. The file records the interpreter's full
version and bytecode magic number; another interpreter's file is ignored and replaced. It is read
only if it is a regular file owned by the user, written atomically at exit when the process
compiled source the file lacked, and a read-only or missing home only costs speed.
``DRIVENVH_CODE_CACHE=0`` turns it off. The Python API (``import drivenvh``) is not affected.
"""

# no `from __future__` import here: this module's own compiler flags must not reach the code it compiles
import __future__

import atexit
import builtins
import collections
import dataclasses
import importlib.util
import sys
import types
import typing
from typing import Any

from drivenvh.cli import _user_cache

CACHE_VARIABLE = "DRIVENVH_CODE_CACHE"
"""Environment variable: ``0`` compiles with the builtins and neither reads nor writes the file."""

MAX_ENTRIES = 20_000
"""Most code objects the file keeps (a long process, e.g. a test session, adds no more beyond it). [-]"""

MAX_SOURCE = 20_000
"""Longest source (characters) stored. [-]"""

HOOKS = ((dataclasses, "exec"), (collections, "eval"), (typing, "compile"))
"""(module, builtin name): where the CLI's functions replace a builtin."""

_FUTURE_FLAGS = tuple(getattr(__future__, name).compiler_flag for name in __future__.all_feature_names)
"""The compiler flag of every ``__future__`` feature (what ``compile`` inherits from its caller's code)."""

_state: dict[str, Any] = {}
"""This process's view of the file: ``entries`` (key -> code object), ``added`` (an entry the file lacked)."""


def interpreter_key() -> str:
    """What a stored code object depends on: the interpreter's full version and bytecode format."""
    return f"{sys.version}\0{sys.hexversion}\0{importlib.util.MAGIC_NUMBER.hex()}"


def cache_path() -> Any:
    """The cache file of this interpreter."""
    return _user_cache.folder() / f"code-{sys.implementation.cache_tag}.marshal"


def _inherited(caller: types.FrameType | None) -> int:
    """The ``__future__`` flags ``compile`` would take from the code of ``caller``."""
    flags = caller.f_code.co_flags if caller is not None else 0
    return sum(flag for flag in _FUTURE_FLAGS if flags & flag)


def cached_compile(source: Any, filename: Any, mode: str, flags: int = 0, dont_inherit: bool = False,
                   optimize: int = -1, *, _caller: types.FrameType | None = None, **kwargs: Any) -> Any:
    """:func:`compile`, with the code of source compiled before taken from the cache file.

    Parameters
    ----------
    source : str or other
        Python source (anything else is passed to the builtin). [-]
    filename : str
        File name recorded in the code. [-]
    mode : str
        ``"exec"``, ``"eval"`` or ``"single"``. [-]
    flags : int
        Compiler flags. [-]
    dont_inherit : bool
        Do not take the ``__future__`` flags of the calling code. [-]
    optimize : int
        Optimization level. [-]
    """
    caller = _caller if _caller is not None else sys._getframe(1)
    if not dont_inherit:
        flags |= _inherited(caller)
    entries = _state.get("entries")
    if (entries is None or kwargs or not isinstance(source, str) or not isinstance(filename, str)
            or not isinstance(flags, int)):
        return builtins.compile(source, filename, mode, flags, True, optimize, **kwargs)
    key = (source, filename, mode, flags, optimize)
    code = entries.get(key)
    if isinstance(code, types.CodeType):
        return code
    code = builtins.compile(source, filename, mode, flags, True, optimize)
    if len(source) <= MAX_SOURCE and len(entries) < MAX_ENTRIES and isinstance(code, types.CodeType):
        entries[key] = code
        _state["added"] = True
    return code


def _run(builtin: Any, mode: str) -> Any:
    """``exec`` or ``eval`` (``builtin``) that compiles a source string through :func:`cached_compile`."""

    def run(source: Any, globals: Any = None, locals: Any = None, /, **kwargs: Any) -> Any:  # noqa: A002
        caller = sys._getframe(1)
        if globals is None:            # as the builtin: the caller's namespaces
            globals, locals = caller.f_globals, caller.f_locals if locals is None else locals
        if isinstance(source, str) and not kwargs:
            source = cached_compile(source, "<string>", mode, _caller=caller)
        return builtin(source, globals, locals, **kwargs)

    run.__name__ = run.__qualname__ = builtin.__name__
    run.__doc__ = builtin.__doc__
    return run


def install() -> bool:
    """Replace the builtins of :data:`HOOKS` and save new code at exit. Returns True if it did
    (cache not turned off, not yet installed)."""
    if _user_cache.disabled(CACHE_VARIABLE) or "entries" in _state:
        return False
    stored = _user_cache.read_marshal(cache_path(), interpreter_key())
    _state["entries"] = {k: v for k, v in stored.items() if isinstance(k, tuple) and isinstance(v, types.CodeType)}
    _state["added"] = False
    for module, name in HOOKS:
        if name == "compile":
            vars(module)[name] = cached_compile
        else:
            vars(module)[name] = _run(getattr(builtins, name), name)
    atexit.register(save)
    return True


def save() -> bool:
    """Write the cache file if this process compiled source it lacked. Returns True if it did."""
    if not _state.get("added"):
        return False
    if not _user_cache.write_marshal(cache_path(), interpreter_key(), dict(_state["entries"])):
        return False
    _state["added"] = False
    return True


install()
