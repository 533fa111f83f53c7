"""The core schemas of the scenario models, kept on disk between processes.

Defining the ~45 scenario models makes pydantic generate each one's core schema from its fields
(annotations, constraints, unit conversions, defaults): about 40 % of what ``import
drivenvh.scenario`` costs, at every start of the program. The schema is plain data (dicts, lists,
strings, numbers) plus references to classes and functions, so it pickles. This module keeps the
schema of every model in one per-user file, ``$XDG_CACHE_HOME/drivenvh/core-schemas-<key>.pickle``,
and hands a model its schema when pydantic builds it, at its first use (:func:`cached_schema`,
called from :meth:`drivenvh.scenario.base.StrictModel.model_rebuild`). Pydantic reuses a core schema found
in the class's own ``__pydantic_core_schema__`` as it does for a nested model that is already
built: it still cleans the schema and builds the validator and serializer from it, so the models
validate, serialize, report errors and give their JSON Schema exactly as when built from scratch.

``<key>`` is a SHA-256 of the Python, pydantic and pydantic-core versions and the source of every
module the models are defined from (:data:`SOURCES`), so an edited model or another pydantic never
meets an old schema. The file is written when the models were built without it (atomic rename:
concurrent processes write whole files; a read-only or missing home only costs speed) and is read
only if it is a regular file owned by the user. ``DRIVENVH_SCHEMA_CACHE=0`` turns the cache off.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import pickle
import stat
import sys
import types
from pathlib import Path
from typing import Any

CACHE_VARIABLE = "DRIVENVH_SCHEMA_CACHE"
"""Environment variable: ``0`` builds every schema from the fields and neither reads nor writes the file."""

PACKAGE = Path(__file__).resolve().parent.parent
"""The ``drivenvh`` package folder."""

SOURCES = ("__init__.py", "units.py", "errors.py", "physics/__init__.py", "physics/laws.py", "physics/shapers.py",
           "scenario/*.py")
"""Modules (relative to :data:`PACKAGE`) whose source the cached schemas depend on: the scenario
package and the drivenvh modules it imports at module level (``tests/interface/test_schema_cache.py``
checks the list)."""

MODULE_PREFIX = "drivenvh.scenario."
"""Only models defined in these modules are cached (their source is in the key)."""

_state: dict[str, Any] = {}
"""This process's view of the cache file: ``entries`` (qualified class name -> pickled schema, or
None while not read), ``missed`` (a model built without a cached schema)."""


def enabled() -> bool:
    """Whether the cache is used (``DRIVENVH_SCHEMA_CACHE`` is not ``0``)."""
    return os.environ.get(CACHE_VARIABLE, "1") != "0"


def source_key() -> str:
    """SHA-256 (hex) of the interpreter, pydantic and pydantic-core versions and the model sources."""
    import pydantic
    import pydantic_core

    digest = hashlib.sha256()
    digest.update(f"{sys.version}\0{pydantic.VERSION}\0{pydantic_core.__version__}\0".encode())
    files = sorted(path for pattern in SOURCES for path in PACKAGE.glob(pattern))
    for path in files:
        digest.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


def cache_path() -> Path:
    """The cache file of this interpreter, pydantic and model source."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "drivenvh" / f"core-schemas-{source_key()[:32]}.pickle"


def _read(path: Path) -> dict[str, bytes]:
    """The entries of the cache file, or none if it is missing, not ours or unreadable."""
    try:
        with open(path, "rb") as handle:
            info = os.fstat(handle.fileno())
            if not stat.S_ISREG(info.st_mode) or (hasattr(os, "getuid") and info.st_uid != os.getuid()):
                return {}
            entries = pickle.load(handle)
    except Exception:           # missing, unreadable or not a pickle of ours: build from the fields
        return {}
    if not isinstance(entries, dict) or not all(isinstance(v, bytes) for v in entries.values()):
        return {}
    return entries


def _entries() -> dict[str, bytes]:
    if "entries" not in _state:
        _state["entries"] = _read(cache_path()) if enabled() else {}
    return _state["entries"]


def _name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def model_ref(cls: type) -> str:
    """The reference string pydantic gives a (non-generic) model class in core schemas
    (``pydantic._internal._type_refs.model_type_ref``: module, qualified name and ``id()``)."""
    return f"{cls.__module__}.{cls.__qualname__}:{id(cls)}"


def _is_model(obj: Any) -> bool:
    return isinstance(obj, type) and obj.__module__.startswith(MODULE_PREFIX) and "__pydantic_fields__" in vars(obj)


class _Pickler(pickle.Pickler):
    """Pickles a schema with every scenario model, and every function and method defined in one, by
    name: the class of the model being loaded does not exist under its name yet when its schema is
    read, and its validators are still wrapped by pydantic's decorators."""

    def __init__(self, file: io.BytesIO, models: list[type]):
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        # pydantic's reference string of a model holds the class's id(), different in every process
        self.refs = {model_ref(cls): _name(cls) for cls in models}

    def persistent_id(self, obj: Any) -> Any:
        if isinstance(obj, str):
            return ("ref", self.refs[obj]) if obj in self.refs else None
        if _is_model(obj):
            return ("model", _name(obj))
        if isinstance(obj, types.MethodType) and isinstance(obj.__func__, types.FunctionType):
            owner = obj.__self__
            if isinstance(owner, type) and _is_model(owner):
                return ("method", _name(owner), obj.__func__.__name__)
        if (isinstance(obj, types.FunctionType) and obj.__module__.startswith(MODULE_PREFIX)
                and "." in obj.__qualname__ and "<" not in obj.__qualname__):
            owner, _, attr = obj.__qualname__.rpartition(".")
            return ("function", f"{obj.__module__}:{owner}", attr)
        return None


class _Unpickler(pickle.Unpickler):
    """Reads a schema pickled by :class:`_Pickler`: the model being created is ``cls`` itself, the
    others are found in their (already imported) modules."""

    def __init__(self, data: bytes, cls: type):
        super().__init__(io.BytesIO(data))
        self.cls = cls

    def _model(self, name: str) -> Any:
        if name == _name(self.cls):
            return self.cls
        module, qualname = name.split(":")
        target: Any = sys.modules[module]
        for part in qualname.split("."):
            target = getattr(target, part)
        return target

    def _function(self, owner: Any, attr: str) -> types.FunctionType:
        """The plain function ``attr`` defined in the class ``owner``, unwrapped from pydantic's
        decorator proxy (``wrapped``) and from ``classmethod``/``staticmethod`` (looked up along the
        class's method resolution order, as attribute access does)."""
        obj = next(vars(klass)[attr] for klass in owner.__mro__ if attr in vars(klass))
        while hasattr(obj, "wrapped"):
            obj = obj.wrapped
        if isinstance(obj, classmethod | staticmethod):
            obj = obj.__func__
        if not isinstance(obj, types.FunctionType) or obj.__name__ != attr:
            raise pickle.UnpicklingError(f"{attr} of {owner!r} is not the function the schema was built with")
        return obj

    def persistent_load(self, pid: Any) -> Any:
        if pid[0] == "model":
            return self._model(pid[1])
        if pid[0] == "ref":
            return model_ref(self._model(pid[1]))
        if pid[0] == "method":
            return types.MethodType(self._function(self._model(pid[1]), pid[2]), self._model(pid[1]))
        if pid[0] == "function":
            return self._function(self._model(pid[1]), pid[2])
        raise pickle.UnpicklingError(f"unknown reference {pid!r}")


def cached_schema(cls: type) -> dict[str, Any] | None:
    """The core schema kept for the model ``cls``, or None (not cached, cache off or unusable).

    An entry that does not load removes the file, so that the next process writes a good one.

    Parameters
    ----------
    cls : type
        A scenario model class about to be built (its fields collected, its validator not yet
        built). [-]
    """
    if not cls.__module__.startswith(MODULE_PREFIX) or not enabled():
        return None
    data = _entries().get(_name(cls))
    schema = None
    if data is not None:
        try:
            schema = _Unpickler(data, cls).load()
        except Exception:       # a cache that does not fit this process: build from the fields
            schema = None
        if not isinstance(schema, dict):
            with contextlib.suppress(OSError):
                cache_path().unlink()
    if not isinstance(schema, dict):
        _state["missed"] = True
        return None
    return schema


def save(models: list[type]) -> bool:
    """Build every model and write their core schemas to the cache file, unless the file holds
    all of them already. Returns True if the file was written.

    Parameters
    ----------
    models : list of type
        Every scenario model class, defined (built or not). [-]
    """
    models = [cls for cls in models if cls.__module__.startswith(MODULE_PREFIX)]
    if not enabled() or (not _state.get("missed") and all(_name(cls) in _entries() for cls in models)):
        return False
    for cls in models:
        cls.model_rebuild()     # type: ignore[attr-defined]
    entries: dict[str, bytes] = {}
    for cls in models:
        schema = vars(cls).get("__pydantic_core_schema__")
        if not isinstance(schema, dict):
            continue
        buffer = io.BytesIO()
        try:
            _Pickler(buffer, models).dump(schema)
        except Exception:       # a schema that does not pickle: that model is built from its fields
            continue
        entries[_name(cls)] = buffer.getvalue()
    path = cache_path()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        with open(tmp, "wb") as handle:
            pickle.dump(entries, handle, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)   # atomic: a concurrent reader sees the old file or the whole new one
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        return False            # a read-only home only costs speed
    _state["missed"] = False
    _state["entries"] = entries
    return True


def all_models(base: type) -> list[type]:
    """``base``'s subclasses, recursively, each once, in definition order of the walk.

    Parameters
    ----------
    base : type
        The root model class. [-]
    """
    out: list[type] = []
    stack = list(reversed(base.__subclasses__()))
    while stack:
        cls = stack.pop()
        if cls not in out:
            out.append(cls)
            stack.extend(reversed(cls.__subclasses__()))
    return out
