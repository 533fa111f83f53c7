"""The sweep process streams: records go to the journal, the result files are written from it in chunks.

Expected values come from outside the program: the identity of the files written in one chunk and
in many, and the swept values themselves (engine speeds converted by 1 rpm = 2 pi/60 rad/s).
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

import drivenvh.io.sweep_file as sweep_file
import drivenvh.sweeps.run as sweep_run
from drivenvh.sweeps.journal import Journal, journal_paths
from drivenvh.sweeps.plan import load_sweep
from drivenvh.sweeps.run import run_sweep

RPM = 2 * math.pi / 60

BASE = """\
schema_version: 1
name: stream-test-engine
engine: {cylinders: 4, bore: "86 mm", stroke: "86 mm", conrod: "143 mm"}
operating_point: {speed: "2000 rpm", imep: "8 bar"}
simulation: {crank_resolution: "6 deg"}
"""

SWEEP = """\
schema_version: 1
name: stream
command: engine
base: base.yaml
parameters:
  operating_point.load_fraction: [null, 0.5]
  operating_point.speed: {linspace: ["1000 rpm", "3000 rpm", 5]}
"""


def _tables(path):
    with h5py.File(path, "r") as handle:
        return handle["sweep/parameters"][()], handle["sweep/metrics"][()], handle["summary"].attrs["tables_json"]


def test_chunked_result_files_equal_one_chunk_and_rows_are_optional(write, tmp_path, monkeypatch):
    write("base.yaml", BASE)
    plan = load_sweep(write("stream.yaml", SWEEP))
    assert plan.n_cases == 10
    one = run_sweep(plan, tmp_path / "one.h5", jobs=1, csv=tmp_path / "one.csv")
    monkeypatch.setattr(sweep_file, "ROWS_PER_CHUNK", 3)
    monkeypatch.setattr(sweep_run, "ROWS_KEPT", 4)
    many = run_sweep(plan, tmp_path / "many.h5", jobs=2, csv=tmp_path / "many.csv", max_batch=2)
    assert (tmp_path / "many.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()
    p1, m1, s1 = _tables(tmp_path / "one.h5")
    p2, m2, s2 = _tables(tmp_path / "many.h5")
    assert p1.tobytes() == p2.tobytes() and s1 == s2
    assert list(m1.dtype.names) == list(m2.dtype.names)
    for name in m1.dtype.names:
        assert np.array_equal(m1[name], m2[name], equal_nan=m1[name].dtype.kind == "f"), name
    # every second case asks for load_fraction without full_load_imep: refused by the runner
    assert one.n_failed == many.n_failed == 5 and [c for c, _ in many.failures] == [5, 6, 7, 8, 9]
    assert list(p1["case"]) == list(range(10))
    np.testing.assert_allclose(p1["operating_point.speed"][:5], np.linspace(1000, 3000, 5) * RPM, rtol=1e-15)
    assert many.rows is None and len(one.rows) == 10          # more cases than ROWS_KEPT: not kept
    kept = run_sweep(plan, tmp_path / "kept.h5", jobs=1, keep_rows=True)
    assert kept.rows == one.rows


def test_journal_keeps_offsets_not_records(write, tmp_path):
    write("base.yaml", BASE)
    plan = load_sweep(write("stream.yaml", SWEEP))
    path, series = journal_paths(tmp_path / "j.h5")
    journal = Journal(path, series, plan.sha256, plan.n_cases, resume=False)
    try:
        records = [{"case": c, "success": c != 3, "message": "" if c != 3 else "refused", "metrics": {"x": [c, "m"]},
                    "warnings": []} for c in (4, 1, 3)]
        journal.add(records)
        assert (journal.n_done, journal.n_failed) == (3, 1)
        assert [journal.done(c) for c in range(6)] == [False, True, False, True, True, False]
        back = list(journal.records())
        assert [r["case"] for r in back] == [1, 3, 4]             # case order, read from the file
        assert [r["metrics"]["x"][0] for r in back] == [1, 3, 4]
    finally:
        journal.close()
    again = Journal(path, series, plan.sha256, plan.n_cases, resume=True)
    try:
        assert (again.n_done, again.n_failed) == (3, 1)
        assert [r["case"] for r in again.records()] == [1, 3, 4]
    finally:
        again.remove()


@pytest.mark.parametrize("jobs", [1, 2])
def test_only_a_bounded_number_of_batches_is_built_ahead(write, tmp_path, monkeypatch, jobs):
    write("base.yaml", BASE)
    plan = load_sweep(write("stream.yaml", SWEEP))
    built = []
    original = sweep_run.iter_batches

    def counting(cases, workers, max_batch, min_batch=1):
        for batch in original(cases, workers, max_batch, min_batch):
            built.append(len(batch))
            yield batch

    monkeypatch.setattr(sweep_run, "iter_batches", counting)
    monkeypatch.setattr("drivenvh.sweeps.executors.IN_FLIGHT_PER_WORKER", 1)
    seen = []

    def progress(done, total, failed):
        seen.append((done, len(built)))

    run_sweep(plan, tmp_path / "b.h5", jobs=jobs, max_batch=1, progress=progress)
    assert sum(built) == 10
    # batches are built as earlier ones finish: never more than the workers' share ahead of the journal
    assert all(n_built <= done + jobs + 1 for done, n_built in seen if done)


def test_dask_sweep_finishes_when_waits_time_out(write, tmp_path):
    # a wait shorter than a case: most waits for a finished task time out, and every case still arrives
    distributed = pytest.importorskip("distributed")
    write("base.yaml", BASE)
    plan = load_sweep(write("stream.yaml", SWEEP))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        outcome = run_sweep(plan, tmp_path / "d.h5", scheduler=client, max_batch=1, worker_timeout=0.005)
    assert outcome.n_cases == 10 and outcome.n_failed == 5
    assert [c for c, _ in outcome.failures] == [5, 6, 7, 8, 9]
