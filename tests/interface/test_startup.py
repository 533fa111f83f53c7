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

# what no plain run command needs: plotting, cluster, process pools, masked arrays, terminal UI,
# package metadata (pydantic's plugin search, which the CLI skips: drivenvh/cli/_pydantic_plugins.py)
# and the packaged-resource machinery (with tempfile), which only a run of a built-in default scenario uses
NEVER = ("matplotlib", "dask", "distributed", "multiprocessing", "concurrent.futures", "numpy.ma", "rich",
         "pandas", "xarray", "importlib.metadata", "importlib.resources", "tempfile")
COMMANDS = {
    # no pressure trace in the scenario: its reader is not imported
    "rattle": ("bench/r1.yaml", ("scipy", "drivenvh.io.pressure_trace"), ()),
    "tipin": ("bench/t1.yaml", ("scipy", "drivenvh.io.pressure_trace"), ()),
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


def loaded_modules(command, scenario, tmp_path, env=None):
    """Names in ``sys.modules`` after a whole ``drivenvh COMMAND SCENARIO -q`` run in a fresh process."""
    code = ("import sys\nfrom drivenvh.cli import main\n"
            f"sys.argv = ['drivenvh', {command!r}, {str(ROOT / scenario)!r}, '-q', '-o', {str(tmp_path / 'r.h5')!r}]\n"
            "try:\n    main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
            "print(' '.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path,
                         env=env)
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


def test_the_cli_skips_the_plugin_search_unless_plugins_are_configured(tmp_path):
    """Without ``PYDANTIC_DISABLE_PLUGINS`` the CLI runs pydantic with the no-plugin loader; with it
    (any value, even empty) pydantic's own loader runs, reading the package metadata."""
    import os

    if not _aot_current():
        pytest.skip("compiled kernels missing or stale: numba's JIT runs, and numba reads package metadata")
    env = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    assert "importlib.metadata" not in loaded_modules("rattle", "bench/r1.yaml", tmp_path, env)
    assert "importlib.metadata" in loaded_modules("rattle", "bench/r1.yaml", tmp_path,
                                                  {**env, "PYDANTIC_DISABLE_PLUGINS": ""})


def test_the_no_plugin_loader_has_every_name_pydantic_takes_from_its_loader():
    """pydantic imports names from its plugin loader module; the CLI's stand-in must define each."""
    import re

    import pydantic

    from drivenvh.cli import _pydantic_plugins

    names = set()
    for source in Path(pydantic.__file__).parent.rglob("*.py"):
        for match in re.finditer(r"from \.?_loader import ([\w, ]+)|_loader\.(\w+)", source.read_text()):
            names.update(n.strip() for n in (match.group(1) or match.group(2)).split(","))
    assert "get_plugins" in names
    assert all(hasattr(_pydantic_plugins, name) for name in names), names
    assert list(_pydantic_plugins.get_plugins()) == []


def test_scenario_models_are_defined_the_cheap_way():
    """Two measured costs of defining the schema at every start stay out: a default factory that is
    a model class (pydantic then generates that class's signature from all its fields to inspect
    it; :func:`drivenvh.scenario.base.default_of` wraps it) and string annotations (``from
    __future__ import annotations``: pydantic compiles each one again)."""
    import inspect

    from pydantic import BaseModel

    import drivenvh.scenario as package
    from drivenvh.scenario.model import Scenario

    seen, todo = set(), [Scenario]
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        for name, info in model.model_fields.items():
            factory = info.default_factory
            assert not (isinstance(factory, type) and issubclass(factory, BaseModel)), f"{model.__name__}.{name}"
        todo += [m for m in _nested_models(model) if m not in seen]
    assert len(seen) > 30
    for path in Path(package.__file__).parent.glob("*.py"):
        source = path.read_text()
        if "(StrictModel)" in source:
            assert "from __future__ import annotations" not in source, path.name
    factory = Scenario.model_fields["engine"].default_factory
    assert not isinstance(factory, type) and inspect.signature(factory).parameters == {}
    assert issubclass(Scenario, BaseModel)


def _nested_models(model):
    """The model classes a model's fields refer to (through unions, lists, Annotated, Optional)."""
    import typing

    from pydantic import BaseModel

    out, stack = [], [info.annotation for info in model.model_fields.values()]
    while stack:
        tp = stack.pop()
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            out.append(tp)
        stack += list(typing.get_args(tp))
    return out


@pytest.mark.parametrize(("env", "expected"), [({}, 1), ({"OMP_NUM_THREADS": "2"}, 2),
                                               ({"OPENBLAS_NUM_THREADS": "2"}, 2)])
def test_the_cli_starts_openblas_with_one_thread_unless_configured(env, expected):
    """numpy's OpenBLAS starts one worker thread per core at import (~60 ms of CPU here); the CLI
    starts it with one unless the environment sets a thread count. The machine's core count must
    exceed 1 for the default to be visible."""
    import os

    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: OpenBLAS starts one thread anyway")
    base = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS",
                                                              "OMP_NUM_THREADS")}
    code = ("import drivenvh.cli, numpy\nfrom threadpoolctl import threadpool_info\n"
            "print(max(i['num_threads'] for i in threadpool_info() if i['internal_api'] == 'openblas'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**base, **env})
    assert int(out.stdout) == min(expected, os.cpu_count() or 1)


@pytest.mark.parametrize(("before", "enabled", "frozen"), [("", True, True), ("gc.disable()", False, False)])
def test_the_cli_imports_with_the_collector_paused_then_frozen_and_on_again(before, enabled, frozen):
    """drivenvh/cli/_gc.py: the collector is off while the CLI imports, the objects imported are then
    frozen out of its way and it runs again; a collector switched off before stays off, untouched."""
    code = ("import gc, sys\n" + before + "\n"
            "seen = []\n"
            "class Spy:\n"                       # records the collector's state when typer is imported
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'typer':\n"
            "            seen.append(gc.isenabled())\n"
            "sys.meta_path.insert(0, Spy())\n"
            "import drivenvh.cli\n"
            "print(seen[0], gc.isenabled(), gc.get_freeze_count() > 1000)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", str(enabled), str(frozen)]


def test_the_python_api_leaves_the_collector_alone():
    code = "import gc, drivenvh\nfrom drivenvh.scenario import load_scenario\nprint(gc.isenabled(), gc.get_freeze_count())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "0"]


def test_the_command_table_names_the_module_of_every_command_in_help_order():
    """``drivenvh.cli.COMMAND_MODULES`` (the entry point imports only the module of the command it
    runs) lists every registered command, with the module that defines it, in ``--help`` order."""
    found = [(_name(info), info.callback.__module__) for info in cli.app.registered_commands]
    assert found == [(name, f"drivenvh.cli.{module}") for name, module in cli.COMMAND_MODULES.items()]


@pytest.mark.parametrize("command", ["rattle", "validate", "sweep", "plot"])
def test_a_command_line_imports_only_the_command_module_it_runs(command):
    """The entry point registers the named command's module alone; ``drivenvh.cli.app`` still holds
    every command, in ``--help`` order, once asked for."""
    import json

    code = ("import json, sys\nimport drivenvh.cli as cli\n"
            f"narrowed = cli.app_for([{command!r}, 'x.yaml'])\n"
            "print(json.dumps([sorted({m for m in cli.COMMAND_MODULES.values() if 'drivenvh.cli.' + m in sys.modules}),"
            " [i.name or i.callback.__name__ for i in narrowed.registered_commands],"
            " [i.name or i.callback.__name__ for i in cli.app.registered_commands]]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    imported, narrowed, whole = json.loads(out)
    module = cli.COMMAND_MODULES[command]
    assert imported == [module], imported
    assert narrowed == [command]
    assert [name.replace("_", "-") for name in whole] == list(cli.COMMAND_MODULES)
