"""A pressure trace that is wrong gives one line naming the trace's line (or the scenario's line of
``engine.pressure.file``), exit 2, and nothing written: from ``validate``, from a run, from a sweep."""

import numpy as np
import pytest
from conftest import ROOT
from typer.testing import CliRunner

import drivenvh.cli as cli

runner = CliRunner()
ANGLES = np.arange(-360.0, 360.0, 2.0)            # open trace, 360 rows; data row k is on line k + 2
PRESSURE = 1.0 + 40.0 * np.exp(-((ANGLES - 10.0) / 25.0) ** 2)
FILE_LINE = 21                                    # line of `file:` in the bundled diesel scenario


def rows(angles=ANGLES, pressure=PRESSURE):
    return [f"{a:g},{p:g}" for a, p in zip(angles, pressure, strict=True)]


def damaged(kind):
    """(CSV text, expected message after 'error: ') of one kind of damage."""
    body = rows()
    if kind == "non_monotone":
        body[100], body[101] = body[101], body[100]        # data rows 100/101 -> lines 102/103
        return body, f"data/t.csv:103: column 1: crank angle {ANGLES[100]:g} deg is not greater than " \
                     f"{ANGLES[101]:g} deg of line 102 (angles must be strictly increasing)"
    if kind == "column_count":
        body[50] += ",2.5"
        return body, "data/t.csv:52: 3 columns, expected 2 like the first data row (line 2)"
    if kind == "nan":
        body[7] = f"{ANGLES[7]:g},nan"
        return body, "data/t.csv:9: column 2: 'nan' is not a finite number"
    if kind == "huge":
        body[9] = f"{ANGLES[9]:g},1e300"
        return body, "data/t.csv:11: column 2: pressure 1e+300 bar is above 10000 bar: not a cylinder pressure in bar"
    if kind == "few_rows":
        return body[:3], f"t.yaml:{FILE_LINE}: engine.pressure.file: data/t.csv: need at least 4 data rows over one " \
                         "cycle, got 3"
    if kind == "cylinder_columns":                      # 3 pressure columns for a 4-cylinder engine
        return [r + "," + r.split(",")[1] * 1 + "," + r.split(",")[1] for r in body], \
            f"t.yaml:{FILE_LINE}: engine.pressure.file: data/t.csv: 3 pressure columns, expected 1 (all cylinders) " \
            "or 4 (one per cylinder)"
    raise AssertionError(kind)


KINDS = ["non_monotone", "column_count", "nan", "huge", "few_rows", "cylinder_columns"]


@pytest.fixture
def study(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    text = (ROOT / "scenarios" / "engine-i4-diesel.yaml").read_text()
    assert text.splitlines()[FILE_LINE - 1].strip() == "file: data/diesel-i4-trace.csv"
    (tmp_path / "t.yaml").write_text(text.replace("data/diesel-i4-trace.csv", "data/t.csv"))
    return tmp_path


def one_line(*args):
    res = runner.invoke(cli.app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stderr.strip().splitlines()


@pytest.mark.parametrize("kind", KINDS)
def test_bad_trace_is_one_line_from_validate_and_run(study, kind):
    body, message = damaged(kind)
    (study / "data" / "t.csv").write_text("crank_angle_deg,pressure_bar\n" + "\n".join(body) + "\n")
    assert one_line("validate", "t.yaml") == (2, [f"error: {message}"])
    assert one_line("engine", "t.yaml", "-o", "e.h5") == (2, [f"error: {message}"])
    assert not (study / "e.h5").exists()


def test_trace_problem_found_by_a_sweep_before_any_case_runs(study):
    body, message = damaged("nan")
    (study / "data" / "t.csv").write_text("deg,bar\n" + "\n".join(body) + "\n")
    (study / "s.yaml").write_text("schema_version: 1\ncommand: engine\nbase: t.yaml\nparameters:\n"
                                  "  engine.bore: [80 mm, 90 mm]\n")
    assert one_line("sweep", "s.yaml", "-j", "1", "-o", "s.h5") == (2, [f"error: {message}"])
    assert not (study / "s.h5").exists()


def test_missing_trace_names_the_scenario_line(study):
    code, out = one_line("engine", "t.yaml", "-o", "e.h5")
    assert code == 2 and out == [f"error: t.yaml:{FILE_LINE}: engine.pressure.file: data/t.csv: cannot read pressure "
                                 "trace: file not found"]
