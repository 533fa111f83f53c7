"""Wall timeline of one map command in this process: which thread ran what, when, and its CPU.

``python bench/bench_map_timeline.py [CLI args ...]`` (default: ``rattle
scenarios/rattle-baseline.yaml --rpm 700:6000:27``) runs the command through the CLI with timers
wrapped around the map's parts (build, linearise, on-set, kernel runs, metrics, series, the file's
deflate tasks, dataset writes, dimension scales, summary), then prints per part its calls, wall and
thread-CPU seconds, per thread its busy and idle time inside the map, and a coarse timeline.
Nothing here is a test; the timers cost a few microseconds a call.
"""

from __future__ import annotations

import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

T0 = time.perf_counter()
CPU0 = time.process_time()

EVENTS: list[tuple[str, str, float, float, float]] = []   # (thread, part, start, end, thread CPU)
_LOCK = threading.Lock()


def _wrap(module, name: str, part: str | None = None) -> None:
    fn = getattr(module, name, None)
    if fn is None:                  # a part another version of the code does not have
        return
    label = part or name

    def timed(*args, **kwargs):
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            end = time.perf_counter()
            with _LOCK:
                EVENTS.append((threading.current_thread().name, label, start - T0, end - T0,
                               time.thread_time() - cpu))

    setattr(module, name, timed)


def _wrap_generator(module, name: str, part: str) -> None:
    """A generator function: time each of its stages (next() calls) as ``part``."""
    fn = getattr(module, name)

    def staged(*args, **kwargs):
        inner = fn(*args, **kwargs)

        def gen():
            while True:
                start, cpu = time.perf_counter(), time.thread_time()
                try:
                    value = next(inner)
                except StopIteration as done:
                    _record(part, start, cpu)
                    return done.value
                _record(part, start, cpu)
                yield value
        return gen()

    setattr(module, name, staged)


def _record(part: str, start: float, cpu: float) -> None:
    end = time.perf_counter()
    with _LOCK:
        EVENTS.append((threading.current_thread().name, part, start - T0, end - T0, time.thread_time() - cpu))


def main(argv: list[str]) -> None:
    args = argv or ["rattle", "scenarios/rattle-baseline.yaml", "--rpm", "700:6000:27"]
    import drivenvh.cli as cli_pkg
    from drivenvh.io import chunks, dims, hdf5, result_file
    from drivenvh.runners import rattle

    t_import = time.perf_counter() - T0
    for name in ("build_system", "linearise", "onset_analysis", "linear_analyses", "_simulate", "_pair_metrics",
                 "_series_datasets", "_store_series"):
        _wrap(rattle, name)
    _wrap_generator(rattle, "_rattle_speed", "speed stage (all)")
    _wrap(chunks, "pack_chunks", "deflate task")
    for name in ("write_dataset", "write_summary", "attach_scales", "_packer", "compresses"):
        _wrap(hdf5, name)
    _wrap(result_file, "write_result_file", "write_result_file (all)")
    _wrap(dims, "plan_dimensions")
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "map.h5")
        start = time.perf_counter()
        try:
            cli_pkg.app([*args, "-q", "-o", out, "--force"], standalone_mode=False)
        except SystemExit:
            pass
        end = time.perf_counter()
        size = Path(out).stat().st_size if Path(out).exists() else 0
    last_kernel = max((e for _, part, _, e, _ in EVENTS if part == "_simulate"), default=end - T0)
    first_kernel = min((s for _, part, s, _, _ in EVENTS if part == "_simulate"), default=0.0)
    print(f"imports {t_import:.3f} s; command {end - start:.3f} s wall; process CPU {time.process_time() - CPU0:.3f} s;"
          f" total wall {end - T0:.3f} s; file {size / 1e6:.2f} MB")
    print(f"before the first kernel run {first_kernel:.3f} s; after the last one (the serial tail) "
          f"{end - T0 - last_kernel:.3f} s")
    parts: dict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0])
    threads: dict[str, list[float]] = defaultdict(lambda: [1e9, 0.0, 0.0])
    for thread, part, s, e, cpu in EVENTS:
        p = parts[part]
        p[0] += 1
        p[1] += e - s
        p[2] += cpu
    print(f"{'part':32s} {'calls':>6s} {'wall s':>8s} {'CPU s':>8s}")
    for part, (n, wall, cpu) in sorted(parts.items(), key=lambda kv: -kv[1][2]):
        print(f"{part:32s} {n:6d} {wall:8.3f} {cpu:8.3f}")
    # per thread: span of its stage / deflate events
    leaf = {"speed stage (all)", "deflate task"}
    for thread, part, s, e, cpu in EVENTS:
        if part in leaf:
            t = threads[thread]
            t[0] = min(t[0], s)
            t[1] = max(t[1], e)
            t[2] += e - s
    print("thread                 first     last   busy(wall)")
    for thread, (first, last, busy) in sorted(threads.items()):
        print(f"{thread:20s} {first:8.3f} {last:8.3f} {busy:8.3f}")
    # coarse timeline: 50 ms bins, one char per bin per thread
    bins = 0.05
    n = int((end - T0) / bins) + 1
    rows: dict[str, list[str]] = {}
    code = {"_simulate": "K", "deflate task": "z", "write_dataset": "w", "build_system": "b", "linearise": "l",
            "onset_analysis": "o", "linear_analyses": "a", "_pair_metrics": "m", "_series_datasets": "s",
            "attach_scales": "d", "write_summary": "S", "_store_series": "s"}
    for thread, part, s, e, _ in sorted(EVENTS, key=lambda ev: ev[3] - ev[2], reverse=True):
        c = code.get(part)
        if c is None:
            continue
        row = rows.setdefault(thread, ["."] * n)
        for k in range(int(s / bins), min(n, int(e / bins) + 1)):
            row[k] = c
    print(f"timeline, {bins * 1000:.0f} ms a character, t=0 at interpreter start:")
    for thread, row in sorted(rows.items()):
        print(f"{thread[:16]:16s} {''.join(row)}")


if __name__ == "__main__":
    main(sys.argv[1:])
