"""The per-user cache of compiled regular expressions the CLI uses (drivenvh/cli/_regex_cache.py).

A pattern built from the cache must be the pattern Python's own compiler builds (``re._compiler``,
the reference here): equal code, flags and groups, and the same matches. The cache must be used
when present, ignored when unusable, optional, and left out of the Python API.
"""

import json
import os
import subprocess
import sys

PATTERNS = [
    (r"(?P<year>[0-9]{4})-(?P<month>[0-9]{2})(?:-(?P<day>[0-9]{2}))?", 0, ["2024-05-17", "1999-12", "x"]),
    # yaml's printable-character check: one class over most of Unicode
    ("[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]", 0, ["ok\x07", "\u00e9t\u00e9"]),
    (r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?
        |\.[0-9][0-9_]*(?:[eE][-+][0-9]+)?)$""", 64, ["1.5e+3", ".25", "abc"]),          # re.VERBOSE
    (r"(?i)(?<![\w*^/])(n\*m|rad/s)\b", 0, ["20 N*m at 3 rad/s", "kN*m"]),
    (b"[\x80-\xff]+|(GLIBC_([0-9.]+))", 0, [b"GLIBC_2.34 \xe9\xe8"]),
    (r"^\s*(\d+)\s*(\w+)?$", 2 | 8, ["  12 kB", "\n7\n"]),                               # IGNORECASE | MULTILINE
]
"""(pattern, flags, texts to match): named groups, a huge class, verbose, look-behind, bytes, flags."""

PROBE = r"""
import json, re, sys
from drivenvh.cli import _regex_cache as cache
patterns = eval(sys.stdin.read())
installed = "original" in cache._state
in_file = cache._read(cache.cache_path())
report = []
for pattern, flags, texts in patterns:
    re.purge()
    got = re.compile(pattern, flags)
    ref = cache._state["original"](pattern, flags) if installed else got
    same = (got == ref and got.groups == ref.groups and got.groupindex == ref.groupindex
            and got.flags == ref.flags and got.pattern == ref.pattern)
    matches = [[repr(m.span()) + repr(m.groups()) for m in got.finditer(t)]
               == [repr(m.span()) + repr(m.groups()) for m in ref.finditer(t)] for t in texts]
    report.append({"same": same, "matches": all(matches), "from_file": (pattern, flags) in in_file})
print(json.dumps({"installed": installed, "patterns": report,
                  "hooked": re._compiler.compile is getattr(cache, "compile_pattern", None)}))
"""


def probe(cache_home, enabled=True, code=PROBE):
    """Compile :data:`PATTERNS` in a fresh process with the cache folder ``cache_home``; what it reports."""
    env = {k: v for k, v in os.environ.items() if k != "DRIVENVH_REGEX_CACHE"}
    env["XDG_CACHE_HOME"] = str(cache_home)
    if not enabled:
        env["DRIVENVH_REGEX_CACHE"] = "0"
    work = cache_home / "work"          # not the cache folder: its drivenvh/ would shadow the package
    work.mkdir(exist_ok=True)
    out = subprocess.run([sys.executable, "-c", code], input=repr(PATTERNS), capture_output=True, text=True,
                         check=True, env=env, cwd=work)
    return json.loads(out.stdout)


def test_a_pattern_from_the_cache_is_the_pattern_python_compiles(tmp_path):
    first = probe(tmp_path)                                  # compiles, checks, writes the file at exit
    assert first["installed"] and first["hooked"]
    (cache_file,) = (tmp_path / "drivenvh").glob("regex-*.marshal")
    second = probe(tmp_path)
    for report in (first, second):
        assert all(p["same"] and p["matches"] for p in report["patterns"]), report
    assert not any(p["from_file"] for p in first["patterns"])
    assert all(p["from_file"] for p in second["patterns"])
    assert cache_file.stat().st_size > 0


def test_an_unusable_cache_file_is_ignored_and_replaced(tmp_path):
    import marshal

    probe(tmp_path)
    (cache_file,) = (tmp_path / "drivenvh").glob("regex-*.marshal")
    key, entries = marshal.loads(cache_file.read_bytes())
    for broken in (b"not marshal data",
                   marshal.dumps(("another interpreter", entries)),
                   marshal.dumps((key, dict.fromkeys(entries, (0, [1, 2, 3], 0, {}, ()))))):   # invalid code
        cache_file.write_bytes(broken)
        report = probe(tmp_path)
        assert all(p["same"] and p["matches"] for p in report["patterns"]), report
    assert marshal.loads(cache_file.read_bytes())[0] == key     # replaced by a file of this interpreter


def test_the_cache_is_optional_and_a_read_only_home_only_costs_speed(tmp_path):
    off = probe(tmp_path, enabled=False)
    assert not off["installed"] and not off["hooked"] and not list(tmp_path.glob("drivenvh/regex-*"))
    home = tmp_path / "home"
    home.mkdir()
    (home / "drivenvh").write_text("")                     # the cache folder cannot be made (root writes anyway)
    report = probe(home)
    assert report["installed"] and all(p["same"] and p["matches"] for p in report["patterns"])


def test_the_python_api_compiles_as_python_does(tmp_path):
    code = ("import re, sys, drivenvh\nfrom drivenvh.scenario import load_scenario\n"
            "print(re._compiler.compile.__module__, 'drivenvh.cli._regex_cache' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "XDG_CACHE_HOME": str(tmp_path)}).stdout.split()
    assert out == ["re._compiler", "False"]
