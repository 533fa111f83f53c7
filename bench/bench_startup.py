#!/usr/bin/env python3
"""Start-up benchmark: whole-process time of drivenvh commands and import time per top-level module.

For one Python environment (default: the running one; ``--python`` picks another venv, e.g. one
made by ``pip install .``), in separate processes, median of ``--repeats``:

* the interpreter floor ``python -c pass`` and the dependency floor (numpy, pydantic, yaml, h5py,
  typer imported, nothing else);
* the whole process of ``drivenvh rattle bench/r1.yaml -q``, ``drivenvh tipin bench/t1.yaml -q`` and
  ``drivenvh engine scenarios/engine-i4-gasoline.yaml -q`` (wall and CPU = user + sys), with the
  kernel backend the environment uses (``aot`` = compiled at install time, ``jit`` = numba);
* ``python -X importtime`` of the rattle command: cumulative import time of every top-level module
  (the modules a command pulls in directly, e.g. ``numpy``, ``pydantic``, ``drivenvh.cli``),
  largest first;
* ``python -X importtime`` of every command, the self time of each imported module summed per
  top-level package (``numpy``, ``pydantic``, ``h5py``, ... and drivenvh per subpackage,
  ``drivenvh.scenario``, ``drivenvh.cli``, ...): where each command's import time goes, nested
  imports counted once, under the package that defines them, and the rest of the process (the run
  itself) as whole-process CPU minus the import sum;
* with ``--instructions`` (needs valgrind), the instructions each process executes (callgrind):
  independent of the machine's load, so a change of a few percent shows in one run even on a busy
  machine. ``import drivenvh.cli`` (the import phase every command shares) is counted too: a
  process that calls a compiled kernel gets no count when the kernel uses vector instructions
  valgrind cannot execute (AOT kernels are built for the installing CPU).

``--env LABEL=PYTHON`` (repeatable) measures several environments in one run instead, e.g. each
install path before and after a change: the processes are interleaved (round after round, every
environment runs every command once), so a change of the machine's load hits all of them alike,
and one table gives the median wall and CPU time per environment and command.

Not a test: nothing is asserted.  On a shared machine compare CPU times and ratios within one run.

Usage::

    python bench/bench_startup.py [--python .venv/bin/python] [--repeats 5] [--top 15] [--instructions]
    python bench/bench_startup.py --env before=/tmp/a/bin/python --env after=.venv/bin/python --repeats 10
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

COMMANDS = {
    "rattle R1": ["rattle", str(ROOT / "bench/r1.yaml"), "-q"],
    "tipin T1": ["tipin", str(ROOT / "bench/t1.yaml"), "-q"],
    "engine example": ["engine", str(ROOT / "scenarios/engine-i4-gasoline.yaml"), "-q"],
}
"""Label -> drivenvh arguments (each writes its result file into a scratch folder)."""

DEPENDENCIES = ("import os; os.environ.setdefault('OPENBLAS_NUM_THREADS', '1'); "
                "import numpy, pydantic, yaml, h5py, typer, typer._adapters")
"""The third-party imports every command needs (the floor below which drivenvh cannot start), with
OpenBLAS on one thread as the CLI starts it (cli/_blas.py): otherwise numpy's thread pool adds CPU
the commands do not spend, and "CPU minus imports" can come out negative."""


def run_child(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Wall and CPU (user + sys, from ``getrusage(RUSAGE_CHILDREN)`` deltas) time of one process, stderr. [s]"""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    # a user's environment: .pyc files are written (the development shell may forbid it)
    child_env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    # outside the source tree: `python -m` puts the working directory first on sys.path, which would
    # import this checkout instead of the environment's installed drivenvh
    proc = subprocess.run(cmd, cwd=tempfile.gettempdir(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          env={**child_env, **(env or {})}, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.decode()[-400:]}")
    return wall, cpu, proc.stderr.decode()


def import_times(lines: list[str]) -> dict[str, float]:
    """Cumulative import time of each top-level module from ``-X importtime`` output. [s]"""
    out: dict[str, float] = {}
    for line in lines:
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        _, cum, name = line.split("|", 2)
        if name.startswith(" ") and not name.startswith("  "):  # one space: top level
            out[name.strip()] = out.get(name.strip(), 0.0) + float(cum) * 1e-6
    return out


def package_of(module: str) -> str:
    """The package a module's import time is summed under: its top-level package, or for drivenvh
    its subpackage (``drivenvh.scenario.model`` -> ``drivenvh.scenario``)."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "drivenvh" and len(parts) > 1 else parts[0]


def self_times_by_package(lines: list[str]) -> dict[str, float]:
    """Self import time of every module from ``-X importtime`` output, summed per :func:`package_of`. [s]"""
    out: dict[str, float] = defaultdict(float)
    for line in lines:
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        own, _, name = line.split("|", 2)
        out[package_of(name.strip())] += float(own.split(":")[1]) * 1e-6
    return dict(out)


def instructions(cmd: list[str]) -> int | None:
    """Instructions the process ``cmd`` executes (valgrind callgrind), None without valgrind. [-]"""
    import re
    import shutil
    import signal

    if shutil.which("valgrind") is None:
        return None
    proc = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *cmd],
                          cwd=tempfile.gettempdir(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          # one hash seed: string hashing varies the count by ~2 % from process to process
                          env={**{k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"},
                               "PYTHONHASHSEED": "0"},
                          text=True, check=False)
    found = re.search(r"Collected : (\d+)", proc.stderr)
    if proc.returncode == -signal.SIGILL:
        # kernels compiled for this CPU's vector extensions (AOT, or numba's JIT) use instructions
        # valgrind cannot execute: no count for a process that runs one
        return None
    if proc.returncode != 0 or found is None:
        raise RuntimeError(f"{' '.join(cmd)} under valgrind exited {proc.returncode}: {proc.stderr[-400:]}")
    return int(found.group(1))


def package_tables(py: Path, repeats: int, top: int, cpu: dict[str, float], tmp: str, label: str = "") -> dict:
    """Per command: median ``-X importtime`` self time per package, printed largest first; ``cpu``
    (label -> whole-process CPU) gives the rest of the process next to the import sum."""
    tables: dict[str, dict[str, float]] = {}
    for what, args in COMMANDS.items():
        samples: dict[str, list[float]] = defaultdict(list)
        cmd = [str(py), "-X", "importtime", "-m", "drivenvh", *args, "-o", str(Path(tmp) / f"{label}pkg-{args[0]}.h5")]
        for _ in range(max(3, repeats // 2)):
            _, _, err = run_child(cmd)
            for name, value in self_times_by_package(err.splitlines()).items():
                samples[name].append(value)
        tables[what] = {name: statistics.median(v) for name, v in samples.items()}
        total = sum(tables[what].values())
        rest = f", rest of the process {1e3 * (cpu[what] - total):.0f} ms (CPU minus imports)" if what in cpu else ""
        print(f"== {label}`drivenvh {args[0]}`: import time per package, self times summed "
              f"(sum {1e3 * total:.0f} ms{rest})")
        ranked = sorted(tables[what].items(), key=lambda kv: -kv[1])
        for name, value in ranked[:top]:
            print(f"  {name:<28} {1e3 * value:7.1f} ms")
        print(f"  {'(' + str(len(ranked) - min(top, len(ranked))) + ' more)':<28} "
              f"{1e3 * sum(v for _, v in ranked[top:]):7.1f} ms")
    return tables


def instruction_table(envs: dict[str, Path], tmp: str) -> dict[str, dict[str, int | None]]:
    """Instructions of ``python -c pass``, the dependency imports and each command, per environment."""
    out: dict[str, dict[str, int | None]] = {}
    for env_label, py in envs.items():
        row: dict[str, int | None] = {"python -c pass": instructions([str(py), "-c", "pass"]),
                                      "import deps only": instructions([str(py), "-c", DEPENDENCIES]),
                                      "import drivenvh.cli": instructions([str(py), "-c", "import drivenvh.cli"])}
        for what, args in COMMANDS.items():
            row[what] = instructions([*drivenvh_exe(py), *args, "-o", str(Path(tmp) / f"{env_label}-ir-{args[0]}.h5")])
        out[env_label] = row
    labels = list(next(iter(out.values())))
    print("== instructions per process (valgrind callgrind, independent of the load) [10^6]")
    width = max(len(k) for k in envs) + 2
    print(f"{'environment':<{width}}" + "".join(f"{w:>18}" for w in labels))
    for env_label, row in out.items():
        print(f"{env_label:<{width}}" + "".join(f"{v / 1e6:>18.0f}" if v is not None else f"{'n/a':>18}"
                                               for v in row.values()))
    print("  (n/a: the process runs a kernel compiled for this CPU's vector extensions, which valgrind "
          "cannot execute)")
    return out


def drivenvh_exe(python: Path) -> list[str]:
    return [str(python), "-m", "drivenvh"]


def backend_of(py: Path) -> str:
    """The rattle kernel backend of an environment (``aot`` or ``jit``)."""
    return subprocess.run([str(py), "-c", "from drivenvh.solvers import kernel_backend as k; print(k())"],
                          cwd=tempfile.gettempdir(), capture_output=True, text=True, check=True).stdout.strip()


def compare(envs: dict[str, Path], repeats: int, top: int, count_instructions: bool = False) -> dict:
    """Interleaved whole-process times of every command in every environment, then imports per env."""
    labels = ["python -c pass", "import deps only", *COMMANDS]
    backends = {label: backend_of(py) for label, py in envs.items()}
    runs: dict[tuple[str, str], list[tuple[float, float]]] = defaultdict(list)
    imports: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        def command(py: Path, env_label: str, what: str) -> list[str]:
            if what == "python -c pass":
                return [str(py), "-c", "pass"]
            if what == "import deps only":
                return [str(py), "-c", DEPENDENCIES]
            args = COMMANDS[what]
            return [*drivenvh_exe(py), *args, "-o", str(Path(tmp) / f"{env_label}-{args[0]}.h5")]

        for env_label, py in envs.items():          # warm-up: .pyc files, page cache
            for what in labels:
                run_child(command(py, env_label, what))
        for _ in range(repeats):
            for env_label, py in envs.items():
                for what in labels:
                    wall, cpu, _ = run_child(command(py, env_label, what))
                    runs[(env_label, what)].append((wall, cpu))
        for env_label, py in envs.items():
            per_module: dict[str, list[float]] = defaultdict(list)
            cmd = [str(py), "-X", "importtime", "-m", "drivenvh", *COMMANDS["rattle R1"],
                   "-o", str(Path(tmp) / f"{env_label}-imports.h5")]
            for _ in range(max(3, repeats // 2)):
                _, _, err = run_child(cmd)
                for name, value in import_times(err.splitlines()).items():
                    per_module[name].append(value)
            imports[env_label] = {name: statistics.median(v) for name, v in per_module.items()}
        med = {key: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
               for key, v in runs.items()}
        packages = {env_label: package_tables(py, repeats, top, {w: med[(env_label, w)][1] for w in COMMANDS},
                                              tmp, f"{env_label}: ") for env_label, py in envs.items()}
        counted = instruction_table(envs, tmp) if count_instructions else {}
    print(f"== start-up, median of {repeats} interleaved processes per figure: wall [s] (CPU [s])")
    width = max(len(k) for k in envs) + 2
    print(f"{'environment':<{width}} {'backend':<8}" + "".join(f"{w:>20}" for w in labels))
    for env_label in envs:
        cells = "".join(f"{med[(env_label, w)][0]:>12.3f} ({med[(env_label, w)][1]:.3f})" for w in labels)
        print(f"{env_label:<{width}} {backends[env_label]:<8}{cells}")
    for env_label, modules in imports.items():
        total = sum(modules.values())
        print(f"== import time per top-level module, {env_label}, `drivenvh rattle bench/r1.yaml -q` "
              f"(sum {1e3 * total:.0f} ms)")
        for name, value in sorted(modules.items(), key=lambda kv: -kv[1])[:top]:
            print(f"  {name:<40} {1e3 * value:8.1f} ms")
    return {env_label: {"backend": backends[env_label], "python": str(envs[env_label]),
                        "processes": {w: med[(env_label, w)] for w in labels}, "imports": imports[env_label],
                        "packages": packages[env_label], "instructions": counted.get(env_label)}
            for env_label in envs}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--python", type=Path, default=Path(sys.executable), help="interpreter of the environment")
    ap.add_argument("--env", action="append", default=[], metavar="LABEL=PYTHON",
                    help="compare environments (repeatable): interleaved runs, one table")
    ap.add_argument("--repeats", type=int, default=5, help="processes per figure (median)")
    ap.add_argument("--top", type=int, default=15, help="top-level modules listed")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    ap.add_argument("--instructions", action="store_true",
                    help="also count each process's instructions with valgrind (slow: ~1 min per process)")
    a = ap.parse_args(argv)
    if a.env:
        envs = dict(item.split("=", 1) for item in a.env)
        out = compare({k: Path(v) for k, v in envs.items()}, a.repeats, a.top, a.instructions)
        if a.json is not None:
            import json

            a.json.write_text(json.dumps(out, indent=1))
        return out

    py = a.python
    backend = backend_of(py)
    print(f"== start-up, {py} (rattle kernel backend: {backend}), median of {a.repeats} processes")
    results: dict[str, tuple[float, float]] = {}
    floor = [run_child([str(py), "-c", "pass"]) for _ in range(a.repeats)]
    results["python -c pass"] = (statistics.median(w for w, _, _ in floor), statistics.median(c for _, c, _ in floor))
    deps = [run_child([str(py), "-c", DEPENDENCIES]) for _ in range(a.repeats)]
    results["import deps only"] = (statistics.median(w for w, _, _ in deps), statistics.median(c for _, c, _ in deps))
    with tempfile.TemporaryDirectory() as tmp:
        for label, args in COMMANDS.items():
            cmd = [*drivenvh_exe(py), *args, "-o", str(Path(tmp) / f"{args[0]}.h5")]
            run_child(cmd)  # warm-up: .pyc files, numba cache, page cache
            runs = [run_child(cmd) for _ in range(a.repeats)]
            results[label] = (statistics.median(w for w, _, _ in runs), statistics.median(c for _, c, _ in runs))
        print(f"{'process':<20} {'wall [s]':>9} {'CPU [s]':>9}")
        for label, (w, c) in results.items():
            print(f"{label:<20} {w:9.3f} {c:9.3f}")

        per_module: dict[str, list[float]] = defaultdict(list)
        cmd = [str(py), "-X", "importtime", "-m", "drivenvh", *COMMANDS["rattle R1"],
               "-o", str(Path(tmp) / "imports.h5")]
        for _ in range(a.repeats):
            _, _, err = run_child(cmd)
            for name, value in import_times(err.splitlines()).items():
                per_module[name].append(value)
        packages = package_tables(py, a.repeats, a.top, {w: results[w][1] for w in COMMANDS}, tmp)
        counted = instruction_table({"this environment": py}, tmp)["this environment"] if a.instructions else None
    med = {name: statistics.median(v) for name, v in per_module.items()}
    total = sum(med.values())
    print(f"== import time per top-level module, `drivenvh rattle bench/r1.yaml -q` (sum {1e3 * total:.0f} ms)")
    for name, value in sorted(med.items(), key=lambda kv: -kv[1])[:a.top]:
        print(f"{name:<40} {1e3 * value:8.1f} ms")
    return {"backend": backend, "processes": results, "imports": med, "packages": packages,
            "instructions": counted}


if __name__ == "__main__":
    main()
