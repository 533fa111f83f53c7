"""The AOT build's concurrent compile: every kernel emitted once, this process's order kept, ``jobs`` respected."""

from __future__ import annotations

import subprocess

import pytest

from drivenvh.solvers import build_aot


class FakeProcess:
    """A subprocess that exits after ``polls`` polls with ``code``."""

    def __init__(self, polls: int, code: int = 0) -> None:
        self.polls, self.code, self.killed = polls, code, False

    def poll(self) -> int | None:
        self.polls -= 1
        return self.code if self.polls <= 0 or self.killed else None

    def wait(self) -> int:
        return self.code

    def kill(self) -> None:
        self.killed = True


class FakeCache:
    def __init__(self) -> None:
        self.cleaned = False

    def cleanup(self) -> None:
        self.cleaned = True


def _fake(monkeypatch: pytest.MonkeyPatch, polls: dict[str, int], codes: dict[str, int] | None = None):
    """Replace the compilers by fakes; returns the log of events and the started jobs."""
    log: list[tuple[str, str, int]] = []
    started: list[tuple] = []

    def start(name, build_dir, settings):
        job = (name, FakeProcess(polls[name], (codes or {}).get(name, 0)), FakeCache(), None, ["x", name])
        started.append(job)
        running = sum(1 for j in started if j[1].polls > 0 and not j[1].killed)
        log.append(("start", name, running))
        return job

    def finish(job):
        name, process, cache, _, cmd = job
        cache.cleanup()
        if process.wait() != 0:
            raise subprocess.CalledProcessError(process.code, cmd)
        return f"ir {name}", f"entry {name}", ["float64"]

    monkeypatch.setattr(build_aot, "_start_ir", start)
    monkeypatch.setattr(build_aot, "_finish_ir", finish)
    def local(name):
        log.append(("local", name, sum(1 for j in started if j[1].polls > 0 and not j[1].killed)))
        return f"ir {name}", f"entry {name}", ["float64"]

    monkeypatch.setattr(build_aot, "_kernel_ir", local)
    monkeypatch.setattr(build_aot.time, "sleep", lambda s: None)
    return log, started


@pytest.mark.parametrize("jobs", [1, 2, 3])
def test_every_kernel_emitted_once_local_order_kept_and_jobs_respected(monkeypatch, tmp_path, jobs) -> None:
    settings = {"s1": {"A": "1"}, "s2": {"B": "2"}, "s3": {"C": "3"}}
    log, started = _fake(monkeypatch, {"s1": 7, "s2": 2, "s3": 3})
    emitted: list[str] = []
    build_aot._compile_concurrently(["l1", "l2", "l3"], settings,
                                    lambda name, ir, entry, c_params: emitted.append(name)
                                    if (ir, entry) == (f"ir {name}", f"entry {name}") else None,
                                    tmp_path, jobs)
    assert sorted(emitted) == ["l1", "l2", "l3", "s1", "s2", "s3"]
    assert [n for n in emitted if n.startswith("l")] == ["l1", "l2", "l3"]
    assert all(job[2].cleaned for job in started)
    # subprocesses running at once: jobs - 1 beside this process's compiles, up to jobs once it has finished
    assert max(running for kind, _, running in log if kind == "local") == jobs - 1
    # jobs=1: one at a time; jobs=2: s2 and s3 start beside s1 after the local kernels; jobs=3: all started earlier
    assert max(running for _, _, running in log) == {1: 1, 2: 2, 3: 2}[jobs]
    if jobs == 1:           # one after the other: every subprocess starts after the local kernels
        assert emitted[:3] == ["l1", "l2", "l3"]
    else:                   # the first subprocess starts before this process compiles anything
        assert log[0] == ("start", "s1", 1)


def test_a_failed_subprocess_raises_and_stops_the_others(monkeypatch, tmp_path) -> None:
    settings = {"bad": {}, "slow": {}}
    _, started = _fake(monkeypatch, {"bad": 1, "slow": 10**6}, {"bad": 3})
    with pytest.raises(subprocess.CalledProcessError):
        build_aot._compile_concurrently([], settings, lambda *a: None, tmp_path, 2)
    slow = [job for job in started if job[0] == "slow"]
    assert slow and slow[0][1].killed and slow[0][2].cleaned


def test_jobs_from_the_environment(monkeypatch) -> None:
    monkeypatch.setenv("DRIVENVH_AOT_JOBS", "1")
    assert build_aot._jobs() == 1
    monkeypatch.setenv("DRIVENVH_AOT_JOBS", "0")
    assert build_aot._jobs() == 1
    monkeypatch.delenv("DRIVENVH_AOT_JOBS")
    assert build_aot._jobs() >= 1
