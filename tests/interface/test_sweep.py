"""``drivenvh sweep``: expansion, units, up-front validation, failures, resume, executors, files.

The cases run the real ``engine`` runner on a coarse crank grid (about 0.1 s a case). Expected
values come from outside the program: unit conversions by definition (1 rpm = 2 pi/60 rad/s,
T[K] = T[degC] + 273.15), the swept volume V_d = z pi/4 B^2 S of the engine geometry, and the
identity of tables computed along different execution paths.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
import typer
from numpy.testing import assert_allclose
from typer.testing import CliRunner

from drivenvh.cli.sweeps import sweep
from drivenvh.errors import ScenarioError, SolverError
from drivenvh.sweeps.cases import validate_cases
from drivenvh.sweeps.executors import plan_batches
from drivenvh.sweeps.journal import journal_paths
from drivenvh.sweeps.plan import load_sweep, parse_param_option, sweep_from_scenario
from drivenvh.sweeps.run import check_runner, run_sweep

RPM = 2 * math.pi / 60          # rad/s per rpm, by definition
STROKE = 0.086                  # m, the base engine's stroke
CYLINDERS = 4

BASE = """\
schema_version: 1
name: sweep-test-engine
engine: {cylinders: 4, bore: "86 mm", stroke: "86 mm", conrod: "143 mm"}
operating_point: {speed: "2000 rpm", imep: "8 bar"}
simulation: {crank_resolution: "3 deg"}
"""

GRID = """\
schema_version: 1
name: grid
command: engine
base: base.yaml
parameters:
  engine.bore: ["80 mm", "86 mm", 0.09]
  operating_point.speed: {linspace: ["1000 rpm", "3000 rpm", 3]}
"""

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command()(sweep)
cli = CliRunner()


@pytest.fixture
def base(write):
    return write("base.yaml", BASE)


def swept_volume(bore):
    """V_d = z * pi/4 * B^2 * S [m^3]."""
    return CYLINDERS * math.pi / 4 * np.asarray(bore) ** 2 * STROKE


def rows_of(path):
    with h5py.File(path, "r") as handle:
        return handle["sweep/parameters"][()], handle["sweep/metrics"][()]


# --------------------------------------------------------------------------------------------
# definitions and expansion
# --------------------------------------------------------------------------------------------
def test_grid_expansion_order_and_units(base, write):
    plan = load_sweep(write("grid.yaml", GRID))
    assert plan.n_cases == 9
    assert [p.unit for p in plan.parameters] == ["m", "rad/s"]
    bores = [0.080, 0.086, 0.090]
    speeds = [1000 * RPM, 2000 * RPM, 3000 * RPM]
    for k in range(9):
        # grid: first parameter slowest (itertools.product order)
        assert_allclose(plan.case_values(k), (bores[k // 3], speeds[k % 3]), rtol=1e-14, atol=0,
                        err_msg="mm and rpm convert exactly up to float rounding")


def test_zip_expansion_and_length_mismatch(base, write):
    text = GRID.replace("name: grid", "name: zip\ncombine: zip")
    plan = load_sweep(write("zip.yaml", text))
    assert plan.n_cases == 3
    assert_allclose([plan.case_values(k) for k in range(3)],
                    [(0.080, 1000 * RPM), (0.086, 2000 * RPM), (0.090, 3000 * RPM)], rtol=1e-14, atol=0,
                    err_msg="zip pairs the k-th values")
    bad = write("zip-bad.yaml", text.replace('"3000 rpm", 3', '"3000 rpm", 4'))
    with pytest.raises(ScenarioError, match=r"zip-bad\.yaml:3: combine: zip needs the same number of values.*"
                                            r"engine\.bore has 3, operating_point\.speed has 4"):
        load_sweep(bad)


def test_generators_with_units(base):
    path, definition = parse_param_option("transmission.oil.temperature=-20 degC:80 degC:11")
    assert definition == {"linspace": ["-20 degC", "80 degC", 11]}
    plan = sweep_from_scenario(base, ["transmission.oil.temperature=-20 degC:80 degC:11",
                                      "engine.cylinders=2,4"], command="engine")
    temps = plan.parameters[0].values
    assert plan.parameters[0].unit == "K"
    # T[K] = T[degC] + 273.15, evenly spaced by 10 K
    assert_allclose(temps, 253.15 + 10.0 * np.arange(11), rtol=0, atol=1e-9, err_msg="degC -> K offset")
    assert plan.n_cases == 22

    plan = sweep_from_scenario(base, ["operating_point.speed=800 rpm:6400 rpm:4:log"], command="engine")
    speeds = np.array(plan.parameters[0].values)
    # geometric: constant ratio (6400/800)^(1/3) = 2, end points exact
    assert_allclose(speeds[1:] / speeds[:-1], 2.0, rtol=1e-12, err_msg="logspace is geometric")
    assert_allclose(speeds[[0, -1]], [800 * RPM, 6400 * RPM], rtol=1e-15, atol=0, err_msg="end points")


def test_range_is_inclusive_and_keeps_integers(base, write):
    text = GRID.replace('engine.bore: ["80 mm", "86 mm", 0.09]', "engine.cylinders: {range: [2, 6, 2]}")
    text = text.replace('{linspace: ["1000 rpm", "3000 rpm", 3]}', '{range: ["1000 rpm", "2000 rpm", "250 rpm"]}')
    plan = load_sweep(write("range.yaml", text))
    assert plan.parameters[0].values == (2, 4, 6)
    assert_allclose(plan.parameters[1].values, RPM * np.array([1000, 1250, 1500, 1750, 2000]), rtol=1e-14,
                    err_msg="stop included when on the grid")


def test_batches_cover_every_case_once_and_shrink():
    cases = list(range(1000))
    batches = plan_batches(cases, workers=2)
    assert [c for b in batches for c in b] == cases
    sizes = [len(b) for b in batches]
    assert max(sizes) <= 16 and sizes[-1] == 1 and sizes == sorted(sizes, reverse=True)


# --------------------------------------------------------------------------------------------
# bad sweep files: one line per error, file:line, nothing run
# --------------------------------------------------------------------------------------------
BAD = [
    ("paramters:", GRID.replace("parameters:", "paramters:"), r"bad\.yaml:5: unknown key 'paramters'; did you "
                                                               r"mean 'parameters'\?"),
    ("no command", GRID.replace("command: engine\n", ""), r"bad\.yaml:1: command: required field is missing"),
    ("command", GRID.replace("command: engine", "command: rattel"), r"bad\.yaml:3: command: must be one of"),
    ("field", GRID.replace("engine.bore:", "engine.bor:"), r"bad\.yaml:6: engine\.bor: unknown field 'bor' in "
                                                           r"engine; did you mean 'bore'\?"),
    ("index", GRID.replace("engine.bore:", "transmission.pairs[3].backlash:"),
     r"bad\.yaml:6: parameters: transmission\.pairs\[3\]\.backlash: .*does not exist"),
    ("dimension", GRID.replace('"80 mm"', '"80 rpm"'), r"bad\.yaml:6: engine\.bore\[0\]: wrong dimension"),
    ("generator", GRID.replace("linspace", "linspce"), r"bad\.yaml:7: operating_point\.speed: expected exactly "
                                                       r"one of linspace, logspace, range.*did you mean 'linspace'"),
    ("count", GRID.replace('"3000 rpm", 3', '"3000 rpm", 2.5'), r"bad\.yaml:7: .*count must be an integer"),
    ("case value", GRID.replace('0.09]', '"-1 mm"]'),
     r"bad\.yaml:6: engine\.bore: must be greater than 0 \(got -0\.001\) \[case 6 and 2 more cases; "),
    ("base", GRID.replace("base.yaml", "nothere.yaml"), r"bad\.yaml:4: base: nothere\.yaml: file not found"),
]


@pytest.mark.parametrize(("what", "text", "pattern"), BAD, ids=[b[0] for b in BAD])
def test_bad_sweep_files_give_one_line_errors(base, write, tmp_path, what, text, pattern):
    path = write("bad.yaml", text)
    with pytest.raises(ScenarioError) as info:
        plan = load_sweep(path)
        run_sweep(plan, tmp_path / "out.h5", jobs=1)
    assert all("\n" not in line for line in info.value.lines)
    assert any(re.search(pattern, line) for line in info.value.lines), info.value.lines
    assert not (tmp_path / "out.h5").exists() and not journal_paths(tmp_path / "out.h5")[0].exists()

    result = cli.invoke(app, [str(path), "-o", str(tmp_path / "cli.h5"), "-j", "1"])
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert errors and any(re.search(pattern, line) for line in errors), result.stderr
    assert not (tmp_path / "cli.h5").exists()


def test_every_case_is_validated_before_any_runs(base, write, tmp_path):
    # only the last of 9 cases is invalid: nothing may run, no journal, no output
    text = GRID.replace('{linspace: ["1000 rpm", "3000 rpm", 3]}', '["1000 rpm", "2000 rpm", "-5 rpm"]')
    text = text.replace('["80 mm", "86 mm", 0.09]', '["80 mm"]')
    plan = load_sweep(write("late.yaml", text))
    with pytest.raises(ScenarioError, match=r"late\.yaml:7: operating_point\.speed: must be greater than 0.*"
                                            r"\[case 2; "):
        run_sweep(plan, tmp_path / "out.h5", jobs=1)
    assert not any(tmp_path.glob("out.h5*"))


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------
def test_grid_runs_and_metrics_follow_the_parameters(base, write, tmp_path):
    plan = load_sweep(write("grid.yaml", GRID))
    outcome = run_sweep(plan, tmp_path / "out.h5", jobs=1, csv=tmp_path / "out.csv")
    assert outcome.success and outcome.n_cases == 9
    params, metrics = rows_of(tmp_path / "out.h5")
    assert list(params["case"]) == list(range(9)) and list(metrics["case"]) == list(range(9))
    assert metrics["success"].all()
    # the swept bore reached the engine model: V_d = z pi/4 B^2 S
    assert_allclose(metrics["displacement"], swept_volume(params["engine.bore"]), rtol=1e-12,
                    err_msg="swept volume of each case")
    with h5py.File(tmp_path / "out.h5", "r") as handle:
        units = dict(zip(handle["sweep/parameters"].attrs["columns"], handle["sweep/parameters"].attrs["units"],
                         strict=True))
        assert units["engine.bore"] == "m" and units["operating_point.speed"] == "rad/s"
        munits = dict(zip(handle["sweep/metrics"].attrs["columns"], handle["sweep/metrics"].attrs["units"],
                          strict=True))
        assert munits["displacement"] == "m^3"
        assert handle.attrs["command"] == "sweep" and handle.attrs["sweep_sha256"] == plan.sha256
    header = (tmp_path / "out.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["case", "engine.bore [mm]", "operating_point.speed [rpm]", "success"]   # display units
    assert not journal_paths(tmp_path / "out.h5")[0].exists()


def test_failing_case_is_recorded_and_the_others_run(write, tmp_path):
    # load_fraction needs engine.full_load_imep: valid schema, but the runner refuses that case
    write("base.yaml", BASE)
    text = GRID.replace("  engine.bore: [\"80 mm\", \"86 mm\", 0.09]\n  operating_point.speed: "
                        "{linspace: [\"1000 rpm\", \"3000 rpm\", 3]}\n",
                        "  operating_point.load_fraction: [null, 0.5, null]\n")
    path = write("fail.yaml", text)
    outcome = run_sweep(load_sweep(path), tmp_path / "out.h5", jobs=1, csv=tmp_path / "out.csv")
    assert outcome.n_failed == 1 and [c for c, _ in outcome.failures] == [1]
    assert "full_load_imep" in outcome.failures[0][1]
    _, metrics = rows_of(tmp_path / "out.h5")
    assert list(metrics["success"]) == [True, False, True]
    assert np.isnan(metrics["displacement"][1]) and np.isfinite(metrics["displacement"][[0, 2]]).all()
    assert "full_load_imep" in metrics["message"][1].decode()

    result = cli.invoke(app, [str(path), "-o", str(tmp_path / "cli.h5"), "-j", "1", "-q"])
    assert result.exit_code == 1
    assert "error: 1 of 3 cases failed" in result.stderr and "case 1 (" in result.stderr
    assert (tmp_path / "cli.h5").exists() and (tmp_path / "cli.csv").exists()


class Crash(RuntimeError):
    pass


def test_resume_after_crash_gives_the_same_table(base, write, tmp_path):
    plan = load_sweep(write("grid.yaml", GRID))
    reference = run_sweep(plan, tmp_path / "ref" / "out.h5", jobs=1, csv=tmp_path / "ref" / "out.csv")

    def crash_after_four(done, total, failed):
        if done >= 4:
            raise Crash("simulated crash")

    out = tmp_path / "run" / "out.h5"
    with pytest.raises(Crash):
        run_sweep(plan, out, jobs=1, csv=out.with_suffix(".csv"), progress=crash_after_four, max_batch=2)
    journal, _ = journal_paths(out)
    assert journal.exists() and not out.exists()
    lines = journal.read_text().splitlines()
    assert len(lines) - 1 == 4                       # header + the four finished cases
    with journal.open("a") as handle:                # a torn line, as a crash mid-write leaves it
        handle.write('{"case": 7, "succ')

    with pytest.raises(ScenarioError, match="add --resume"):
        run_sweep(plan, out, jobs=1)
    changed = load_sweep(write("grid2.yaml", GRID.replace("0.09]", "0.091]")))
    with pytest.raises(ScenarioError, match="different sweep definition"):
        run_sweep(changed, out, jobs=1, resume=True)
    assert journal.exists()

    resumed = run_sweep(plan, out, jobs=1, csv=out.with_suffix(".csv"), resume=True)
    assert resumed.n_resumed == 4 and resumed.n_run == 5
    assert out.with_suffix(".csv").read_bytes() == (tmp_path / "ref" / "out.csv").read_bytes()
    assert resumed.rows == reference.rows
    assert not journal.exists()


def test_processes_dask_and_serial_give_identical_tables(base, write, tmp_path):
    distributed = pytest.importorskip("distributed")
    text = GRID.replace('0.09]', '0.09]\n  engine.pin_offset: ["0 mm", "0.5 mm"]').replace(
        '"3000 rpm", 3', '"3000 rpm", 2')
    plan = load_sweep(write("grid.yaml", text))
    assert plan.n_cases == 12
    run_sweep(plan, tmp_path / "serial.h5", jobs=1, csv=tmp_path / "serial.csv")
    run_sweep(plan, tmp_path / "procs.h5", jobs=2, csv=tmp_path / "procs.csv", max_batch=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        run_sweep(plan, tmp_path / "dask.h5", scheduler=client, csv=tmp_path / "dask.csv", max_batch=3)
    serial = (tmp_path / "serial.csv").read_bytes()
    assert (tmp_path / "procs.csv").read_bytes() == serial
    assert (tmp_path / "dask.csv").read_bytes() == serial
    for name in ("procs", "dask"):
        params, metrics = rows_of(tmp_path / f"{name}.h5")
        ref_params, ref_metrics = rows_of(tmp_path / "serial.h5")
        assert params.tobytes() == ref_params.tobytes()
        assert_allclose(metrics["mean_torque"], ref_metrics["mean_torque"], rtol=0, atol=0,
                        err_msg="bit-identical whichever way the cases ran")


def test_store_full_keeps_per_case_series(base, write, tmp_path):
    text = GRID.replace("command: engine", "command: engine\nstore: full").replace(
        '["80 mm", "86 mm", 0.09]', '["80 mm", "86 mm"]').replace('"3000 rpm", 3', '"3000 rpm", 1')
    plan = load_sweep(write("full.yaml", text))
    run_sweep(plan, tmp_path / "out.h5", jobs=1)
    with h5py.File(tmp_path / "out.h5", "r") as handle:
        assert sorted(handle["cases"]) == ["case_000000", "case_000001"]
        case = handle["cases/case_000001"]
        assert case.attrs["engine.bore"] == pytest.approx(0.086, rel=1e-15)
        series = [name for name in case if isinstance(case[name], h5py.Dataset)]
        assert series and all("units" in case[name].attrs for name in series)
    assert not journal_paths(tmp_path / "out.h5")[1].exists()


def test_cli_param_mode_json(base, tmp_path):
    result = cli.invoke(app, [str(base), "--command", "engine", "--param", "engine.bore=80 mm,86 mm",
                              "--param", "operating_point.speed=1000 rpm:2000 rpm:2", "--metric", "displacement",
                              "-o", str(tmp_path / "p.h5"), "-j", "1", "--json"])
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["n_cases"] == 4 and data["n_failed"] == 0 and data["success"]
    assert data["parameters"] == [{"name": "engine.bore", "unit": "m"},
                                  {"name": "operating_point.speed", "unit": "rad/s"}]
    assert data["metrics"] == [{"name": "displacement", "unit": "m^3"}]
    bores = [case["parameters"]["engine.bore"] for case in data["cases"]]
    assert_allclose([case["metrics"]["displacement"] for case in data["cases"]], swept_volume(bores), rtol=1e-12,
                    err_msg="V_d of each case")
    assert (tmp_path / "p.csv").exists()

    bad = cli.invoke(app, [str(base), "--command", "engine", "--param", "engine.bore=80 rpm",
                           "-o", str(tmp_path / "q.h5")])
    assert bad.exit_code == 2
    assert bad.stderr.strip().splitlines() == ["error: --param engine.bore: engine.bore[0]: wrong dimension: "
                                               "cannot convert '80 rpm' to m"]
    assert not (tmp_path / "q.h5").exists()


# --------------------------------------------------------------------------------------------
# rattle runner and the example sweeps
# --------------------------------------------------------------------------------------------
EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "scenarios" / "sweeps").glob("*.yaml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_sweeps_validate_every_case(path):
    plan = load_sweep(path)
    assert plan.n_cases >= 10
    check_runner(plan)
    validate_cases(plan)


def test_rattle_sweep_reaches_the_drag(tmp_path):
    """Swept drag coefficient reaches the rattle model: T_drag = T0 + c * Omega0 * r_p / r_w."""
    fig7 = Path(__file__).resolve().parents[2] / "scenarios" / "sweeps" / "rattle-viscosity-backlash.yaml"
    plan = load_sweep(fig7, sets=["simulation.duration=0.25 s", "simulation.settle=0.1 s"],
                      extra_params=["transmission.pairs[0].backlash=50 um",
                                    "transmission.pairs[0].drag.viscous_coefficient=2e-4,5e-4,1e-3"])
    plan = dataclasses.replace(plan, metrics=("pairs.*.drag_torque", "pairs.*.peak_impact_force"))
    assert plan.n_cases == 3
    outcome = run_sweep(plan, tmp_path / "r.h5", jobs=1)
    assert outcome.success, outcome.failures
    _, metrics = rows_of(tmp_path / "r.h5")
    c = np.array([2e-4, 5e-4, 1e-3])                       # N*m*s/rad
    omega_wheel = 1000 * RPM * 0.030 / 0.045               # kinematic wheel speed, r_p = 30 mm, r_w = 45 mm
    assert_allclose(metrics["pairs.gear.drag_torque"], 0.020 + c * omega_wheel, rtol=1e-9,
                    err_msg="drag at the nominal wheel speed, T0 = 0.020 N*m")


def die_on_large_bore(spec, *, base_dir, speeds=None):
    """The engine runner, except that the process dies (as in a crash of compiled code) for bore > 89.5 mm."""
    from drivenvh.runners.engine import run_engine

    if spec.engine.bore > 0.0895:
        os._exit(3)
    return run_engine(spec, base_dir=base_dir, speeds=speeds)


def test_dead_worker_stops_the_sweep_and_keeps_the_journal(base, write, tmp_path):
    plan = load_sweep(write("grid.yaml", GRID))
    out = tmp_path / "out.h5"
    with pytest.raises(SolverError, match=r"worker process died .*--resume reruns the others"):
        run_sweep(plan, out, jobs=2, runner=die_on_large_bore, max_batch=1)
    journal, _ = journal_paths(out)
    assert journal.exists() and not out.exists()
    finished = [json.loads(line)["case"] for line in journal.read_text().splitlines()[1:]]
    assert set(finished) <= set(range(6))           # only cases that did not crash are recorded
    resumed = run_sweep(plan, out, jobs=1, resume=True)   # the real runner finishes the rest
    assert resumed.success and resumed.n_resumed == len(finished)


def test_sweep_file_example_in_docs_validates(tmp_path):
    """The sweep file shown in docs/sweeps.md is valid, every case included (docs cannot rot)."""
    root = Path(__file__).resolve().parents[2]
    text = (root / "docs" / "sweeps.md").read_text()
    example = re.search(r"## The sweep file\n\n```yaml\n(.*?)```", text, re.S).group(1)
    (tmp_path / "sweeps").mkdir()
    (tmp_path / "rattle-baseline.yaml").write_text((root / "scenarios" / "rattle-baseline.yaml").read_text())
    (tmp_path / "sweeps" / "example.yaml").write_text(example)
    plan = load_sweep(tmp_path / "sweeps" / "example.yaml")
    assert plan.n_cases == 18
    validate_cases(plan)
