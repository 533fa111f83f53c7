"""Long runs: SIGTERM and Ctrl-C act while the compiled kernel runs, and a run estimates its time first.

The step counts are checked against arithmetic and the kernel's own count: a rattle run takes
between duration / free-flight step and duration / contact step steps, plus one per located event
and per segment boundary; the multipliers (speeds, twin and check runs, shapers, model errors,
cases over workers) multiply.  No assertion on a measured time: that SIGTERM does not wait for a
running kernel call is shown with kernel calls that never return.
"""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import ROOT
from typer.testing import CliRunner

import drivenvh.cli as cli
from drivenvh.errors import ScenarioError, Terminated, raise_terminated
from drivenvh.results import RunResult
from drivenvh.runners import RUNNERS
from drivenvh.runners.runtime import (
    RATTLE_RUNS,
    TIME_ENV,
    estimate_time,
    kernel_steps,
    parse_duration,
    sweep_estimate,
)
from drivenvh.scenario import load_scenario
from drivenvh.solvers import interruptible

runner = CliRunner()
SCENARIOS = ROOT / "scenarios"
DCT = SCENARIOS / "network-dct.yaml"
# the fuzzing case: a 1e-9 kg*m^2 loose wheel makes the contact step ~1.6e-8 s (1.5e7 steps for 0.25 s)
TINY_WHEEL = ["network.bodies.gear_1st.inertia=1e-9 kg*m^2", "simulation.duration=0.25 s",
              "simulation.settle=0.05 s"]


@pytest.fixture(autouse=True)
def _default_limit(monkeypatch, tmp_path):
    monkeypatch.setenv(TIME_ENV, "")         # restored after the test (the CLI stores --max-time here)
    monkeypatch.chdir(tmp_path)


def lines(*args):
    res = runner.invoke(cli.app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stderr.strip().splitlines()


# ------------------------------------------------------------------------------------------------
# signals during a kernel call
# ------------------------------------------------------------------------------------------------
def test_a_signal_ends_the_wait_for_a_kernel_call_while_it_still_runs(monkeypatch):
    monkeypatch.setattr(interruptible, "_abandoned", [])
    release = threading.Event()
    ran_in = []

    def kernel(value):                       # blocks with the GIL released, as the compiled kernels do
        ran_in.append(threading.current_thread())
        release.wait(60)
        return value

    previous = signal.signal(signal.SIGTERM, raise_terminated)
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGTERM))
    try:
        timer.start()
        with pytest.raises(Terminated):
            interruptible.call(kernel, 1)
        assert interruptible.abandoned()      # the call was left running, not waited for
    finally:
        timer.cancel()
        signal.signal(signal.SIGTERM, previous)
        release.set()
    assert ran_in[0] is not threading.main_thread()
    assert interruptible.call(kernel, 2) == 2
    for _ in range(500):
        if not interruptible.abandoned():
            break
        time.sleep(0.01)
    assert not interruptible.abandoned()      # the abandoned call returned once released


def test_a_kernel_call_still_running_at_the_deadline_raises_the_limit_error(monkeypatch):
    monkeypatch.setattr(interruptible, "_abandoned", [])
    release = threading.Event()
    # a handled signal is what sends a call to the worker thread (whatever other tests left installed)
    previous = signal.signal(signal.SIGTERM, raise_terminated)
    interruptible.set_deadline(time.monotonic() + 0.2, lambda: ScenarioError("over the limit"))
    try:
        with pytest.raises(ScenarioError, match="over the limit"):
            interruptible.call(release.wait, 60)
        assert interruptible.abandoned()
        with pytest.raises(ScenarioError, match="over the limit"):     # past it: no further call starts
            interruptible.call(lambda: None)
    finally:
        interruptible.set_deadline(None)
        signal.signal(signal.SIGTERM, previous)
        release.set()
    assert interruptible.call(lambda: 3) == 3


def test_kernel_errors_and_results_come_back_through_the_worker_thread():
    def failing():
        raise ValueError("bad array")

    with pytest.raises(ValueError, match="bad array"):
        interruptible.call(failing)
    assert interruptible.call(lambda a, b: a + b, 2, 3) == 5


def test_a_process_whose_signals_the_os_handles_calls_the_kernel_directly():
    # pool workers: SIGINT ignored, SIGTERM default (it ends them at once): no thread per call
    ran_in = []
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN), signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        interruptible.call(lambda: ran_in.append(threading.current_thread()))
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
    assert ran_in == [threading.main_thread()]


def test_the_rattle_kernel_runs_in_a_worker_thread_without_the_gil():
    from drivenvh.solvers import _rk4, build_aot, compiled

    assert compiled.kernel("rattle").__wrapped__ is not None
    assert _rk4._kernel_forced.targetoptions["nogil"] is True            # the JIT kernel
    source = build_aot._c_source([("k", ["float64"], ["float64"], None, "sym")], 0, [])
    assert source.index("Py_BEGIN_ALLOW_THREADS") < source.index("sym(a0);") < source.index("Py_END_ALLOW_THREADS")


# The child process runs the CLI with every interruptible kernel replaced by a call that never returns
# (wrapped exactly as the compiled kernels are): a process that exits after SIGTERM has not waited for
# its kernel call, whatever the machine's speed or load. Each entered call prints one line.
_NEVER_RETURNING_KERNEL = """
import runpy, sys, threading
from drivenvh.solvers import compiled

def never_returns(*args):
    sys.stderr.write("kernel call entered\\n")
    sys.stderr.flush()
    threading.Event().wait()

for name in compiled.INTERRUPTIBLE:
    compiled._LOADED[name] = compiled._interruptible(name, never_returns)
runpy.run_module("drivenvh", run_name="__main__")
"""


def _terminate_inside_kernel_calls(tmp_path, cli_args: list[str], calls: int) -> tuple[int, str, list[str]]:
    """Start the CLI with never-returning kernels, SIGTERM it once ``calls`` kernel calls run.

    Returns the exit code, the stderr after the signal and the lines before it.
    """
    process = subprocess.Popen([sys.executable, "-c", _NEVER_RETURNING_KERNEL, *cli_args], cwd=tmp_path,
                               stderr=subprocess.PIPE, text=True)
    try:
        before = []
        while before.count("kernel call entered") < calls:
            line = process.stderr.readline()
            assert line, f"exited before {calls} kernel calls: {before}"
            before.append(line.strip())
        process.send_signal(signal.SIGTERM)
        _, rest = process.communicate(timeout=120)   # a process waiting for its kernel never ends
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    return process.returncode, rest, before


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals")
def test_sigterm_during_a_kernel_call_exits_143_without_waiting_for_it_or_writing_a_file(tmp_path):
    (tmp_path / "dct.yaml").write_text(DCT.read_text())
    code, rest, before = _terminate_inside_kernel_calls(
        tmp_path, ["rattle", "dct.yaml", "-o", "r.h5", "--set", "simulation.duration=245 s", "--set",
                   "simulation.settle=1 s", "--set", "simulation.output_step=0.1 s"], calls=1)
    assert before[0].startswith("rattle: estimated "), before
    assert code == 143, rest
    assert rest.strip().splitlines()[-1] == "drivenvh rattle: terminated; no result file written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dct.yaml"]       # no result, no temporary file


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals")
def test_sigterm_of_a_speed_map_does_not_wait_for_its_running_speeds(tmp_path):
    # the speeds run in threads, two kernel calls at once with -j 2: SIGTERM leaves both
    (tmp_path / "dct.yaml").write_text(DCT.read_text())
    code, rest, _ = _terminate_inside_kernel_calls(
        tmp_path, ["rattle", "dct.yaml", "-o", "r.h5", "-j", "2", "--rpm", "1000,1100,1200"], calls=2)
    assert code == 143, rest
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dct.yaml"]


def test_a_run_longer_than_its_estimate_stops_at_the_limit(tmp_path):
    # a 1e-9 kg*m^2 output shaft chatters between its meshes: ~10 located events per contact step, a
    # run far longer than its estimate; the limit (1.5x the estimate) stops it, exit 2, nothing written
    sets = ["network.bodies.output.inertia=1e-9 kg*m^2", "simulation.duration=0.03 s", "simulation.settle=0.01 s"]
    estimate = estimate_time("rattle", load_scenario(DCT, sets), {}, SCENARIOS)
    limit = f"{max(1.5 * estimate.seconds, 1.0):.3f}s"
    (tmp_path / "dct.yaml").write_text(DCT.read_text())
    args = [sys.executable, "-m", "drivenvh", "--max-time", limit, "rattle", "dct.yaml", "-o", "r.h5"]
    args += [x for item in sets for x in ("--set", item)]
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: rattle: stopped after {limit[:-1]}"[:28]), err
    assert "or raise the limit with --max-time DURATION" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dct.yaml"]


# ------------------------------------------------------------------------------------------------
# the estimate
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["rattle-cold-oil.yaml", "rattle-baseline.yaml", "network-dct.yaml"])
def test_the_step_count_brackets_the_steps_the_kernel_takes(name):
    from drivenvh.assembly.rattle import build_system, initial_state
    from drivenvh.solvers import simulate
    from drivenvh.solvers.system import segment_bounds

    spec = load_scenario(SCENARIOS / name, ["simulation.duration=0.2 s", "simulation.settle=0.1 s"])
    system, info = build_system(spec, base_dir=SCENARIOS, speed=spec.operating_point.speed)
    dt, n_contact, n_free = kernel_steps(system, 0.2, spec.simulation.step)
    kr = simulate(system, initial_state(system, info), t_end=0.2, t_record=0.1, dt=dt, output_step=None,
                  cycle_period=info.excitation_period)
    boundaries = segment_bounds(0.2, 0.1, info.excitation_period)[0].size
    assert kr.success
    # free flight at dt_free, contact at dt; each located event and each segment end splits one step
    assert n_free <= kr.n_steps <= n_contact + kr.n_events + boundaries, (n_free, kr.n_steps, n_contact)
    if name == "rattle-cold-oil.yaml":       # thick oil: the meshes never separate, every step is a contact step
        assert n_contact <= kr.n_steps <= n_contact + kr.n_events + boundaries


def test_the_estimate_counts_every_run_of_a_command():
    spec = load_scenario(SCENARIOS / "rattle-baseline.yaml")
    w = float(spec.operating_point.speed)
    one = estimate_time("rattle", spec, {"speeds": [w]}, SCENARIOS)
    dt, n_contact, _ = kernel_steps(_system(spec, w), spec.simulation.duration, spec.simulation.step)
    assert one.steps == pytest.approx(RATTLE_RUNS * spec.simulation.duration / dt, rel=1e-12)
    assert estimate_time("rattle", spec, {"speeds": [w] * 3}, SCENARIOS).steps == pytest.approx(3 * one.steps)
    # threshold: two check runs per speed (drag at 1.1x and 0.9x its threshold), none without --check
    assert estimate_time("threshold", spec, {"speeds": [w] * 4}, SCENARIOS).steps == pytest.approx(8 * n_contact)
    assert estimate_time("threshold", spec, {"check": False}, SCENARIOS).seconds == 0.0
    tip = load_scenario(SCENARIOS / "tipin-2nd-gear.yaml")
    n = int(tip.simulation.duration / tip.simulation.step) + 1
    assert estimate_time("tipin", tip, {}, SCENARIOS).steps == 2 * n                 # none + the shaper
    assert estimate_time("tipin", tip, {"compare": True, "robustness": [0.1] * 5}, SCENARIOS).steps == 7 * 6 * n
    assert estimate_time("engine", spec, {}, SCENARIOS) is None                      # no time integration
    per_case = estimate_time("rattle", spec, {}, SCENARIOS)
    sweep = sweep_estimate(100, per_case, workers=4)
    assert sweep.seconds == pytest.approx(25 * per_case.seconds) and sweep.steps == pytest.approx(100 * one.steps)


def _system(spec, speed):
    from drivenvh.assembly.rattle import build_system

    return build_system(spec, base_dir=SCENARIOS, speed=speed)[0]


@pytest.mark.parametrize(("text", "seconds"), [("10min", 600.0), ("2 h", 7200.0), ("90s", 90.0), ("600", 600.0),
                                               ("1.5d", 129600.0), ("1e3", 1000.0)])
def test_durations(text, seconds):
    assert parse_duration(text) == seconds


def test_a_bad_duration_is_one_line():
    with pytest.raises(ScenarioError, match=r"^--max-time soon: expected a duration such as 10min"):
        parse_duration("soon")
    assert lines("--max-time", "0s", "validate", DCT) == (
        2, ["error: --max-time 0s: expected a duration such as 10min, 2h, 90s or 600 (seconds)"])


def test_the_tiny_wheel_is_refused_with_the_estimate_and_how_to_raise_the_limit(monkeypatch, tmp_path):
    ran = []
    monkeypatch.setitem(RUNNERS, "rattle", lambda *a, **k: ran.append(1))
    sets = [x for item in TINY_WHEEL for x in ("--set", item)]
    code, err = lines("--max-time", "5s", "rattle", DCT, "-o", tmp_path / "r.h5", *sets)
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("error: rattle: would take about ")
    assert "steps at the contact step 1.6" in err[0] and "e-08 s" in err[0]
    assert err[0].endswith("or raise the limit with --max-time DURATION (e.g. 2h)")
    assert not ran and not (tmp_path / "r.h5").exists()


def test_a_long_but_allowed_run_prints_its_estimate_first(monkeypatch, tmp_path):
    seen = []

    def fake(spec, *, base_dir, **options):
        seen.append(spec.name)
        return RunResult(command="rattle", datasets={}, metrics={})

    monkeypatch.setitem(RUNNERS, "rattle", fake)
    sets = [x for item in TINY_WHEEL for x in ("--set", item)]
    code, err = lines("rattle", DCT, "-o", tmp_path / "r.h5", "-j", "1", *sets)
    assert code == 0 and seen, err
    assert err[0].startswith("rattle: estimated ") and err[0].endswith("the limit is 10 min (--max-time)")
    code, err = lines("rattle", DCT, "-o", tmp_path / "r.h5", "-q", "--force", *sets)   # quiet: nothing
    assert code == 0 and err == []


def test_a_sweep_beyond_the_limit_is_refused_before_any_case_runs(tmp_path):
    (tmp_path / "base.yaml").write_text((SCENARIOS / "rattle-baseline.yaml").read_text())
    (tmp_path / "sw.yaml").write_text("schema_version: 1\ncommand: rattle\nbase: base.yaml\nparameters:\n"
                                      "  operating_point.speed: {linspace: [\"800 rpm\", \"3000 rpm\", 400]}\n")
    code, err = lines("--max-time", "30s", "sweep", tmp_path / "sw.yaml", "-j", "2", "-o", tmp_path / "s.h5")
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("error: sweep ") and " would take about " in err[0] and "400 case(s) x " in err[0]
    assert "/ 2 worker(s)" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.yaml", "sw.yaml"]
