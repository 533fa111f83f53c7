"""Speed maps in worker processes give exactly the serial result (drivenvh/runners/speed_pool.py).

The checks run in a fresh process: the pool forks only while the calling process has a single
thread, and a test session may have left threads behind (it then runs serially, by design).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drivenvh.runners.rattle import run_rattle
from drivenvh.runners.speed_pool import map_speeds, map_stages, speed_jobs
from drivenvh.runners.threshold import run_threshold
from drivenvh.scenario.loader import load_scenario
from drivenvh.units import RPM_TO_RAD_PER_S

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
SHORT = ("simulation.duration=0.25 s", "simulation.settle=0.15 s", "simulation.output_step=1 ms")
SPEEDS = [700 * RPM_TO_RAD_PER_S, 1100 * RPM_TO_RAD_PER_S, 2500 * RPM_TO_RAD_PER_S]

def _same(a, b) -> None:
    """Two RunResults equal to the bit, in the same insertion order."""
    assert list(a.metrics) == list(b.metrics)
    for name, m in a.metrics.items():
        n = b.metrics[name]
        assert (m.unit, m.description) == (n.unit, n.description), name
        if isinstance(m.value, float) and np.isnan(m.value):
            assert np.isnan(n.value), name
        else:
            assert m.value == n.value, name
    assert list(a.datasets) == list(b.datasets)
    for name, d in a.datasets.items():
        np.testing.assert_array_equal(d.data, b.datasets[name].data, err_msg=name)
        assert d.attrs == b.datasets[name].attrs, name
    assert [(t.title, t.columns) for t in a.tables] == [(t.title, t.columns) for t in b.tables]
    for ta, tb in zip(a.tables, b.tables, strict=True):
        np.testing.assert_array_equal(np.array(ta.rows, dtype=object), np.array(tb.rows, dtype=object))
    assert (a.success, a.message, a.warnings, a.group_attrs) == (b.success, b.message, b.warnings, b.group_attrs)


def check_rattle_map_in_workers_equals_serial():
    spec = load_scenario(SCENARIOS / "rattle-baseline.yaml", SHORT)
    serial = run_rattle(spec, base_dir=SCENARIOS, speeds=SPEEDS, jobs=1)
    parallel = run_rattle(spec, base_dir=SCENARIOS, speeds=SPEEDS, jobs=2)
    assert len([k for k in serial.metrics if k.endswith(".speed")]) == 3
    _same(serial, parallel)


def check_threshold_map_in_workers_equals_serial():
    spec = load_scenario(SCENARIOS / "rattle-baseline.yaml", SHORT)
    serial = run_threshold(spec, base_dir=SCENARIOS, speeds=SPEEDS, jobs=1)
    parallel = run_threshold(spec, base_dir=SCENARIOS, speeds=SPEEDS, jobs=2)
    assert serial.datasets["map/drag_threshold"].data.shape[0] == 3
    _same(serial, parallel)


def _pid_and_square(i: int, speed: float) -> tuple[int, float]:
    return os.getpid(), speed * speed


def check_map_speeds_uses_workers_keeps_order_and_raises():
    out = map_speeds(_pid_and_square, [1.0, 2.0, 3.0, 4.0], jobs=2)
    assert [v for _, v in out] == [1.0, 4.0, 9.0, 16.0]
    assert os.getpid() not in {p for p, _ in out}
    assert map_speeds(_pid_and_square, [3.0], jobs=2) == [(os.getpid(), 9.0)]     # one speed: no pool

    def failing(i: int, speed: float) -> float:
        if i == 1:
            raise ValueError(f"speed {speed} refused")
        return speed

    with pytest.raises(ValueError, match="speed 2.0 refused"):
        map_speeds(failing, [1.0, 2.0, 3.0], jobs=2)


def _thread_and_square(i: int, speed: float) -> tuple[int, float]:
    import threading

    return threading.get_ident(), speed * speed


def check_threaded_map_keeps_order_and_raises():
    import threading

    out = map_speeds(_thread_and_square, [1.0, 2.0, 3.0, 4.0], jobs=2, threads=True)
    assert [v for _, v in out] == [1.0, 4.0, 9.0, 16.0]
    assert threading.get_ident() not in {t for t, _ in out}
    assert {os.getpid()} == {p for p, _ in map_speeds(_pid_and_square, [1.0, 2.0], jobs=2, threads=True)}

    def failing(i: int, speed: float) -> float:
        if i == 1:
            raise ValueError(f"speed {speed} refused")
        return speed

    with pytest.raises(ValueError, match="speed 2.0 refused"):
        map_speeds(failing, [1.0, 2.0, 3.0], jobs=2, threads=True)


def check_staged_map_queues_later_stages_behind_new_speeds_and_keeps_order():
    import threading

    log: list[tuple[int, str]] = []
    lock = threading.Lock()

    def staged(i: int, speed: float):
        with lock:
            log.append((i, "first"))
        yield
        with lock:
            log.append((i, "second"))
        if i == 4:
            raise ValueError(f"speed {speed} failed in its second stage")
        return speed * speed

    speeds = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert map_stages(staged, speeds[:4], jobs=2, threads=True) == [1.0, 4.0, 9.0, 16.0]
    # the second stages run after every first stage but those started last: no worker idles at the end
    assert [stage for _, stage in log[:3]] == ["first"] * 3
    assert sorted(log) == sorted([(i, s) for i in range(4) for s in ("first", "second")])
    assert map_stages(staged, speeds[:4], jobs=1) == [1.0, 4.0, 9.0, 16.0]       # serial: same
    log.clear()
    with pytest.raises(ValueError, match="speed 5.0 failed"):
        map_stages(staged, speeds, jobs=2, threads=True)
    assert {(i, "second") for i in range(4)} <= set(log)       # the lower speeds finished, as in order
    assert map_stages(staged, speeds[:3], jobs=2) == [1.0, 4.0, 9.0]             # worker processes


class _Stop(Exception):
    pass


def check_threaded_map_stops_at_once_on_a_signal():
    # the calling thread is interrupted while a speed is still running: the map raises without
    # waiting for that speed (which is released only afterwards, or by the fallback timer)
    import signal
    import threading

    release = threading.Event()
    events: list[str] = []

    def slow(i: int, speed: float) -> float:
        release.wait(60.0)
        events.append(f"speed {i} returned")
        return speed

    def on_signal(signum, frame):
        raise _Stop

    previous = signal.signal(signal.SIGUSR1, on_signal)
    threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGUSR1)).start()
    fallback = threading.Timer(30.0, release.set)
    fallback.start()
    try:
        with pytest.raises(_Stop):
            map_speeds(slow, [1.0, 2.0, 3.0], jobs=2, threads=True)
        events.append("map interrupted")
    finally:
        signal.signal(signal.SIGUSR1, previous)
        release.set()
        fallback.cancel()
    assert events[0] == "map interrupted", events


def check_cli_jobs_option(tmp: Path) -> None:
    import json

    from typer.testing import CliRunner

    from drivenvh.cli import app

    out = {}
    for jobs in ("1", "2"):
        args = ["threshold", str(SCENARIOS / "rattle-baseline.yaml"), "--rpm", "700:900:2", "-j", jobs, "--json",
                "-o", str(tmp / f"t{jobs}.h5"), *[a for s in SHORT for a in ("--set", s)]]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output
        out[jobs] = json.loads(result.stdout)["metrics"]
    assert out["1"] == out["2"] and any(k.endswith("drag_threshold") for k in out["1"])


def test_threads_serve_any_caller_but_not_a_worker_thread():
    import threading

    cores = len(os.sched_getaffinity(0))
    assert speed_jobs(3, 2, threads=True) == min(2, cores)     # other threads alive: threads still fine
    seen = []
    worker = threading.Thread(target=lambda: seen.append(speed_jobs(3, 2, threads=True)))
    worker.start()
    worker.join()
    assert seen == [1]            # a map called from a sweep's worker thread runs serially


def test_speed_maps_in_worker_processes():
    proc = subprocess.run([sys.executable, __file__], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert proc.stdout.split()[-1] == "ok"


if __name__ == "__main__":
    assert speed_jobs(3, 2) == 2, "a fresh process forks its speed workers"
    check_map_speeds_uses_workers_keeps_order_and_raises()
    check_threaded_map_keeps_order_and_raises()
    check_threaded_map_stops_at_once_on_a_signal()
    check_staged_map_queues_later_stages_behind_new_speeds_and_keeps_order()
    check_rattle_map_in_workers_equals_serial()
    check_threshold_map_in_workers_equals_serial()
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        check_cli_jobs_option(Path(folder))
    print("ok")
