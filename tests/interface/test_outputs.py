"""Outputs never clobber: not onto an input or the run's other output, an existing file replaced only
by a result of the same command (or --force), unwritable paths refused before the run, SIGTERM like
Ctrl-C (exit 143, no file left). Expected lines are written out here."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import drivenvh.cli as cli
from drivenvh.results import Dataset, Metric, RunResult
from drivenvh.runners import RUNNERS
from drivenvh.sweeps.journal import journal_paths

runner = CliRunner()
GOOD = "schema_version: 1\nname: demo\nengine: {bore: 86 mm}\nsimulation: {crank_resolution: 3 deg}\n"
calls = []


def fake_engine(spec, *, base_dir, speeds=None):
    calls.append(spec.name)
    return RunResult(command="engine", datasets={"x": Dataset(np.zeros(3), "-", "x")},
                     metrics={"m": Metric(1.0, "N*m")})


@pytest.fixture(autouse=True)
def patched(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(RUNNERS, "engine", fake_engine)
    calls.clear()


def run(*args):
    result = runner.invoke(cli.app, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result.exit_code, result.stderr.strip()


def fake_result(path, command):
    with h5py.File(path, "w") as handle:
        handle.attrs["drivenvh_version"] = "0"
        handle.attrs["command"] = command


def test_output_onto_the_scenario_or_its_parent_is_refused(write):
    parent = write("base.yaml", GOOD)
    child = write("child.yaml", "extends: base.yaml\nname: child\n")
    for target in (child, parent):
        assert run("engine", child, "-o", target) == (
            2, f"error: -o {target}: is an input of this run; choose another output file")
    assert parent.read_text() == GOOD and calls == []               # nothing run, nothing written


def test_two_outputs_on_one_file_are_refused(write):
    scenario = write("s.yaml", GOOD)
    assert run("engine", scenario, "-o", "r.h5", "--csv", "r.h5") == (
        2, "error: --csv r.h5: the same file as -o r.h5; give them different names")
    assert not os.path.exists("r.h5")


def test_existing_file_is_replaced_only_by_the_same_command_or_force(write, tmp_path):
    scenario = write("s.yaml", GOOD)
    (tmp_path / "notes.txt").write_text("keep me")
    assert run("engine", scenario, "-o", "notes.txt") == (
        2, "error: -o notes.txt: exists and is not a drivenvh result file; only a `engine` result is replaced "
           "(add --force to replace it anyway)")
    assert (tmp_path / "notes.txt").read_text() == "keep me"
    fake_result(tmp_path / "other.h5", "rattle")
    assert run("engine", scenario, "-o", "other.h5") == (
        2, "error: -o other.h5: exists and is a `rattle` result file; only a `engine` result is replaced "
           "(add --force to replace it anyway)")
    fake_result(tmp_path / "same.h5", "engine")
    assert run("engine", scenario, "-o", "same.h5", "-q")[0] == 0          # a rerun of the same command
    assert run("engine", scenario, "-o", "other.h5", "-q", "--force")[0] == 0
    with h5py.File(tmp_path / "other.h5") as handle:
        assert handle.attrs["command"] == "engine"


def test_unwritable_output_is_refused_before_the_run(write, tmp_path):
    scenario = write("s.yaml", GOOD)
    (tmp_path / "afile").write_text("")
    assert run("engine", scenario, "-o", "afile/r.h5") == (
        2, "error: -o afile/r.h5: cannot create folder afile: afile is not a folder")
    assert run("engine", scenario, "-o", tmp_path) == (2, f"error: -o {tmp_path}: is a directory, expected a file name")
    assert calls == []


def test_sweep_output_named_like_its_csv_is_refused(write):
    write("base.yaml", GOOD)
    sweep = write("sw.yaml", "schema_version: 1\ncommand: engine\nbase: base.yaml\n"
                             "parameters:\n  engine.bore: [80 mm, 90 mm]\n")
    assert run("sweep", sweep, "-o", "s.csv", "-j", "1") == (
        2, "error: --csv s.csv: the same file as -o s.csv; give them different names")
    assert run("sweep", sweep, "-o", "sw.yaml", "-j", "1") == (
        2, "error: -o sw.yaml: is an input of this run; choose another output file")
    assert sweep.read_text().startswith("schema_version: 1\ncommand: engine")


def test_sigterm_during_a_run_exits_143_without_a_file(write, tmp_path, monkeypatch):
    def terminated_engine(spec, *, base_dir, speeds=None):
        os.kill(os.getpid(), signal.SIGTERM)        # as `timeout` or a scheduler would
        return fake_engine(spec, base_dir=base_dir)

    monkeypatch.setitem(RUNNERS, "engine", terminated_engine)
    scenario = write("s.yaml", GOOD)
    assert run("engine", scenario, "-o", "r.h5") == (143, "drivenvh engine: terminated; no result file written")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_sigterm_wrapped_by_a_library_callback_still_exits_143(write, tmp_path, monkeypatch):
    # the signal lands inside a C callback (numba's unpickler) and comes back as a SystemError
    def wrapped_engine(spec, *, base_dir, speeds=None):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(30)
        except KeyboardInterrupt as exc:
            raise SystemError("<function _numba_unpickle> returned a result with an exception set") from exc
        return fake_engine(spec, base_dir=base_dir)

    monkeypatch.setitem(RUNNERS, "engine", wrapped_engine)
    scenario = write("s.yaml", GOOD)
    assert run("engine", scenario, "-o", "r.h5") == (143, "drivenvh engine: terminated; no result file written")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals")
@pytest.mark.parametrize(("signal_class", "code", "word"), [("Terminated", 143, "terminated"),
                                                            ("KeyboardInterrupt", 130, "interrupted")])
def test_a_signal_outside_the_command_handlers_says_so_with_its_exit_code(monkeypatch, capsys, signal_class, code,
                                                                          word):
    """Typer turns a KeyboardInterrupt that no command handler caught into a silent exit 130; the
    entry point names it and gives SIGTERM its 143."""
    import drivenvh.cli.scenario as cli_scenario
    from drivenvh import errors

    def interrupted(*args, **kwargs):
        raise getattr(errors, signal_class, KeyboardInterrupt)()

    monkeypatch.setattr(cli_scenario, "_validate_one", interrupted)
    monkeypatch.setattr(sys, "argv", ["drivenvh", "validate", "x.yaml"])
    with pytest.raises(SystemExit) as exit_info:
        cli._main()
    assert exit_info.value.code == code
    assert capsys.readouterr().err.strip() == f"drivenvh: {word}"


def test_an_interrupted_worker_pool_has_closed_its_wakeup_pipe_before_the_exit_hook_runs():
    """The interpreter's exit hook writes to each pool's wake-up pipe; a pool still closing it then
    prints an 'Exception ignored' traceback after the one-line message. An interrupted pool is
    therefore stopped before the exception leaves it."""
    from concurrent.futures import process as pool_module

    from drivenvh.sweeps.executors import _run_local

    ref = "drivenvh.runners.engine:run_engine"
    stream = _run_local(iter([{"runner": ref}] * 4), 2, ref)     # a payload without options: KeyError
    next(stream)
    with pytest.raises(KeyError):
        list(stream)
    wakeups = list(pool_module._threads_wakeups.items())
    assert wakeups
    assert all(wakeup._closed and not thread.is_alive() for thread, wakeup in wakeups)


def test_sigterm_of_a_sweep_keeps_the_journal_and_exits_143(tmp_path):
    (tmp_path / "base.yaml").write_text(GOOD)
    sweep = tmp_path / "sw.yaml"
    sweep.write_text("schema_version: 1\ncommand: engine\nbase: base.yaml\nparameters:\n"
                     "  operating_point.speed: {linspace: [1000 rpm, 4000 rpm, 3000]}\n")   # ~10 s of cases
    out = tmp_path / "out.h5"
    journal, _ = journal_paths(out)
    process = subprocess.Popen([sys.executable, "-m", "drivenvh", "sweep", str(sweep), "-j", "2", "-o", str(out),
                                "-q"], stderr=subprocess.PIPE, text=True)
    import time

    end = time.monotonic() + 120           # a cap against a stuck test, not a timing assertion
    while not (journal.exists() and len(journal.read_bytes().splitlines()) > 3) and process.poll() is None:
        assert time.monotonic() < end
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    assert stderr.strip() == (f"drivenvh sweep: terminated; finished cases are kept in {out}.journal: rerun the same "
                              "command with --resume to continue")
    assert journal.exists() and not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]
