"""Start-up structure: what a plain command imports, and the one-command app the entry point runs.

Structure, not time: the modules a whole ``drivenvh rattle|tipin|engine`` process loads are checked
by name (a heavy package a command does not need would cost every run its import time), and the
narrowed app of :func:`drivenvh.cli.app_for` must behave exactly as the whole app.
"""

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import drivenvh.cli as cli

ROOT = Path(__file__).resolve().parents[2]

# what no plain run command needs: plotting, cluster, process pools, masked arrays, terminal UI
NEVER = ("matplotlib", "dask", "distributed", "multiprocessing", "concurrent.futures", "numpy.ma", "rich",
         "pandas", "xarray")
COMMANDS = {
    "rattle": ("bench/r1.yaml", ("scipy",), ()),
    "tipin": ("bench/t1.yaml", ("scipy",), ()),
    # the Wiebe closed-cycle pressure is two numpy quadratures (physics/engine/closed_cycle.py), no scipy
    "engine": ("scenarios/engine-i4-gasoline.yaml", ("scipy",), ()),
    # a measured pressure trace: its periodic spline is numpy too (physics/engine/periodic_spline.py)
    "engine trace": ("scenarios/engine-i4-diesel.yaml", ("scipy",), ()),
}
"""command [label] -> (scenario, packages it must not import besides NEVER, packages of NEVER it may import)"""


def _aot_current() -> bool:
    from drivenvh.solvers import compiled

    try:
        from drivenvh.solvers import _aot
    except ImportError:
        return False
    return int(_aot.source_hash()) == compiled.source_hash()


def loaded_modules(command, scenario, tmp_path):
    """Names in ``sys.modules`` after a whole ``drivenvh COMMAND SCENARIO -q`` run in a fresh process."""
    code = ("import sys\nfrom drivenvh.cli import main\n"
            f"sys.argv = ['drivenvh', {command!r}, {str(ROOT / scenario)!r}, '-q', '-o', {str(tmp_path / 'r.h5')!r}]\n"
            "try:\n    main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
            "print(' '.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    return set(out.stdout.split())


def _hits(modules, packages):
    """The packages of ``packages`` that ``modules`` holds (a package counts if any submodule is loaded)."""
    return sorted(p for p in packages if any(m == p or m.startswith(p + ".") for m in modules))


@pytest.mark.parametrize("command", COMMANDS)
def test_a_plain_command_imports_only_what_it_uses(command, tmp_path):
    scenario, also_never, allowed = COMMANDS[command]
    command = command.split()[0]
    if command != "engine" and not _aot_current():
        pytest.skip("compiled kernels missing or stale: numba's JIT runs, and numba imports scipy and numpy.ma")
    modules = loaded_modules(command, scenario, tmp_path)
    assert {"numpy", "h5py", "pydantic", "drivenvh.cli.runs"} <= modules        # the probe saw the run
    forbidden = (*(p for p in NEVER if p not in allowed), *also_never, *(("numba",) if _aot_current() else ()))
    assert not _hits(modules, forbidden), f"{command} imported {_hits(modules, forbidden)}"


def _name(info):
    return info.name or info.callback.__name__.replace("_", "-")


def test_app_for_a_command_line_holds_that_command_alone():
    names = [_name(info) for info in cli.app.registered_commands]
    assert len(names) == len(set(names)) >= 10
    for name in names:
        for args in ([name], [name, "x.yaml", "-q"], ["--max-memory", "8GB", name, "-h"],
                     ["--allow-path", "/tmp", "--version", name], ["--max-memory=1GB", name]):
            narrowed = cli.app_for(args)
            assert [_name(info) for info in narrowed.registered_commands] == [name], args
            assert narrowed.registered_callback is cli.app.registered_callback
    assert [_name(info) for info in cli.app.registered_commands] == names       # the app itself untouched


@pytest.mark.parametrize("args", [[], ["-h"], ["--version"], ["ratle"], ["--max-memory", "rattle"],
                                  ["--", "rattle"], ["--allow-path", "rattle"]])
def test_app_for_anything_else_is_the_whole_app(args):
    assert cli.app_for(args) is cli.app


def test_value_options_are_those_of_the_callback():
    """The options skipped when looking for the command name are the callback's options taking a value."""
    import typer.main

    group = typer.main.get_command(cli.app)
    taking_value = {opt for p in group.params if not getattr(p, "is_flag", False) for opt in p.opts}
    assert taking_value == set(cli._VALUE_OPTIONS)


@pytest.mark.parametrize("args", [["rattle", "-h"], ["tipin", "-h"], ["engine", "--no-such-option"],
                                  ["rattle", "--rpm"], ["validate"], ["sweep", "-h"]])
def test_the_narrowed_app_prints_what_the_whole_app_prints(args):
    runner = CliRunner()
    whole, narrowed = runner.invoke(cli.app, args), runner.invoke(cli.app_for(args), args)
    assert (narrowed.exit_code, narrowed.stdout, narrowed.stderr) == (whole.exit_code, whole.stdout, whole.stderr)
