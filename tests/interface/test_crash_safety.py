"""Crash-safe sweeps: SIGKILL of the parent, stale locks, damaged journals (real subprocesses).

The reference is the same sweep run without interruption; the resumed CSV must equal it byte
for byte. Expected messages are written out here.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drivenvh.sweeps.journal import journal_paths, record_checksum
from drivenvh.sweeps.plan import load_sweep
from drivenvh.sweeps.run import run_sweep

BASE = """\
schema_version: 1
name: crash-test-engine
engine: {cylinders: 4, bore: "86 mm", stroke: "86 mm", conrod: "143 mm"}
operating_point: {speed: "2000 rpm", imep: "8 bar"}
simulation: {crank_resolution: "6 deg"}
"""

SWEEP = """\
schema_version: 1
name: crash
command: engine
base: base.yaml
parameters:
  engine.bore: {linspace: ["80 mm", "90 mm", 4]}
  operating_point.speed: {linspace: ["1000 rpm", "4000 rpm", 5]}
"""


@pytest.fixture
def sweep_file(tmp_path):
    (tmp_path / "base.yaml").write_text(BASE)
    path = tmp_path / "crash.yaml"
    path.write_text(SWEEP)
    return path


@pytest.fixture
def long_sweep_file(sweep_file):
    """200 cases (about 1 s of engine runs on 2 workers): long enough to be killed mid-sweep."""
    sweep_file.write_text(SWEEP.replace('"90 mm", 4]', '"90 mm", 8]').replace('"4000 rpm", 5]', '"4000 rpm", 25]'))
    return sweep_file


def _children(pid):
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(condition, limit=120.0):
    """Poll until ``condition()`` (a cap against a stuck test, not a timing assertion)."""
    end = time.monotonic() + limit
    while not condition():
        if time.monotonic() > end:
            pytest.fail("condition not reached")
        time.sleep(0.05)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal and /proc are Linux")
def test_sigkill_of_the_sweep_parent_then_resume_gives_the_uninterrupted_csv(long_sweep_file, tmp_path):
    sweep_file = long_sweep_file
    # the reference and the resume run in this process (warm: no interpreter start, the engine models
    # of the reference cached); only the sweep that is killed is a separate process
    from typer.testing import CliRunner

    import drivenvh.cli as cli

    reference = tmp_path / "ref.csv"
    run_sweep(load_sweep(sweep_file), tmp_path / "ref.h5", jobs=1, csv=reference)
    out, csv = tmp_path / "out.h5", tmp_path / "out.csv"
    journal, _ = journal_paths(out)
    args = ["sweep", str(sweep_file), "-j", "2", "-o", str(out), "--csv", str(csv)]
    parent = subprocess.Popen([sys.executable, "-m", "drivenvh", *args, "-q"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE)
    _wait_for(lambda: journal.exists() and len(journal.read_bytes().splitlines()) > 2 or parent.poll() is not None)
    workers = _children(parent.pid)
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    assert parent.returncode == -signal.SIGKILL, parent.stderr.read()
    assert workers, "the sweep ran no worker processes"
    _wait_for(lambda: not any(_alive(w) for w in workers), limit=10.0)    # died with their parent
    assert not out.exists() and journal.exists()
    finished = len(journal.read_bytes().splitlines()) - 1
    assert 0 < finished < 200                      # killed mid-sweep: some cases journaled, not all

    resumed = CliRunner().invoke(cli.app, [*args, "--resume"])
    assert resumed.exit_code == 0, resumed.stderr
    assert "Traceback" not in resumed.stderr
    assert f"warning: took over the journal lock of process {parent.pid} on " in resumed.stderr
    assert csv.read_bytes() == reference.read_bytes()
    assert not journal.exists() and not journal.with_name(journal.name + ".lock").exists()


def test_the_watchdog_sees_the_parent_change():
    # simulated: a watchdog told its parent is some other pid sees "the parent changed" at once
    import threading

    from drivenvh.sweeps.executors import parent_watchdog

    orphaned = threading.Event()
    parent_watchdog(os.getppid() + 1_000_000, period=0.01, on_orphan=orphaned.set)
    assert orphaned.wait(timeout=30.0)                 # a cap, not a timing assertion


def test_without_the_parent_death_signal_the_watchdog_ends_an_orphaned_worker(tmp_path):
    # real: a parent process forks a worker that uses only the watchdog (as off Linux); SIGKILL of
    # the parent re-parents the worker, whose watchdog then ends it
    script = (
        "import os, sys, time\n"
        "from drivenvh.sweeps.executors import die_with_parent\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    armed = die_with_parent(pdeathsig=False)\n"
        "    print(os.getpid(), armed, flush=True)\n"
        "    time.sleep(600)\n"
        "    os._exit(0)\n"
        "time.sleep(600)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        worker_pid, armed = parent.stdout.readline().split()
        worker = int(worker_pid)
        assert armed == "False" and _running(worker)
    finally:
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
    _wait_for(lambda: not _running(worker), limit=60.0)


def _running(pid):
    """Alive and not a zombie (/proc on Linux; elsewhere signal 0)."""
    if Path("/proc").is_dir():
        return _alive(pid)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def quick_runner(spec, *, base_dir, speeds=None):
    """A stand-in runner (the journal is under test, not the physics): one metric per case."""
    from drivenvh.results import Metric, RunResult

    return RunResult(command="engine", datasets={},
                     metrics={"bore_speed": Metric(spec.engine.bore * spec.operating_point.speed, "m*rad/s")})


def test_damaged_journal_records_are_reported_and_rerun(sweep_file, tmp_path):
    plan = load_sweep(sweep_file)
    reference = tmp_path / "ref.csv"
    run_sweep(plan, tmp_path / "ref.h5", jobs=1, csv=reference, runner=quick_runner)

    class Stop(Exception):
        pass

    def stop_after_eight(done, total, failed):
        if done >= 8:
            raise Stop                              # 8 of the 20 cases journaled

    out = tmp_path / "out.h5"
    with pytest.raises(Stop):
        run_sweep(plan, out, jobs=1, progress=stop_after_eight, max_batch=2, runner=quick_runner)
    journal, _ = journal_paths(out)
    lines = journal.read_text().splitlines()
    header, records = lines[0], [json.loads(line) for line in lines[1:]]
    edited = dict(records[0], metrics={})                       # edited by hand: checksum no longer matches
    foreign = dict(records[1], case=999)
    foreign["crc"] = record_checksum(foreign)                    # well-formed, but no such case
    duplicate = records[2]
    text = "\n".join([header, json.dumps(edited), *map(json.dumps, records[1:]), "{not json", json.dumps(foreign),
                      json.dumps(duplicate), '["a list"]']) + "\n"
    journal.write_text(text)
    resumed = run_sweep(plan, out, jobs=1, csv=tmp_path / "out.csv", resume=True, runner=quick_runner)
    problems = [w for w in resumed.warnings if w.startswith("out.h5.journal line")]
    n = len(records)
    assert problems == [
        "out.h5.journal line 2: checksum mismatch (edited or corrupted); the case reruns",
        f"out.h5.journal line {n + 2}: not valid JSON; the case reruns",
        f"out.h5.journal line {n + 3}: case index 999 out of range 0..19; the case reruns",
        f"out.h5.journal line {n + 4}: duplicate record of case {duplicate['case']}; the case reruns",
        f"out.h5.journal line {n + 5}: not a record (list); the case reruns",
    ]
    assert resumed.n_resumed == n - 1 and resumed.n_run == 20 - (n - 1)
    assert (tmp_path / "out.csv").read_bytes() == reference.read_bytes()


def test_a_live_lock_refuses_a_second_sweep(sweep_file, tmp_path):
    out = tmp_path / "out.h5"
    journal, _ = journal_paths(out)
    journal.write_text("")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, sys, time, os\n"
        f"h = open({str(journal) + '.lock'!r}, 'a+b'); fcntl.lockf(h.fileno(), fcntl.LOCK_EX)\n"
        "h.write(('{\"pid\": %d}' % os.getpid()).encode()); h.flush(); print('locked', flush=True)\n"
        "sys.stdin.read()\n")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        result = subprocess.run([sys.executable, "-m", "drivenvh", "sweep", str(sweep_file), "-o", str(out),
                                 "--resume", "-q"],
                                capture_output=True, text=True, timeout=120)
    finally:
        holder.stdin.close()
        holder.wait()
    assert result.returncode == 2
    assert result.stderr.strip() == (f"error: {journal}: another drivenvh sweep (process {holder.pid}) is writing "
                                     "this journal")


def test_dask_without_live_workers_stops_cleanly_with_the_journal(sweep_file, tmp_path):
    distributed = pytest.importorskip("distributed")
    import logging

    from drivenvh.errors import SolverError

    cluster = distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None,
                                       silence_logs=logging.ERROR)
    client = distributed.Client(cluster)
    keys = []
    submit = client.submit

    def recording_submit(*args, **kwargs):
        keys.append(kwargs["key"])
        return submit(*args, **kwargs)

    client.submit = recording_submit
    try:
        runs = []
        for name in ("a", "b"):             # two sweeps of one definition on one cluster
            out = tmp_path / name / "out.h5"
            with pytest.raises(SolverError, match=r"^no Dask worker alive for 0.5 s \(--worker-timeout\); \d+ "
                                                  r"task\(s\) unfinished, --resume reruns them$"):
                run_sweep(load_sweep(sweep_file), out, scheduler=client, jobs=1, worker_timeout=0.5)
            journal, _ = journal_paths(out)
            assert journal.exists() and not out.exists()
            assert json.loads(journal.read_text().splitlines()[0])["n_cases"] == 20
            runs.append(set(keys))
            keys.clear()
        assert runs[0] and runs[1] and not runs[0] & runs[1]      # per-run token: no shared task key
    finally:
        client.close()
        cluster.close()
