"""``summary``, ``plot`` and ``rerun`` on edited or foreign result files: one line, exit 2."""

import h5py
import pytest
from conftest import ROOT
from typer.testing import CliRunner

import drivenvh.cli as cli

runner = CliRunner()


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("r")
    path = folder / "good.h5"
    res = runner.invoke(cli.app, ["engine", str(ROOT / "scenarios" / "engine-i4-gasoline.yaml"), "-q", "-o", str(path),
                                  "--rpm", "2000", "--set", "simulation.crank_resolution=3 deg"])
    assert res.exit_code == 0, res.output
    return path


def edited(result, tmp_path, **attrs):
    path = tmp_path / "edited.h5"
    path.write_bytes(result.read_bytes())
    with h5py.File(path, "a") as handle:
        for key, value in attrs.items():
            group, _, name = key.rpartition("__")
            (handle[group] if group else handle).attrs[name] = value
    return path


def lines(*args):
    res = runner.invoke(cli.app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stderr.strip().splitlines()


def test_foreign_files(tmp_path):
    text = tmp_path / "t.h5"
    text.write_text("hello")
    plain = tmp_path / "p.h5"
    with h5py.File(plain, "w") as handle:
        handle.attrs["x"] = 1
    for command in ("summary", "plot", "rerun"):
        assert lines(command, text) == (2, [f"error: {text}: not a drivenvh result file (not HDF5)"])
        assert lines(command, plain) == (2, [f"error: {plain}: not a drivenvh result file (missing 'command')"])


@pytest.mark.parametrize(("attrs", "message"), [
    ({"runner_options": "[1, 2]"}, "attribute `runner_options`: expected a JSON object, got [1, 2]"),
    ({"runner_options": '{"bogus": 1}'}, "attribute `runner_options`: unknown option 'bogus' of `engine` "
                                         "(expected some of: speeds)"),
    ({"scenario": "!!python/object/apply:os.system ['true']"},
     ":/scenario:1: unsupported YAML tag 'tag:yaml.org,2002:python/object/apply:os.system'; scenario files are "
     "plain data"),
    ({"scenario": "- a list"}, "attribute `scenario`: expected a scenario mapping"),
])
def test_rerun_of_an_edited_file(result, tmp_path, attrs, message):
    path = edited(result, tmp_path, **attrs)
    assert lines("rerun", path, "-o", tmp_path / "again.h5") == (2, [f"error: {path}{'' if message[0] == ':' else ': '}"
                                                                     f"{message}"])
    assert not (tmp_path / "again.h5").exists()


@pytest.mark.parametrize(("attrs", "message"), [
    ({"summary__tables_json": "{not json"}, "a JSON attribute is not valid JSON (Expecting property name enclosed "
                                            "in double quotes: line 1...)"),     # clipped to 60 characters
    ({"summary__tables_json": '[{"title": 1, "columns": [], "rows": []}]'},
     "/summary tables_json: not the tables drivenvh writes"),
    ({"warnings": '"one"'}, "attribute `warnings`: expected a JSON list of strings"),
])
def test_summary_and_plot_of_an_edited_file(result, tmp_path, attrs, message):
    path = edited(result, tmp_path, **attrs)
    for command in ("summary", "plot"):
        assert lines(command, path) == (2, [f"error: {path}: {message}"])
