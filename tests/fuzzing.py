"""Scenario fuzzing: a hypothesis strategy that mutates the bundled scenarios, and a checker.

Used by ``tests/interface/test_fuzz.py`` (a few dozen cases) and by ``make fuzz``
(``python tests/fuzzing.py --cases 2000``), which prints the counts: cases, valid, clean errors,
runs, clean failed simulations, tracebacks and hangs. Every case is validated, and every case that
validates is run (sweep files too, with ``-j 1``) on a copy of ``scenarios/`` whose simulations
are shortened (:data:`SHORT`), so that a run takes about a second.

Each validation and each run is one child process forked from the fuzzing process (drivenvh is
imported and its kernels loaded once, before the fork), so a case has its own limits: the child
is killed after ``CASE_TIMEOUT_S`` (a hang) or when its resident memory grows by more than
``MEMORY_CAP_BYTES`` over the fuzzing process's (a memory failure; an address-space limit backs
the poll up). Without ``os.fork`` the cases run in-process under an alarm.

A case passes when drivenvh exits 0 (1 for a runner whose simulation failed, with an
``error: ...`` line), or 2 with nothing but ``error: ...`` lines on stderr, no traceback, in time
and within the memory cap.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import os
import resource
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
BUNDLED = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted((ROOT / "scenarios" / "sweeps").glob("*.yaml"))
CASE_TIMEOUT_S = 60.0
"""A case (one validation or one run) running longer is a hang. [s]"""
MEMORY_CAP_BYTES = 2 * 1024**3
"""Resident memory a case may add to the process it is forked from. [byte]"""
TRACE = ROOT / "scenarios" / "data" / "diesel-i4-trace.csv"
FUZZ_TRACE = "data/fuzz-trace.csv"
"""Where a mutated pressure trace is written in the scenario tree (relative to ``scenarios/``)."""
MAX_ERROR_LINE = 600
"""Longest acceptable error line (an echo of a file would be longer). [-]"""
RUN_MAX_TIME = "20s"
"""``--max-time`` of the runs, a third of :data:`CASE_TIMEOUT_S`: the shortened bundled runs are estimated
at 0.1 to 8 s (a bundled sweep), so a mutation that makes a run much longer (a 1e-9 kg*m^2 wheel: 23 s)
is refused up front, exit 2, instead of running into the time cap. [s]"""

# values of every kind a field might wrongly get
ODD_VALUES: list[Any] = [None, True, False, "", "x", [], {}, [1, 2], {"a": 1}, 0, -1, 1, 2**63, -(2**63),
                         0.5, -0.0, 1e308, -1e308, 5e-324, 1e-300, "1e-300 s", "5e-324 kg", "0 mm"]
# numbers as YAML text, inserted verbatim (some are not representable as Python literals in a dump)
EXTREME_NUMBERS = ["1e400", "-1e400", ".inf", "-.inf", ".nan", "9" * 5000, "-" + "9" * 400, "0x" + "f" * 80,
                   "5e-324", "1e-300", "1.7976931348623157e308", "0", "-0", "1_000_000", "0o777", "+12e+3"]
UNIT_STRINGS = ["1 (mm", "1 mm/0", "1 m^9^9^9", "1 m**99999999", "1 m**(9**9**9)", "1e400 mm", "1 mm**1e9",
                "1 kg", "3 bar", "1500 rpm", "1 s", "90 degC", "1 Hz", "1 N*m/deg", "1 dimensionless",
                "1 " + "m*" * 40 + "m", "1 ((((mm))))", "nan mm", "inf s", "1 mm mm mm", "1 %", "1 °",
                "1 m^-99", "1 m^0.5", "-1 mm", "1e-300 rpm", "5e-324 kg", "1 degC/0", "1 __import__",
                "1 m; import os", "1 μm", "1 Ω", "1 \u202e mm", "1 m^(1/0)", "1 [length]"]
UNICODE = ["名前", "\u202eevil", "🦀🦀", "e\u0301", "\ufeff", "\u2028", "a\tb", "\\0", "ｍｍ", "1 ｍｍ"]
YAML_SNIPPETS = [
    "!!python/object/apply:os.system ['echo hi']", "!!binary aGVsbG8=", "!!timestamp 2001-12-14",
    "!!float abc", "!!int 1.5", "!!str 12", "!ruby/object {}", "!!set {a, b}", "!!omap [a: 1]",
    "&a [*a]", "{<<: {a: 1}}", "[" * 300 + "]" * 300, "{" + "a: {" * 200 + "}" * 201,
    "*undefined", "&x 1", '"\\x00"', '"\\u0007"', "'unterminated", "{a: 1, a: 2}", "[1, 2",
]
BOMB = "\n".join(["lol0: &l0 [x, x, x, x, x, x, x, x, x, x]"]
                 + [f"lol{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]" for i in range(1, 9)]) + "\n"
HOSTILE_PATHS = ["/dev/zero", "/etc/passwd", "/etc/shadow", "../../../../etc/hostname", "/proc/self/environ",
                 ".", "..", "", "\x00", "nonexistent.yaml", "data", "/dev/stdin", "~/.bashrc"]


DEGENERATE = ["5e-324", "1e-300", "1e-30", "1e-9", "1e9", "1e30", "1e300", "0", "-1e-300", "2.2e-308"]


def _is_number_leaf(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    if isinstance(value, str):
        head = value.split(None, 1)[0] if value.strip() else ""
        try:
            float(head)
        except ValueError:
            return False
        return True
    return False


# shortened simulations of each command (merged into the bundled files of the fuzzing tree)
SHORT: dict[str, dict[str, str]] = {
    "rattle": {"duration": "0.25 s", "settle": "0.05 s"},
    "threshold": {"duration": "0.25 s", "settle": "0.05 s"},
    "tipin": {},                       # tip-in runs are short; their events fix the duration
    "runup": {"duration": "0.3 s"},
    "engine": {},
    "modes": {},
}
# bundled scenarios whose command is not their name's first word (docs/network.md)
COMMAND_OF = {"network-branched": "modes", "network-dct": "rattle", "network-dmf-pendulum": "modes",
              "network-hybrid-p2": "tipin"}


def bundled_command(path: Path) -> str:
    """The command a bundled scenario or sweep file is for (sweep files: ``sweep``)."""
    if path.parent.name == "sweeps":
        return "sweep"
    return COMMAND_OF.get(path.stem, path.stem.split("-")[0])


def _shorten(data: Any, command: str) -> Any:
    if isinstance(data, dict) and SHORT.get(command):
        simulation = data.setdefault("simulation", {})
        if isinstance(simulation, dict):
            simulation.update(SHORT[command])
    return data


def load_bundled(path: Path) -> Any:
    """A bundled file's data with its simulation shortened (:data:`SHORT`); a sweep's inline base too."""
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    command = bundled_command(path)
    if command != "sweep":
        return _shorten(data, command)
    if isinstance(data, dict) and isinstance(data.get("base"), dict):
        _shorten(data["base"], str(data.get("command")))
    return data


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every location in a nested dict/list."""
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out += _paths(value, (*prefix, i))
    return out


def _parent(data: Any, loc: tuple[Any, ...]) -> Any:
    node = data
    for part in loc[:-1]:
        node = node[part]
    return node


MARK = "__FUZZ_RAW__"
"""Placeholder in the dumped YAML replaced by a raw text snippet (numbers pyyaml cannot dump, tags)."""


@dataclass(frozen=True)
class Case:
    """One mutated input: the bundled file it replaces (relative to ``scenarios/``), its text, the
    ``--set`` options of the run and, for a trace mutation, the text of :data:`FUZZ_TRACE`."""

    name: str
    text: str
    sets: list[str]
    trace: str | None = None


TRACE_DAMAGE = ["swap_rows", "extra_column", "missing_column", "cell", "few_rows", "half_cycle", "huge", "negative",
                "nul", "crlf", "duplicate_row", "empty", "per_cylinder", "header_only", "semicolons", "descending"]
TRACE_CELLS = ["nan", "inf", "-inf", "1e400", "abc", "", "1,5", "0x10", "1e-400", "--1", "١٢", "\x00"]


@st.composite
def mutated_trace(draw: Any) -> str:
    """The bundled diesel pressure trace with one kind of damage."""
    lines = TRACE.read_text(encoding="utf-8").splitlines()
    header, rows = lines[:1], lines[1:]
    kind = draw(st.sampled_from(TRACE_DAMAGE))
    i = draw(st.integers(0, len(rows) - 2))
    if kind == "swap_rows":
        rows[i], rows[i + 1] = rows[i + 1], rows[i]
    elif kind == "extra_column":
        rows[i] += ",3.0"
    elif kind == "missing_column":
        rows[i] = rows[i].split(",")[0]
    elif kind == "cell":
        angle, _ = rows[i].split(",")
        rows[i] = draw(st.sampled_from([f"{angle},{c}" for c in TRACE_CELLS] + [f"{c},1.0" for c in TRACE_CELLS]))
    elif kind == "few_rows":
        rows = rows[: draw(st.integers(0, 4))]
    elif kind == "half_cycle":
        rows = rows[: len(rows) // 2]
    elif kind in ("huge", "negative"):
        angle, _ = rows[i].split(",")
        value = draw(st.sampled_from(["1e300", "1e6", "1.7e308"])) if kind == "huge" else "-1"
        rows[i] = f"{angle},{value}"
    elif kind == "nul":
        rows[i] = rows[i].replace(",", ",\x00", 1)
    elif kind == "duplicate_row":
        rows.insert(i, rows[i])
    elif kind == "empty":
        return ""
    elif kind == "per_cylinder":
        rows = [r + "," + r.split(",")[1] for r in rows]          # 2 pressure columns for a 4-cylinder engine
    elif kind == "header_only":
        rows = []
    elif kind == "semicolons":
        rows = [r.replace(",", ";") for r in rows]
    elif kind == "descending":
        rows = rows[::-1]
    text = "\n".join(header + rows) + "\n"
    return text.replace("\n", "\r\n") if kind == "crlf" else text


@st.composite
def mutated_scenario(draw: Any) -> Case:
    """A bundled scenario or sweep file with 1..3 mutations (or, for one in ten, a damaged trace)."""
    source = draw(st.sampled_from(BUNDLED))
    data = copy.deepcopy(load_bundled(source))
    raws: list[str] = []
    sets: list[str] = []
    name = str(source.relative_to(ROOT / "scenarios"))
    if bundled_command(source) in ("engine", "rattle", "runup") and isinstance(data.get("engine"), dict) \
            and draw(st.integers(0, 9)) == 0:
        data["engine"]["pressure"] = {"type": "trace", "file": FUZZ_TRACE, "scale_to_imep": draw(st.booleans())}
        text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=200)
        return Case(name, text, [], draw(mutated_trace()))
    for _ in range(draw(st.integers(1, 3))):
        locs = _paths(data)
        kind = draw(st.sampled_from(["delete", "rename", "swap", "extreme", "unit", "unicode", "yaml",
                                     "path", "set", "duplicate", "grow", *["degenerate"] * 8]))
        if not locs or not isinstance(data, dict):
            break
        loc = draw(st.sampled_from(locs))
        parent, last = _parent(data, loc), loc[-1]
        if kind == "degenerate":
            # a valid-looking value at the edge of the representable: the runners must fail cleanly
            numbers = [(loc, v) for loc in locs if _is_number_leaf(v := _parent(data, loc)[loc[-1]])]
            if not numbers:
                continue
            loc, value = draw(st.sampled_from(numbers))
            magnitude = draw(st.sampled_from(DEGENERATE))
            if isinstance(value, str):
                unit = value.split(None, 1)[1] if " " in value.strip() else ""
                _parent(data, loc)[loc[-1]] = f"{magnitude} {unit}".strip()
            else:
                _parent(data, loc)[loc[-1]] = float(magnitude) if not isinstance(value, int) \
                    else draw(st.sampled_from([0, 1, 2**31, 10**18]))
        elif kind == "delete":
            del parent[last]
        elif kind == "rename" and isinstance(parent, dict):
            new = draw(st.sampled_from([str(last) + "x", str(last).upper(), str(last)[:-1] or "k", "type",
                                        "名前", "extends", "schema_version", str(last) + "\u200b"]))
            parent[new] = parent.pop(last)
        elif kind == "swap":
            parent[last] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        elif kind == "extreme":
            parent[last] = f"{MARK}{len(raws)}"
            raws.append(draw(st.sampled_from(EXTREME_NUMBERS)))
        elif kind == "unit":
            parent[last] = draw(st.sampled_from(UNIT_STRINGS))
        elif kind == "unicode":
            parent[last] = draw(st.sampled_from(UNICODE))
        elif kind == "yaml":
            parent[last] = f"{MARK}{len(raws)}"
            raws.append(draw(st.sampled_from(YAML_SNIPPETS)))
        elif kind == "path":
            target = draw(st.sampled_from(["extends", "file", "base"]))
            node = data
            if target == "file":
                node = data.setdefault("engine", {}) if isinstance(data.get("engine", {}), dict) else data
                node = node.setdefault("pressure", {"type": "trace"}) \
                    if isinstance(node.get("pressure", {}), dict) else node
                node["type"] = "trace"
            node[target] = draw(st.sampled_from(HOSTILE_PATHS))
        elif kind == "set":
            path = ".".join(str(p) if isinstance(p, str) else f"[{p}]" for p in loc).replace(".[", "[")
            value = draw(st.sampled_from(UNIT_STRINGS + EXTREME_NUMBERS[:6] + ["[1,2]", "{a: 1}", "", "!!binary x"]))
            sets.append(f"{path}={value}")
        elif kind == "duplicate" and isinstance(parent, list) and parent:
            parent.append(copy.deepcopy(parent[0]))
        elif kind == "grow" and isinstance(parent, dict):
            key = draw(st.sampled_from(["bogus", "__class__", "0", "null"]))
            parent[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=200)
    for i, raw in enumerate(raws):
        text = text.replace(f"'{MARK}{i}'", raw).replace(f"{MARK}{i}", raw)
    if draw(st.integers(0, 9)) == 0:                 # file-level damage
        damage = draw(st.sampled_from(["bomb", "nul", "bom", "tab", "truncate", "control"]))
        if damage == "bomb":
            text += BOMB
        elif damage == "nul":
            text = text.replace("\n", "\n\x00", 1)
        elif damage == "bom":
            text = "\ufeff" + text
        elif damage == "tab":
            text = text.replace("  ", "\t", 1)
        elif damage == "truncate":
            text = text[: draw(st.integers(0, max(len(text) - 1, 0)))]
        elif damage == "control":
            text = text.replace(":", ":\x07", 1)
    return Case(name, text, sets)


def scenario_tree(folder: Path) -> Path:
    """A copy of ``scenarios/`` (so that ``base:``, ``extends:`` and data files resolve) in ``folder``,
    every bundled file shortened (:func:`load_bundled`)."""
    import shutil

    target = folder / "scenarios"
    if not target.exists():
        shutil.copytree(ROOT / "scenarios", target, ignore=shutil.ignore_patterns("paper"))
        for path in BUNDLED:
            text = yaml.safe_dump(load_bundled(path), sort_keys=False, allow_unicode=True, width=200)
            (target / path.relative_to(ROOT / "scenarios")).write_text(text, encoding="utf-8")
    return target


def command_for(name: str, text: str) -> str:
    """The runner a mutated file is run with: its bundled file's command; a sweep runs as ``sweep``."""
    return bundled_command(ROOT / "scenarios" / name)


@dataclass
class Tally:
    cases: int = 0
    ok: int = 0
    clean_errors: int = 0
    runs: int = 0
    run_ok: int = 0
    run_errors: int = 0
    failed_runs: int = 0
    tracebacks: int = 0
    unclean: int = 0
    hangs: int = 0
    memory: int = 0
    peak_case_bytes: int = 0
    problems: list[str] = field(default_factory=list)

    def line(self) -> str:
        return (f"{self.cases} cases: {self.ok} valid (exit 0), {self.clean_errors} clean errors (exit 2); "
                f"{self.runs} runs: {self.run_ok} exit 0, {self.run_errors} clean errors (exit 2), "
                f"{self.failed_runs} clean failed simulations (exit 1); {self.tracebacks} tracebacks, "
                f"{self.unclean} unclean error outputs, {self.hangs} hangs, {self.memory} over the memory cap; "
                f"largest case "
                f"+{self.peak_case_bytes / 1e6:.0f} MB")


@dataclass(frozen=True)
class Outcome:
    """How one CLI invocation ended: status 'ok', 'traceback', 'hang' or 'memory'."""

    status: str
    code: int
    stderr: str
    grown_bytes: int = 0


class _Hang(Exception):
    pass


@contextlib.contextmanager
def _time_cap(seconds: float):
    def on_alarm(signum: int, frame: Any) -> None:
        raise _Hang

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024    # Linux reports KiB


def _status_bytes(pid: int | str, key: str) -> int:
    """``VmRSS``/``VmSize`` of a process from /proc [byte]; 0 where there is no /proc."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _invoke_here(args: list[str]) -> Outcome:
    """Run the CLI in this process (no caps): the outcome."""
    from typer.testing import CliRunner

    import drivenvh.cli as cli

    result = CliRunner().invoke(cli.app, args)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        import traceback

        if isinstance(result.exception, _Hang):
            raise result.exception
        detail = "".join(traceback.format_exception(result.exception)).strip().splitlines()
        status = "memory" if isinstance(result.exception, MemoryError) else "traceback"
        return Outcome(status, -1, " | ".join(detail[-3:]))
    return Outcome("ok", result.exit_code, result.stderr)


def _in_child(args: list[str], write_fd: int, address_limit: int) -> None:
    """The forked child: limits, one invocation, the outcome as JSON on ``write_fd``; never returns."""
    import json

    code = 0
    try:
        if address_limit:
            resource.setrlimit(resource.RLIMIT_AS, (address_limit, address_limit))
        outcome = _invoke_here(args)
        payload = json.dumps([outcome.status, outcome.code, outcome.stderr])
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which decides
        kind = "memory" if isinstance(exc, MemoryError) else "traceback"
        payload = json.dumps([kind, -1, f"{type(exc).__name__}: {exc}"[:2000]])
        code = 1
    try:
        data = payload.encode("utf-8", "backslashreplace")
        while data:
            data = data[os.write(write_fd, data):]
    finally:
        os._exit(code)


def invoke(args: list[str], timeout: float = CASE_TIMEOUT_S, memory_cap: int = MEMORY_CAP_BYTES) -> Outcome:
    """Run the CLI once in a forked child under the time and memory caps (in-process without fork)."""
    import json
    import select

    if not hasattr(os, "fork"):
        try:
            with _time_cap(timeout):
                return _invoke_here(args)
        except _Hang:
            return Outcome("hang", -1, "")
    base_rss = _status_bytes("self", "VmRSS")
    size = _status_bytes("self", "VmSize")
    address_limit = size + 2 * memory_cap if size else 0
    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:                                       # pragma: no cover - the child
        os.close(read_fd)
        _in_child(args, write_fd, address_limit)
    os.close(write_fd)
    chunks: list[bytes] = []
    status, grown = "", 0
    deadline = time.monotonic() + timeout
    try:
        while True:
            ready, _, _ = select.select([read_fd], [], [], 0.02)
            if ready:
                chunk = os.read(read_fd, 65536)
                if not chunk:
                    break
                chunks.append(chunk)
            grown = max(grown, _status_bytes(pid, "VmRSS") - base_rss)
            if grown > memory_cap:
                status = "memory"
            elif time.monotonic() > deadline:
                status = "hang"
            if status:
                os.kill(pid, signal.SIGKILL)
                break
    finally:
        os.close(read_fd)
        _, _, usage = os.wait4(pid, 0)
    if base_rss:
        grown = max(grown, usage.ru_maxrss * 1024 - base_rss)
    if status:
        return Outcome(status, -1, "", grown)
    try:
        kind, code, stderr = json.loads(b"".join(chunks).decode("utf-8"))
    except ValueError:
        return Outcome("traceback", -1, "the child process died without reporting", grown)
    if base_rss and grown > memory_cap:
        kind = "memory"
    return Outcome(kind, code, stderr, grown)


def check(outcome: Outcome, allowed: tuple[int, ...]) -> str | None:
    """None when the outcome is clean, else what is wrong."""
    if outcome.status != "ok":
        return f"{outcome.status}: {outcome.stderr} (+{outcome.grown_bytes / 1e6:.0f} MB)"
    stderr, code = outcome.stderr, outcome.code
    if "Traceback" in stderr:
        return "traceback on stderr"
    if "MemoryError" in stderr:
        return "a MemoryError (the memory estimate missed it)"
    if code not in allowed:
        return f"exit code {code}: {stderr[:300]!r}"
    if code in (1, 2):
        lines = [line for line in stderr.splitlines() if line.strip()]
        errors = [line for line in lines if line.startswith("error: ")]
        if code == 2 and (not lines or len(errors) != len(lines)):
            return f"exit 2 with lines other than 'error: ...': {stderr[:300]!r}"
        if code == 1 and not errors:
            return f"exit 1 without an 'error: ...' line: {stderr[:300]!r}"
        if any(len(line) > MAX_ERROR_LINE for line in errors):
            return "an error line longer than the cap (echoed content?)"
    return None


def run_case(case: Case, folder: Path, tally: Tally, run: bool = True) -> None:
    """Validate one mutated file (and run it when asked and valid); count the outcome."""
    tree = scenario_tree(folder)
    if run:
        warm_up(folder, case.name)           # the unmutated file once, in this process
    path = tree / case.name
    trace = tree / FUZZ_TRACE
    original = path.read_bytes()
    path.write_text(case.text, encoding="utf-8", errors="surrogateescape")
    if case.trace is not None:
        trace.write_text(case.trace, encoding="utf-8", errors="surrogateescape")
    try:
        _run_case(case, path, folder, tally, run)
    finally:
        path.write_bytes(original)
        trace.unlink(missing_ok=True)


def _changes(case: Case) -> str:
    """The mutated lines (against the shortened bundled file as dumped), for the report."""
    import difflib

    original = yaml.safe_dump(load_bundled(ROOT / "scenarios" / case.name), sort_keys=False, allow_unicode=True,
                              width=200)
    diff = [line for line in difflib.unified_diff(original.splitlines(), case.text.splitlines(), lineterm="", n=0)
            if line[:1] in "+-" and not line.startswith(("+++", "---"))]
    out = "\n".join(line[:200] for line in diff[:12])
    if case.sets:
        out += f"\n--set {case.sets}"
    if case.trace is not None:
        out += f"\ntrace: {case.trace[:300]!r}"
    return out


def _count(tally: Tally, outcome: Outcome, problem: str | None, what: str, case: Case) -> None:
    tally.peak_case_bytes = max(tally.peak_case_bytes, outcome.grown_bytes)
    if problem is None:
        return
    if outcome.status == "hang":
        tally.hangs += 1
    elif outcome.status == "memory" or "MemoryError" in problem:
        tally.memory += 1
    elif outcome.status == "traceback" or "traceback" in problem:
        tally.tracebacks += 1
    else:                                   # wrong exit code, or lines other than 'error: ...'
        tally.unclean += 1
    tally.problems.append(f"{what}: {problem}\n{_changes(case)}")


def run_args(case: Case, path: Path, folder: Path) -> list[str]:
    """The command line that runs a validated case (sweeps in-process with ``-j 1``)."""
    command = command_for(case.name, case.text)
    out = folder / "out.h5"
    args = ["--max-time", RUN_MAX_TIME, command, str(path), "-q", "-o", str(out), "--force"]
    if command == "sweep":
        args += ["-j", "1", "--csv", str(folder / "out.csv")]
    for item in case.sets:
        args += ["--set", item]
    return args


def _run_case(case: Case, path: Path, folder: Path, tally: Tally, run: bool) -> None:
    tally.cases += 1
    command = command_for(case.name, case.text)
    args = ["validate", str(path)] + (["--command", command] if command != "sweep" else [])
    outcome = invoke(args)
    problem = check(outcome, (0, 2))
    _count(tally, outcome, problem, f"validate {case.name}", case)
    if problem:
        return
    if outcome.code == 2:
        tally.clean_errors += 1
        return
    tally.ok += 1
    if not run:
        return
    for stale in folder.glob("out*"):
        if stale.is_file():
            stale.unlink()
    args = run_args(case, path, folder)
    tally.runs += 1
    outcome = invoke(args)
    problem = check(outcome, (0, 1, 2))
    _count(tally, outcome, problem, " ".join(args[2:4]), case)
    if problem:
        return
    if outcome.code == 0:
        tally.run_ok += 1
    elif outcome.code == 1:
        tally.failed_runs += 1
    else:
        tally.run_errors += 1


_WARM: set[tuple[Path, str]] = set()


def warm_up(folder: Path, name: str | None = None) -> None:
    """Run the bundled file ``name`` (every bundled file when None) once in this process, unmutated,
    so that the forked cases start warm (imports, compiled kernels, caches loaded); a failure here
    is a broken fuzzing tree, not a finding. Each file is warmed once per folder."""
    tree = scenario_tree(folder)
    names = [name] if name is not None else [str(p.relative_to(ROOT / "scenarios")) for p in BUNDLED]
    for item in names:
        if (folder, item) in _WARM:
            continue
        _WARM.add((folder, item))
        case = Case(item, "", [])
        outcome = _invoke_here(run_args(case, tree / item, folder))
        if outcome.status != "ok" or outcome.code != 0:
            raise RuntimeError(f"warm-up run of {item} failed: {outcome}")


def main() -> int:
    from hypothesis import HealthCheck, given, seed, settings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=12)
    parser.add_argument("--timeout", type=float, default=CASE_TIMEOUT_S, help="time cap of one case [s]")
    options = parser.parse_args()
    tally = Tally()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        warm_up(folder)

        @seed(options.seed)
        @settings(max_examples=options.cases, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(mutated_scenario())
        def one(case: Case) -> None:
            run_case(case, folder, tally)
            if tally.cases % 100 == 0:
                print(f"  {time.perf_counter() - start:.0f} s: {tally.line()}", file=sys.stderr, flush=True)

        one()
    wall = time.perf_counter() - start
    print(f"fuzz: {wall:.0f} s, {tally.line()}")
    for problem in tally.problems[:30]:
        print("---\n" + problem)
    return 0 if not tally.problems and tally.cases >= options.cases else 1


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.exit(main())
