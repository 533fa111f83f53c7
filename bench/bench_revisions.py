#!/usr/bin/env python3
"""Old against new revision in one run: the same cases, timed in alternation on the same machine.

The ``--old`` revision is checked out into a temporary git worktree and installed the way that
revision installs itself (``make install`` of its own Makefile: a venv in the worktree, its AOT
build if it had one). The new side is this working tree with its ``.venv`` (or ``--new REV``,
prepared like the old one). Each side runs a worker process (this file with ``--worker``, started by
the side's own interpreter in the side's root) that times the side's own code:

* R1, R2: one ``bench/bench_rattle.py::run_kernel(case, system)`` call of that revision (its
  ``TorsionalSystem`` built from ``bench/baseline.py``'s MODEL.md numbers; static state, 3 s
  kernel run, metrics);
* T1 warm: ``run_tipin`` on the revision's ``bench/t1.yaml`` with its plant-level caches filled
  (module dicts in old revisions, a ``cache=BoundedCache`` argument in new ones); T1 from scratch:
  the same call with those caches emptied (old: ``_CACHE``/``_GRID`` cleared; new: no cache passed);
* start-up: the whole process ``drivenvh rattle bench/r1.yaml -q`` and ``drivenvh tipin
  bench/t1.yaml -q`` (wall, and CPU = user + sys of the child from ``wait4``).

A round times every case on both sides, the order of the sides alternating (AB, BA, AB, ...), so a
load change on the shared machine hits both. The scipy baselines (``bench/baseline.py`` R1, R2
and ``bench_tipin.scipy_t1`` plain + precomp; R1 also as a whole process) run in a third worker
(new side's interpreter) spread over the rounds. Printed: per case the medians of both sides, the
ratio of each to the baseline median, and new/old as the median of the per-round paired ratios with
its interquartile range; tables of wall time and of the process's CPU time (every thread: the rattle
kernel's worker thread, BLAS threads; ``--json`` also keeps the calling thread's). The inputs of both sides
are compared first (YAML contents without ``description``) and the metrics of both sides are printed
next to each other.

Usage (niced on a shared machine; ~10-20 min with the default rounds)::

    nice -n 15 python bench/bench_revisions.py --old 33b2a8f [--rounds 15] [--workdir /tmp/keep]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
IN_PROCESS = {"R1": 3, "R2": 2, "T1 warm": 10, "T1 from scratch": 10}  # case -> calls per side per round
STARTUP = {"start-up rattle R1": ["rattle", "bench/r1.yaml", "-q"],
           "start-up tipin T1": ["tipin", "bench/t1.yaml", "-q"]}
BASELINE_OF = {"R1": "B_R1", "R2": "B_R2", "T1 warm": "B_T1", "T1 from scratch": "B_T1",
               "start-up rattle R1": "B_R1_process"}
INPUTS = ("bench/r1.yaml", "bench/r2.yaml", "bench/t1.yaml")


# --------------------------------------------------------------------------------------------
# worker: runs inside one revision's interpreter, imports only that revision's drivenvh


def _worker(root: Path) -> None:
    """Answer one JSON command per stdin line with one JSON line: timings of this revision's code."""
    sys.path[:] = [p for p in sys.path if p and Path(p).resolve() != HERE]
    sys.path.insert(0, str(root / "bench"))
    os.chdir(root)

    def timed(fn, n: int) -> dict:
        walls, cpus, threads, out = [], [], [], None
        for _ in range(n):
            c0, t0, w0 = time.process_time(), time.thread_time(), time.perf_counter()
            out = fn()
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
            threads.append(time.thread_time() - t0)
        return {"wall": walls, "cpu": cpus, "thread": threads, "check": out}

    # each maker imports and builds its inputs (untimed) and returns the call that is timed
    def rattle(case: str):
        import bench_rattle

        system = bench_rattle.build_system(case)

        def call():
            m = bench_rattle.run_kernel(case, system)[2]
            return {"peak": m["peak"], "impacts per cycle": m["ipc"]}
        return call

    def tipin(warm: bool):
        import importlib
        import inspect

        from drivenvh.runners import tipin as T
        from drivenvh.scenario import load_scenario

        spec = load_scenario(root / "bench" / "t1.yaml")
        kwargs = {}
        if "cache" in inspect.signature(T.run_tipin).parameters:
            if warm:
                from drivenvh.cache import BoundedCache

                kwargs["cache"] = BoundedCache()
        caches = []  # module-level plant caches of revisions without `cache=`, emptied "from scratch"
        if not warm and "cache" not in kwargs:
            for module in ("drivenvh.runners.tipin", "drivenvh.assembly.tipin", "drivenvh.runners.tipin_chain"):
                try:
                    mod = importlib.import_module(module)
                except ImportError:
                    continue
                caches += [getattr(mod, name) for name in ("_CACHE", "_GRID") if isinstance(getattr(mod, name, None),
                                                                                             dict)]

        def call():
            for c in caches:
                c.clear()
            res = T.run_tipin(spec, base_dir=root / "bench", **kwargs)
            return {"p2p plain": res.metrics["unshaped.p2p_acceleration"].value,
                    "p2p precomp": res.metrics["p2p_acceleration"].value}
        return call

    def baseline(case: str):
        import baseline as B

        return lambda: {"peak": B.run(case)[2]["peak"]}

    def baseline_t1():
        import bench_tipin

        P = bench_tipin.t1_parameters()
        return lambda: {"p2p plain": bench_tipin.scipy_t1(P, False), "p2p precomp": bench_tipin.scipy_t1(P, True)}

    makers = {"R1": lambda: rattle("R1"), "R2": lambda: rattle("R2"), "T1 warm": lambda: tipin(True),
              "T1 from scratch": lambda: tipin(False), "B_R1": lambda: baseline("R1"),
              "B_R2": lambda: baseline("R2"), "B_T1": baseline_t1}
    ops: dict = {}
    for line in sys.stdin:
        cmd = json.loads(line)
        if cmd["op"] == "info":
            import drivenvh
            import drivenvh.solvers as S

            backend = S.kernel_backend() if hasattr(S, "kernel_backend") else "?"
            try:  # revisions with a kernel table: which of its kernels are compiled ahead of time
                from drivenvh.solvers import compiled

                kinds = [compiled.backend(name) for name in compiled.EXPORTS]
                backend += f"; kernel table {kinds.count('aot')} aot / {kinds.count('jit')} jit"
            except ImportError:
                pass
            reply = {"drivenvh": str(Path(drivenvh.__file__).resolve().parent), "backend": backend}
        else:
            if cmd["op"] not in ops:
                ops[cmd["op"]] = makers[cmd["op"]]()
            if cmd["op"] == "T1 warm":  # refill caches a "from scratch" call of an old revision emptied
                ops[cmd["op"]]()
            reply = timed(ops[cmd["op"]], cmd.get("n", 1))
        print(json.dumps(reply), flush=True)


# --------------------------------------------------------------------------------------------
# orchestrator


class Side:
    """One revision: its root, interpreter and worker process."""

    def __init__(self, label: str, rev: str, root: Path, python: Path):
        self.label, self.rev, self.root, self.python = label, rev, root, python
        self.proc = subprocess.Popen([str(python), str(HERE / "bench_revisions.py"), "--worker", str(root)],
                                     cwd=root, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     env=_clean_env())

    def ask(self, op: str, n: int = 1) -> dict:
        assert self.proc.stdin and self.proc.stdout
        self.proc.stdin.write(json.dumps({"op": op, "n": n}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"{self.label} worker ({self.root}) died during {op}")
        return json.loads(line)

    def close(self) -> None:
        if self.proc.stdin:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def _clean_env() -> dict:
    env = dict(os.environ)
    for name in ("PYTHONPATH", "VIRTUAL_ENV", "DRIVENVH_KERNEL", "NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT"):
        env.pop(name, None)
    return env


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def prepare(rev: str, workdir: Path, log) -> tuple[Path, Path]:
    """Worktree of ``rev`` under ``workdir`` and its interpreter, installed by the revision's ``make install``."""
    full = _git("rev-parse", "--verify", rev + "^{commit}")
    root = workdir / f"rev-{_git('rev-parse', '--short', full)}"
    if not root.exists():
        log(f"git worktree add {root} {full}")
        _git("worktree", "add", "--detach", str(root), full)
    python = root / ".venv" / "bin" / "python"
    if not (root / ".venv" / "bin" / "drivenvh").exists():
        base = getattr(sys, "_base_executable", sys.executable)
        log(f"make install in {root} (PYTHON={base}); a few minutes")
        with open(root / "install.log", "w") as out:
            subprocess.run(["make", "install", f"PYTHON={base}"], cwd=root, check=True, stdout=out,
                           stderr=subprocess.STDOUT, env=_clean_env())
    return root, python


def check_inputs(old: Path, new: Path) -> str:
    """'same' if the case files agree except for their description, else what differs."""
    import yaml

    differ = []
    for name in INPUTS:
        a, b = (yaml.safe_load((r / name).read_text()) for r in (old, new))
        for d in (a, b):
            d.pop("description", None)
        if a != b:
            differ.append(name)
    return "same contents (description aside)" if not differ else "DIFFER: " + ", ".join(differ)


def run_process(cmd: list[str], cwd: Path) -> tuple[float, float]:
    """Wall and CPU (user + sys of the child) of one process; fails on a non-zero exit."""
    w0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_clean_env())
    _, status, use = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - w0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode:
        raise RuntimeError(f"{' '.join(cmd)} (in {cwd}) exit {proc.returncode}: {err[-500:]}")
    return wall, use.ru_utime + use.ru_stime


def _spread(rounds: int, count: int) -> set[int]:
    """Round indices for ``count`` runs spread evenly over ``rounds``."""
    count = max(0, min(count, rounds))
    return {int((i + 0.5) * rounds / count) for i in range(count)} if count else set()


def _q(values: list[float], p: float) -> float:
    v = sorted(values)
    x = p * (len(v) - 1)
    i = int(x)
    return v[i] if i + 1 >= len(v) else v[i] + (x - i) * (v[i + 1] - v[i])


def _fmt(seconds: float) -> str:
    return f"{seconds * 1e3:.2f} ms" if seconds < 1.0 else f"{seconds:.3f} s"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--old", help="revision to compare with (commit, tag or branch)")
    ap.add_argument("--new", default=None, help="revision of the new side (default: this working tree and its .venv)")
    ap.add_argument("--rounds", type=int, default=15, help="alternating rounds (each times every case on both sides)")
    ap.add_argument("--baseline-r1", type=int, default=5, help="R1 scipy runs, in process and as a whole process")
    ap.add_argument("--baseline-r2", type=int, default=3, help="R2 scipy runs")
    ap.add_argument("--workdir", type=Path, default=None,
                    help="keep the worktree(s) and venv(s) here and reuse them (default: removed at the end)")
    ap.add_argument("--json", type=Path, default=None, help="also write the samples and medians here")
    a = ap.parse_args(argv)
    if a.worker:
        _worker(a.worker.resolve())
        return {}
    if not a.old:
        ap.error("--old REV is required")

    def log(msg: str) -> None:
        print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)

    workdir = a.workdir.resolve() if a.workdir else Path(tempfile.mkdtemp(prefix="drivenvh-revisions-"))
    workdir.mkdir(parents=True, exist_ok=True)
    made: list[Path] = []
    sides: list[Side] = []
    try:
        old_root, old_py = prepare(a.old, workdir, log)
        made.append(old_root)
        if a.new:
            new_root, new_py = prepare(a.new, workdir, log)
            made.append(new_root)
            new_rev = _git("rev-parse", "--short", a.new)
        else:
            new_root, new_py = ROOT, ROOT / ".venv" / "bin" / "python"
            dirty = " + uncommitted changes" if _git("status", "--porcelain", "--untracked-files=no") else ""
            new_rev = _git("rev-parse", "--short", "HEAD") + dirty
        table = _compare(a, Side("old", _git("rev-parse", "--short", a.old), old_root, old_py),
                         Side("new", new_rev, new_root, new_py), sides, log)
    finally:
        for side in sides:
            side.close()
        if not a.workdir:
            for root in made:
                subprocess.run(["git", "worktree", "remove", "--force", str(root)], cwd=ROOT, check=False)
            shutil.rmtree(workdir, ignore_errors=True)
    if a.json:
        a.json.write_text(json.dumps(table, indent=1))
    return table


def _compare(a, old: Side, new: Side, sides: list[Side], log) -> dict:
    base = Side("baseline", new.rev, new.root, new.python)
    sides += [old, new, base]
    pair = (old, new)
    info = {s.label: s.ask("info") for s in pair}
    for s in pair:
        if not Path(info[s.label]["drivenvh"]).is_relative_to(s.root):
            raise RuntimeError(f"{s.label} side imports drivenvh from {info[s.label]['drivenvh']}, not {s.root}")
    inputs = check_inputs(old.root, new.root)
    load0 = os.getloadavg()
    log("warm-up (kernel loads, JIT caches, one CLI run per command and side)")
    checks: dict = {}
    tmp = Path(tempfile.mkdtemp(prefix="drivenvh-revisions-out-"))

    def cli(side: Side, args: list[str]) -> tuple[float, float]:
        out = tmp / f"{side.label}-{args[0]}.h5"
        out.unlink(missing_ok=True)
        return run_process([str(side.root / ".venv" / "bin" / "drivenvh"), *args, "-o", str(out)], side.root)

    for s in pair:
        for case in IN_PROCESS:
            checks.setdefault(case, {})[s.label] = s.ask(case)["check"]
        for args in STARTUP.values():
            cli(s, args)
    base.ask("B_T1")
    samples: dict = {c: {"old": [], "new": []} for c in (*IN_PROCESS, *STARTUP)}
    bsamples: dict = {k: [] for k in ("B_R1", "B_R2", "B_T1", "B_R1_process")}
    r1_rounds, r2_rounds = _spread(a.rounds, a.baseline_r1), _spread(a.rounds, a.baseline_r2)
    proc_rounds = _spread(a.rounds, min(3, a.baseline_r1))
    t_start = time.perf_counter()
    for i in range(a.rounds):
        order = pair if i % 2 == 0 else pair[::-1]
        for case, n in IN_PROCESS.items():
            for s in order:
                samples[case][s.label].append(s.ask(case, n))
        for case, args in STARTUP.items():
            for s in order:
                w, c = cli(s, args)
                samples[case][s.label].append({"wall": [w], "cpu": [c]})
        got = base.ask("B_T1")
        checks.setdefault("T1 baseline", got["check"])
        bsamples["B_T1"].append(got)
        if i in r1_rounds:
            got = base.ask("B_R1")
            checks.setdefault("R1 baseline", got["check"])
            bsamples["B_R1"].append(got)
        if i in r2_rounds:
            got = base.ask("B_R2")
            checks.setdefault("R2 baseline", got["check"])
            bsamples["B_R2"].append(got)
        if i in proc_rounds:
            w, c = run_process([str(base.python), "bench/baseline.py", "--case", "R1"], base.root)
            bsamples["B_R1_process"].append({"wall": [w], "cpu": [c]})
        log(f"round {i + 1}/{a.rounds} done ({time.perf_counter() - t_start:.0f} s)")
    shutil.rmtree(tmp, ignore_errors=True)
    load1 = os.getloadavg()

    def flat(rows: list[dict], key: str) -> list[float]:
        return [x for r in rows for x in r[key]]

    result: dict = {"old": old.rev, "new": new.rev, "rounds": a.rounds, "backends": {k: v["backend"]
                    for k, v in info.items()}, "inputs": inputs, "load": [load0, load1], "cases": {},
                    "checks": checks}
    print(f"old {old.rev} ({old.root}, rattle kernel {info['old']['backend']})\nvs new {new.rev} "
          f"({new.root}, rattle kernel {info['new']['backend']})")
    print(f"{a.rounds} alternating rounds; load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end; "
          f"inputs {', '.join(INPUTS)}: {inputs}")
    # the calling thread's CPU ("thread") goes to --json only: a kernel run in a worker thread is not in it
    tables = (("wall", "wall time"), ("cpu", "CPU time of the process (every thread: BLAS, kernel worker threads)"))
    for key, title in tables:
        print(f"\n{title}: medians; ratio = scipy baseline median / drivenvh median; new/old = median of the "
              "per-round paired ratios [interquartile range], < 1: new faster")
        print("| case | old | new | old ratio | new ratio | new/old |")
        print("|---|---|---|---|---|---|")
        for case, by in samples.items():
            if key not in by["old"][0]:
                continue
            med = {k: statistics.median(flat(v, key)) for k, v in by.items()}
            paired = [statistics.median(n[key]) / statistics.median(o[key]) for o, n in zip(by["old"], by["new"],
                                                                                             strict=True)]
            brows = bsamples[BASELINE_OF[case]] if case in BASELINE_OF else []
            bmed = statistics.median(flat(brows, key)) if brows else None
            ratios = [f"{bmed / med[k]:.1f}x" if bmed else "-" for k in ("old", "new")]
            p50, p25, p75 = statistics.median(paired), _q(paired, 0.25), _q(paired, 0.75)
            print(f"| {case} | {_fmt(med['old'])} | {_fmt(med['new'])} | {ratios[0]} | {ratios[1]} | "
                  f"{p50:.3f} [{p25:.3f}-{p75:.3f}] |")
            result["cases"].setdefault(case, {})[key] = {"old": med["old"], "new": med["new"], "baseline": bmed,
                                                         "new/old": p50, "iqr": [p25, p75]}
        for name, rows in bsamples.items():
            if rows and key in rows[0]:
                print(f"baseline {name[2:]}: {_fmt(statistics.median(flat(rows, key)))} (n={len(flat(rows, key))})")
    print("\nmetrics of both sides (same inputs, so they should agree):")
    for case, got in checks.items():
        print(f"  {case}: {json.dumps(got)}")
    result["samples"] = samples
    result["baseline_samples"] = bsamples
    return result


if __name__ == "__main__":
    main()
