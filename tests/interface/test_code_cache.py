"""The per-user cache of the code the standard library generates, as the CLI uses it (drivenvh/cli/_code_cache.py).

Code from the cache must be the code the builtin ``compile`` returns for the same source (the
reference: code objects compare equal field by field), including the ``__future__`` flags taken
from the calling code, and the dataclasses, forward references and named tuples built with it must
behave as built without it. The cache must be used when present, ignored when unusable, optional,
and left out of the Python API.
"""

import json
import os
import subprocess
import sys

PROBE = r"""
import builtins, collections, dataclasses, json, sys, typing
from drivenvh.cli import _code_cache as cache

installed = "entries" in cache._state
in_file = cache._user_cache.read_marshal(cache.cache_path(), cache.interpreter_key())


@dataclasses.dataclass(frozen=True, order=True)
class Point:
    x: float
    y: float = 2.0
    tags: tuple = ()


Pair = collections.namedtuple("Pair", "left right")
ref = typing.ForwardRef("dict[str, list[int]]")

p, q = Point(1.0), Point(1.0, 3.0, ("a",))
checks = [repr(p), repr(q), p == Point(1.0), p < q, hash(p) == hash(Point(1.0)), repr(Pair(1, 2)),
          Pair(1, 2)._asdict() == {"left": 1, "right": 2}, repr(typing._eval_type(ref, {}, {}))]
try:
    p.x = 5.0
except dataclasses.FrozenInstanceError as exc:
    checks.append(type(exc).__name__)
# the same source compiled by the builtin, from code without and with `from __future__ import annotations`
sources = ["def f(a: undefined_name) -> int:\n    return a\n", "x = [i * i for i in range(3)]\n"]
plain = [cache.cached_compile(s, "<string>", "exec") == builtins.compile(s, "<string>", "exec") for s in sources]
future = builtins.compile("from __future__ import annotations\n"
                          "def go(s):\n    return cache.cached_compile(s, '<string>', 'exec'), compile(s, '<string>', 'exec')\n",
                          "<probe>", "exec")
space = {"cache": cache}
exec(future, space)
with_future = [a == b and a.co_flags == b.co_flags for a, b in (space["go"](s) for s in sources)]
exec(space["go"](sources[0])[0], space)               # annotations stay strings: no NameError
print(json.dumps({"installed": installed, "hooked": "exec" in vars(dataclasses),
                  "from_file": len(in_file), "checks": checks, "plain": plain, "future": with_future}))
"""


def probe(cache_home, enabled=True, code=PROBE):
    """Run :data:`PROBE` in a fresh process with the cache folder ``cache_home``; what it reports."""
    env = {k: v for k, v in os.environ.items() if k != "DRIVENVH_CODE_CACHE"}
    env["XDG_CACHE_HOME"] = str(cache_home)
    if not enabled:
        env["DRIVENVH_CODE_CACHE"] = "0"
    work = cache_home / "work"          # not the cache folder: its drivenvh/ would shadow the package
    work.mkdir(exist_ok=True)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env,
                         cwd=work)
    return json.loads(out.stdout)


def test_code_from_the_cache_is_the_code_python_compiles(tmp_path):
    off = probe(tmp_path, enabled=False)
    assert not off["installed"] and not off["hooked"] and not list(tmp_path.glob("drivenvh/code-*"))
    first = probe(tmp_path)                               # compiles, writes the file at exit
    (cache_file,) = (tmp_path / "drivenvh").glob("code-*.marshal")
    second = probe(tmp_path)
    assert first["installed"] and first["hooked"] and first["from_file"] == 0 and second["from_file"] > 100
    for report in (first, second):
        assert report["checks"] == off["checks"]
        assert report["plain"] == [True, True] and report["future"] == [True, True]
    assert off["checks"][:2] == ["Point(x=1.0, y=2.0, tags=())", "Point(x=1.0, y=3.0, tags=('a',))"]
    assert off["checks"][2:] == [True, True, True, "Pair(left=1, right=2)", True, "dict[str, list[int]]",
                                 "FrozenInstanceError"]
    assert cache_file.stat().st_size > 0


def test_an_unusable_cache_file_is_ignored_and_replaced(tmp_path):
    import marshal

    probe(tmp_path)
    (cache_file,) = (tmp_path / "drivenvh").glob("code-*.marshal")
    key, entries = marshal.loads(cache_file.read_bytes())
    reference = probe(tmp_path, enabled=False)["checks"]
    for broken in (b"not marshal data", marshal.dumps(("another interpreter", entries)),
                   marshal.dumps((key, dict.fromkeys(entries, "not code")))):
        cache_file.write_bytes(broken)
        assert probe(tmp_path)["checks"] == reference
    assert marshal.loads(cache_file.read_bytes())[0] == key     # replaced by a file of this interpreter


def test_a_read_only_home_only_costs_speed(tmp_path):
    (tmp_path / "drivenvh").write_text("")                # the cache folder cannot be made (root writes anyway)
    report = probe(tmp_path)
    assert report["installed"] and report["checks"] == probe(tmp_path, enabled=False)["checks"]


def test_the_python_api_compiles_with_the_builtins(tmp_path):
    code = ("import builtins, collections, dataclasses, sys, typing, drivenvh\n"
            "from drivenvh.scenario import load_scenario\n"
            "print(all(name not in vars(m) for m, name in ((dataclasses, 'exec'), (collections, 'eval'), "
            "(typing, 'compile'))), 'drivenvh.cli._code_cache' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "XDG_CACHE_HOME": str(tmp_path)}).stdout.split()
    assert out == ["True", "False"]
