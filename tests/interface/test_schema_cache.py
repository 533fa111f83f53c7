"""The on-disk cache of the scenario models' core schemas (drivenvh/scenario/schema_cache.py).

A model given its cached schema must be the model pydantic builds from the fields: the same core
schema (compared as plain data, classes and functions by name), the same JSON Schema and the same
validation errors. The cache must be used when present, ignored when unusable, and optional.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROBE = r"""
import functools, hashlib, json, types
from drivenvh.scenario import schema_cache
from drivenvh.scenario.base import StrictModel
from drivenvh.scenario.model import Scenario
from drivenvh.scenario.loader import scenario_from_data
from drivenvh.errors import ScenarioError

models = schema_cache.all_models(StrictModel)
for cls in models:             # a model is built at its first use (defer_build): build each one now
    cls.model_rebuild()
refs = {schema_cache.model_ref(cls): schema_cache._name(cls) for cls in models}


def canon(obj):
    # the schema as plain JSON data: classes and functions by name, other objects by type and state
    if isinstance(obj, dict):
        return {str(k): canon(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [type(obj).__name__, *map(canon, obj)]
    if isinstance(obj, str):
        return "ref " + refs[obj] if obj in refs else obj
    if obj is None or isinstance(obj, bool | int | float):
        return [type(obj).__name__, repr(obj)]
    if isinstance(obj, type) or isinstance(obj, types.FunctionType):
        return f"{obj.__module__}.{obj.__qualname__}"
    if isinstance(obj, types.MethodType):
        return ["method", canon(obj.__self__), canon(obj.__func__)]
    if isinstance(obj, functools.partial):
        return ["partial", canon(obj.func), canon(obj.args), canon(obj.keywords)]
    state = vars(obj) if hasattr(obj, "__dict__") else {k: getattr(obj, k) for k in type(obj).__slots__}
    return [canon(type(obj)), canon(state)]


digests = {schema_cache._name(cls): hashlib.sha256(json.dumps(canon(vars(cls)["__pydantic_core_schema__"]),
                                                                sort_keys=True).encode()).hexdigest()
           for cls in models}
errors = []
for data in ({"schema_version": 1, "engine": {"bore": "-3 mm"}}, {"schema_version": 1, "driver": {"kind": 1}},
             {"schema_version": 1, "transmission": {"pairs": [{"backlash": "1 kg"}]}},
             {"schema_version": 1, "network": {"bodies": {}}}):
    try:
        scenario_from_data(data)
        errors.append(None)
    except ScenarioError as exc:
        errors.append(list(exc.lines))
default = Scenario(schema_version=1).model_dump(mode="json")
print(json.dumps({"missed": schema_cache._state.get("missed"), "cached": len(schema_cache._state.get("entries", {})),
                  "digests": digests, "json_schema": Scenario.model_json_schema(), "errors": errors,
                  "default": default}))
"""


def probe(cache_home, enabled=True):
    """Build the models in a fresh process with the cache folder ``cache_home``; what it reports."""
    env = {k: v for k, v in os.environ.items() if k != "DRIVENVH_SCHEMA_CACHE"}
    env["XDG_CACHE_HOME"] = str(cache_home)
    if not enabled:
        env["DRIVENVH_SCHEMA_CACHE"] = "0"
    work = cache_home / "work"          # not the cache folder: its drivenvh/ would shadow the package
    work.mkdir(exist_ok=True)
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, env=env,
                         cwd=work)
    return json.loads(out.stdout)


def test_a_model_given_its_cached_schema_is_the_model_built_from_its_fields(tmp_path):
    fresh = probe(tmp_path, enabled=False)
    assert not (tmp_path / "drivenvh").exists()               # off: nothing written
    first = probe(tmp_path)                                   # builds from the fields, writes the file
    assert first["missed"] is False and first["cached"] > 40
    (cache_file,) = (tmp_path / "drivenvh").glob("core-schemas-*.pickle")
    second = probe(tmp_path)                                  # every model from the file
    assert second["missed"] is None and second["cached"] == first["cached"]
    assert len(fresh["digests"]) > 40
    for name, digest in fresh["digests"].items():
        assert second["digests"][name] == digest, name
        assert first["digests"][name] == digest, name
    assert second["json_schema"] == fresh["json_schema"]
    assert second["errors"] == fresh["errors"] and all(fresh["errors"][:3])
    assert second["default"] == fresh["default"]
    assert cache_file.stat().st_size > 0


def test_an_unusable_cache_file_is_ignored_and_replaced(tmp_path):
    probe(tmp_path)
    (cache_file,) = (tmp_path / "drivenvh").glob("core-schemas-*.pickle")
    good = cache_file.read_bytes()
    cache_file.write_bytes(b"not a pickle")
    report = probe(tmp_path)
    assert report["missed"] is False and cache_file.read_bytes() == good
    import pickle

    entries = pickle.loads(good)
    entries = dict.fromkeys(entries, b"\x80\x05garbage")          # every entry broken
    cache_file.write_bytes(pickle.dumps(entries))
    assert probe(tmp_path)["digests"] == probe(tmp_path, enabled=False)["digests"]


def test_a_read_only_cache_folder_only_costs_speed(tmp_path):
    folder = tmp_path / "drivenvh"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        if os.access(folder, os.W_OK):       # root writes anyway: make the folder a file instead
            folder.chmod(0o700)
            folder.rmdir()
            folder.write_text("")
        report = probe(tmp_path)
    finally:
        if folder.is_dir():
            folder.chmod(0o700)
    assert report["missed"] is True and report["cached"] == 0
    assert len(report["digests"]) > 40


def test_the_key_covers_every_module_the_models_are_defined_from():
    """Every drivenvh module a scenario module imports at module level is in the key's source list."""
    import re

    from drivenvh.scenario import schema_cache

    listed = {p.relative_to(schema_cache.PACKAGE).as_posix() for pattern in schema_cache.SOURCES
              for p in schema_cache.PACKAGE.glob(pattern)}

    def source_of(module):
        """``drivenvh.a.b`` -> ``a/b.py`` or ``a/b/__init__.py``, or None if no such file."""
        parts = module.split(".")[1:]
        for candidate in ("/".join(parts) + ".py", "/".join([*parts, "__init__.py"])):
            if (schema_cache.PACKAGE / candidate).exists():
                return candidate
        return None

    seen = set()
    for path in (ROOT / "drivenvh" / "scenario").glob("*.py"):
        text = path.read_text()
        for module, names in re.findall(r"^from (drivenvh[\w.]*) import ([\w, ]+)", text, re.M):
            seen.add(module)
            for name in names.split(","):        # `from drivenvh import units`: the module units.py
                seen.add(f"{module}.{name.strip()}")
        seen.update(re.findall(r"^import (drivenvh[\w.]*)", text, re.M))
    for module in seen:
        parts = module.split(".")
        for depth in range(2, len(parts) + 1):   # the module and every package it is in
            source = source_of(".".join(parts[:depth]))
            if source is not None:
                assert source in listed, (module, source)
    assert "scenario/model.py" in listed and "units.py" in listed and "__init__.py" in listed
