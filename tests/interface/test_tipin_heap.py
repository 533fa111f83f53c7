"""The tip-in runner keeps freed heap memory mapped between calls (drivenvh/runners/tipin_heap.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from drivenvh.runners import tipin_heap

ROOT = Path(__file__).resolve().parents[2]

# repeated from-scratch T1 calls in one process; prints the minor page faults of the last three
CALLS = """
import resource, sys
from pathlib import Path
from drivenvh.runners.tipin import run_tipin
from drivenvh.scenario import load_scenario
bench = Path(sys.argv[1])
spec = load_scenario(bench / "t1.yaml")
for _ in range(3):
    run_tipin(spec, base_dir=bench)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(3):
    run_tipin(spec, base_dir=bench)
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(env_extra: dict[str, str]) -> int:
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("MALLOC_TOP_PAD_", "GLIBC_TUNABLES")}
    env.update(env_extra)
    out = subprocess.run([sys.executable, "-c", CALLS, str(ROOT / "bench")], capture_output=True, text=True,
                         env=env, check=True)
    return int(out.stdout.split()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_repeated_calls_fault_no_pages_in():
    # each call writes about 1.3 MB of new series (330 pages); with the top of the heap returned to
    # the system after every call, each one faulted ~130 of them in again. The user's own glibc
    # setting (here: no pad at all) is left in charge, so the same calls fault them in again.
    kept = _faults({})
    trimmed = _faults({"MALLOC_TOP_PAD_": "0"})
    assert kept < 60 < 200 < trimmed


def test_user_setting_stays_in_charge(monkeypatch):
    monkeypatch.setattr(tipin_heap, "_done", [])
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.top_pad=0")
    assert tipin_heap.keep_freed_heap() is False
    monkeypatch.delenv("GLIBC_TUNABLES")
    assert tipin_heap.keep_freed_heap() is False   # once per process: the first call decided
