"""Scenario fuzzing: a hypothesis strategy that mutates the bundled scenarios, and a checker.

Used by ``tests/interface/test_fuzz.py`` (a few dozen cases, validation only) and by ``make fuzz``
(``python tests/fuzzing.py --cases 2000``: validation of every case, and the runner with a short
duration for the cases that validate), which prints the counts: cases, exit 0, clean errors,
failed simulations, tracebacks and hangs.

A case passes when drivenvh exits 0 (1 for a runner whose simulation failed, with an
``error: ...`` line), or 2 with nothing but ``error: ...`` lines on stderr, no traceback, within
``CASE_TIMEOUT_S`` and with the process's peak memory under ``MEMORY_CAP_BYTES``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import math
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
CASE_TIMEOUT_S = 60
"""A case running longer is a hang. [s]"""
MEMORY_CAP_BYTES = 3 * 1024**3
"""Peak resident memory of the fuzzing process above which a case counts as a failure. [byte]"""
MAX_ERROR_LINE = 600
"""Longest acceptable error line (an echo of a file would be longer). [-]"""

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


def load_bundled(path: Path) -> Any:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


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


@st.composite
def mutated_scenario(draw: Any) -> tuple[str, str, list[str]]:
    """(file name, YAML text, --set options) of a bundled scenario with 1..3 mutations."""
    source = draw(st.sampled_from(BUNDLED))
    data = copy.deepcopy(load_bundled(source))
    raws: list[str] = []
    sets: list[str] = []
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
    return str(source.relative_to(ROOT / "scenarios")), text, sets


def scenario_tree(folder: Path) -> Path:
    """A copy of ``scenarios/`` (so that ``base:``, ``extends:`` and data files resolve) in ``folder``."""
    import shutil

    target = folder / "scenarios"
    if not target.exists():
        shutil.copytree(ROOT / "scenarios", target, ignore=shutil.ignore_patterns("paper"))
    return target


def command_for(name: str, text: str) -> str:
    """The runner a bundled scenario is for (sweep files: `sweep`)."""
    if "base:" in text and ("parameters:" in text or "command:" in text):
        return "sweep"
    for prefix in ("rattle", "tipin", "engine"):
        if Path(name).name.startswith(prefix):
            return prefix
    return "rattle"


SHORT = {
    "rattle": ["--set", "simulation.duration=0.25 s", "--set", "simulation.settle=0.05 s"],
    "tipin": ["--set", "simulation.duration=1.5 s", "--set", "simulation.settle=0 s"],
    "engine": ["--rpm", "1500"],
}


@dataclass
class Tally:
    cases: int = 0
    ok: int = 0
    clean_errors: int = 0
    failed_runs: int = 0
    tracebacks: int = 0
    hangs: int = 0
    runs: int = 0
    problems: list[str] = field(default_factory=list)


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


def invoke(args: list[str], timeout: float = CASE_TIMEOUT_S) -> tuple[str, int, str]:
    """Run the CLI in-process: ('ok'|'traceback'|'hang', exit code, stderr)."""
    from typer.testing import CliRunner

    import drivenvh.cli as cli

    runner = CliRunner()
    try:
        with _time_cap(timeout):
            result = runner.invoke(cli.app, args)
    except _Hang:
        return "hang", -1, ""
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        import traceback

        detail = "".join(traceback.format_exception(result.exception)).strip().splitlines()
        if isinstance(result.exception, _Hang):
            return "hang", -1, ""
        return "traceback", -1, " | ".join(detail[-3:])
    return "ok", result.exit_code, result.stderr


def check(status: str, code: int, stderr: str, allowed: tuple[int, ...]) -> str | None:
    """None when the outcome is clean, else what is wrong."""
    if status != "ok":
        return f"{status}: {stderr}"
    if "Traceback" in stderr:
        return "traceback on stderr"
    if code not in allowed:
        return f"exit code {code}"
    if code == 2:
        lines = [line for line in stderr.splitlines() if line.strip()]
        if not lines or not all(line.startswith("error: ") for line in lines):
            return f"exit 2 with lines other than 'error: ...': {stderr[:300]!r}"
        if any(len(line) > MAX_ERROR_LINE for line in lines):
            return "an error line longer than the cap (echoed content?)"
    if peak_rss_bytes() > MEMORY_CAP_BYTES:
        return f"peak memory {peak_rss_bytes() / 1e9:.2f} GB above the cap"
    return None


def run_case(name: str, text: str, sets: list[str], folder: Path, tally: Tally, run: bool) -> None:
    """Validate one mutated scenario (and run it when asked and valid); count the outcome."""
    tree = scenario_tree(folder)
    path = tree / name
    original = path.read_bytes() if path.exists() else None
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    try:
        _run_case(name, path, text, sets, folder, tally, run)
    finally:
        if original is not None:
            path.write_bytes(original)


def _changes(name: str, text: str) -> str:
    """The mutated lines (against the bundled file as dumped), for the report."""
    import difflib

    original = yaml.safe_dump(load_bundled(ROOT / "scenarios" / name), sort_keys=False, allow_unicode=True, width=200)
    diff = [line for line in difflib.unified_diff(original.splitlines(), text.splitlines(), lineterm="", n=0)
            if line[:1] in "+-" and not line.startswith(("+++", "---"))]
    return "\n".join(line[:200] for line in diff[:12])


def _run_case(name: str, path: Path, text: str, sets: list[str], folder: Path, tally: Tally, run: bool) -> None:
    tally.cases += 1
    status, code, stderr = invoke(["validate", str(path)])
    problem = check(status, code, stderr, (0, 2))
    if status == "hang":
        tally.hangs += 1
    elif problem:
        tally.tracebacks += 1
    if problem:
        tally.problems.append(f"validate {name}: {problem}\n{_changes(name, text)}")
        return
    if code == 2:
        tally.clean_errors += 1
        return
    tally.ok += 1
    command = command_for(name, text)
    if not run or command == "sweep":
        return
    args = [command, str(path), "-q", "-o", str(folder / "out.h5"), *SHORT[command]]
    for item in sets:
        args += ["--set", item]
    tally.runs += 1
    status, code, stderr = invoke(args)
    problem = check(status, code, stderr, (0, 1, 2))
    if status == "hang":
        tally.hangs += 1
    elif problem:
        tally.tracebacks += 1
    if problem:
        tally.problems.append(f"{' '.join(args[:2])} {sets}: {problem}\n{_changes(name, text)}")
    elif code == 1:
        tally.failed_runs += 1


def main() -> int:
    from hypothesis import HealthCheck, given, seed, settings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--run-every", type=int, default=5, help="run the simulation for every Nth valid case")
    parser.add_argument("--seed", type=int, default=12)
    options = parser.parse_args()
    tally = Tally()
    start = time.perf_counter()
    valid = [0]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)

        @seed(options.seed)
        @settings(max_examples=options.cases, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(mutated_scenario())
        def one(case: tuple[str, str, list[str]]) -> None:
            name, text, sets = case
            before = tally.ok
            run = False
            if options.run_every:
                run = valid[0] % options.run_every == 0
            run_case(name, text, sets, folder, tally, run)
            if tally.ok > before:
                valid[0] += 1
            if tally.cases % 100 == 0:
                print(f"  {tally.cases} cases, {time.perf_counter() - start:.0f} s: {tally.ok} valid, "
                      f"{tally.clean_errors} clean errors, {tally.runs} runs ({tally.failed_runs} failed cleanly), "
                      f"{tally.tracebacks} tracebacks, {tally.hangs} hangs", file=sys.stderr, flush=True)

        one()
    wall = time.perf_counter() - start
    print(f"fuzz: {tally.cases} cases in {wall:.0f} s: {tally.ok} valid (exit 0), {tally.clean_errors} clean "
          f"errors (exit 2), {tally.runs} simulations run ({tally.failed_runs} clean failures, exit 1), "
          f"{tally.tracebacks} tracebacks, {tally.hangs} hangs; peak memory {peak_rss_bytes() / 1e6:.0f} MB")
    for problem in tally.problems[:20]:
        print("---\n" + problem)
    return 0 if not tally.problems and not math.isnan(wall) else 1


if __name__ == "__main__":
    sys.exit(main())
