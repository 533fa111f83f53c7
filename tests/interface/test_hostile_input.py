"""Hostile input: every class refused with one exact line and exit 2 (or a clean exit 1), no
traceback, no file written. Expected messages are written out here, not taken from the program."""

import hashlib
import os
import shutil

import h5py
import pytest
from conftest import ROOT
from typer.testing import CliRunner

import drivenvh.cli as cli
from drivenvh.scenario.safety import ALLOW_ENV, MAX_ECHO_CHARS, ROOT_MARKER

runner = CliRunner()
HEAD = "schema_version: 1\nname: t\n"


@pytest.fixture(autouse=True)
def _no_inherited_allow(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)                  # messages name files relative to the working directory
    monkeypatch.delenv(ALLOW_ENV, raising=False)
    monkeypatch.delenv("DRIVENVH_PROJECT_ROOT", raising=False)


def validate(path, *extra):
    result = runner.invoke(cli.app, [*extra, "validate", str(path)])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output
    return result.exit_code, result.stderr.strip().splitlines()


def one_error(path, *extra):
    code, lines = validate(path, *extra)
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("error: ")
    return lines[0][len("error: "):]


def raw(tmp_path, name, data):
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


# ---------------------------------------------------------------- YAML structure
@pytest.mark.parametrize(("text", "message"), [
    (HEAD + "description: a\x00b\n", "t.yaml:3: not valid YAML: control character #x0000 (only printable text, "
                                     "tabs and newlines are allowed)"),
    (HEAD + "description: a\x07b\n", "t.yaml:3: not valid YAML: control character #x0007 (only printable text, "
                                     "tabs and newlines are allowed)"),
    (HEAD + "description: " + "[" * 100 + "]" * 100 + "\n", "t.yaml:3: nested deeper than 64 levels"),
    (HEAD + "description: " + "{a: " * 100 + "1" + "}" * 100 + "\n", "t.yaml:3: nested deeper than 64 levels"),
    (HEAD + "description: &a [*a]\n", "t.yaml:3: recursive alias: a value contains itself"),
    (HEAD + "engine: &e {inner: *e}\n", "t.yaml:3: recursive alias: a value contains itself"),
    (HEAD + "engine: {cylinders: " + "9" * 5000 + "}\n",
     "t.yaml:3: engine.cylinders: an integer of 5000 digits is out of range"),
    (HEAD + "engine: {bore: " + "9" * 40 + "}\n", "t.yaml:3: engine.bore: an integer of 40 digits is out of range"),
    (HEAD + "engine: !!python/object/apply:os.system ['true']\n",
     "t.yaml:3: unsupported YAML tag 'tag:yaml.org,2002:python/object/apply:os.system'; scenario files are plain "
     "data"),
    (HEAD + "engine: {bore: !!float abc}\n",
     "t.yaml:3: engine.bore: cannot read 'abc' as float (could not convert string to float: 'abc')"),
])
def test_yaml_structure_is_refused_in_one_line(tmp_path, text, message):
    assert one_error(raw(tmp_path, "t.yaml", text)) == message


def test_alias_expansion_bomb_is_capped(tmp_path):
    # 10**9 values once expanded; refused after 100 000 without building them
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 10)]
    path = raw(tmp_path, "bomb.yaml", HEAD + "\n".join(lines) + "\n")
    assert one_error(path).startswith("bomb.yaml:") and one_error(path).endswith(
        ": the file expands to more than 100000 values (aliases counted at every use)")


def test_oversized_file_is_refused_before_parsing(tmp_path):
    path = raw(tmp_path, "big.yaml", HEAD + "#" + "x" * (4 * 1024 * 1024) + "\n")
    size = path.stat().st_size
    assert one_error(path) == f"big.yaml: {size} bytes, larger than the 4194304 bytes a scenario YAML file may have"


# ---------------------------------------------------------------- units and numbers
@pytest.mark.parametrize(("value", "message"), [
    ("1 (mm", "cannot convert '1 (mm' to m: unbalanced parentheses"),
    ("1 mm)(", "cannot convert '1 mm)(' to m: unbalanced or too deeply nested parentheses"),
    ("1 mm/0", "not a unit expression: cannot convert '1 mm/0' to m"),
    ("1 m^9^9^9", "cannot convert '1 m^9^9^9' to m: chained powers (a power of a power)"),
    ("1 m**(9**9**9)", "cannot convert '1 m**(9**9**9)' to m: chained powers (a power of a power)"),
    ("1 m**99999999", "cannot convert '1 m**99999999' to m: a power beyond 12"),
    ("1 mm**1e9", "cannot convert '1 mm**1e9' to m: a power beyond 12"),
    ("1 m; import os", "cannot convert '1 m; import os' to m: unexpected character in the unit"),
    ("1e400 mm", "must be a finite number, got '1e400 mm'"),
    ("86 kg", "wrong dimension: cannot convert '86 kg' to m"),
])
def test_unit_strings_pint_would_choke_on(tmp_path, value, message):
    path = raw(tmp_path, "t.yaml", HEAD + f'engine: {{bore: "{value}"}}\n')
    assert one_error(path) == f"t.yaml:3: engine.bore: {message}"


@pytest.mark.parametrize(("field", "value", "shown"), [
    ("engine: {bore: VALUE}", "1e400", "got '1e400'"),      # a YAML float that overflows to inf
    ("engine: {bore: VALUE}", ".inf", "got inf"),
    ("engine: {bore: VALUE}", "-.inf", "got -inf"),
    ("engine: {bore: VALUE}", ".nan", "got nan"),
    ("engine: {compression_ratio: VALUE}", ".nan", "got nan"),     # a plain (dimensionless) float too
    ("simulation: {duration: VALUE}", ".inf", "got inf"),
])
def test_non_finite_numbers_are_refused(tmp_path, field, value, shown):
    path = raw(tmp_path, "t.yaml", HEAD + field.replace("VALUE", value) + "\n")
    name = field.split("{")[1].split(":")[0]
    section = field.split(":")[0]
    message = one_error(path)
    assert message.startswith(f"t.yaml:3: {section}.{name}: must be a finite number")
    assert shown in message


def test_degenerate_but_finite_inertia_is_a_clean_failed_simulation(tmp_path):
    out = tmp_path / "r.h5"
    result = runner.invoke(cli.app, [
        "rattle", str(ROOT / "scenarios" / "rattle-baseline.yaml"), "-q", "-o", str(out),
        "--set", "transmission.pairs[0].wheel_inertia=5e-324 kg*m^2",
        "--set", "simulation.duration=0.05 s", "--set", "simulation.settle=0.01 s"])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("error: rattle failed: simulation failed: LinAlgError: ")
    with h5py.File(out) as handle:         # the failed run is recorded, as for any solver failure
        assert not handle.attrs["success"]


# ---------------------------------------------------------------- files
def test_extends_outside_the_scenario_folder_is_refused_unless_allowed(tmp_path):
    (tmp_path / "common").mkdir()
    (tmp_path / "common" / "base.yaml").write_text(HEAD)
    (tmp_path / "study").mkdir()
    child = raw(tmp_path, "study/child.yaml", "extends: ../common/base.yaml\nname: c\n")
    assert one_error(child) == (
        f"{os.path.relpath(child)}:1: extends: ../common/base.yaml: a path outside {os.path.relpath(child.parent)} "
        "is refused; allow its folder with --allow-path DIR (or $DRIVENVH_ALLOW_PATH) or mark a project root "
        f"with a {ROOT_MARKER} file")
    assert validate(child, "--allow-path", str(tmp_path / "common"))[0] == 0
    os.environ.pop(ALLOW_ENV, None)
    (tmp_path / ROOT_MARKER).write_text("")          # a project root allows its whole tree
    assert validate(child)[0] == 0


def test_absolute_extends_and_devices_are_refused(tmp_path):
    path = raw(tmp_path, "t.yaml", "extends: /etc/passwd\n")
    assert one_error(path).startswith("t.yaml:1: extends: /etc/passwd: an absolute path is refused; ")
    assert one_error("/dev/zero") == (f"{os.path.relpath('/dev/zero')}: not a regular file (a device, FIFO or "
                                      "socket), expected a scenario YAML file")
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    path = raw(tmp_path, "f.yaml", "extends: pipe.yaml\n")
    assert one_error(path) == "pipe.yaml: not a regular file (a device, FIFO or socket), expected a scenario YAML file"


def test_errors_never_echo_more_than_60_characters_of_a_file(tmp_path):
    secret = "S" * 500
    for text in (f"{secret}: 1\n", f"engine: {{bore: '{secret}'}}\n", f"name: {{{secret}: 1}}\n"):
        path = raw(tmp_path, "t.yaml", HEAD.replace("name: t\n", "") + text)
        code, lines = validate(path)
        assert code == 2
        longest_run = max((len(run) for line in lines for run in line.split() if "SSS" in run), default=0)
        assert longest_run <= MAX_ECHO_CHARS + 10, lines       # the clip plus quotes and punctuation


def _diesel_copy(tmp_path):
    folder = tmp_path / "study"
    shutil.copytree(ROOT / "scenarios" / "data", folder / "data")
    shutil.copy(ROOT / "scenarios" / "engine-i4-diesel.yaml", folder)
    return folder / "engine-i4-diesel.yaml"


def test_pressure_trace_outside_or_a_device_is_refused(tmp_path):
    scenario = _diesel_copy(tmp_path)
    out = tmp_path / "r.h5"
    for ref, message in (("/dev/zero", "engine.pressure.file: /dev/zero: an absolute path is refused; "),
                         ("../../x.csv", f"engine.pressure.file: ../../x.csv: a path outside "
                                         f"{os.path.relpath(scenario.parent)} is refused; ")):
        result = runner.invoke(cli.app, ["engine", str(scenario), "-q", "-o", str(out),
                                         "--set", f"engine.pressure.file={ref}"])
        assert result.exit_code == 2 and "Traceback" not in result.output
        assert result.stderr.startswith(f"error: {message}")
        assert not out.exists()
    (scenario.parent / "zero.csv").symlink_to("/dev/zero")
    result = runner.invoke(cli.app, ["--allow-path", "/dev", "engine", str(scenario), "-q", "-o", str(out),
                                     "--set", "engine.pressure.file=zero.csv"])
    assert result.exit_code == 2 and not out.exists()
    assert result.stderr.strip().endswith("zero.csv: not a regular file (a device, FIFO or socket), expected a "
                                          "pressure trace")


def test_rerun_uses_the_trace_embedded_in_the_result_file(tmp_path):
    scenario = _diesel_copy(tmp_path)
    trace = scenario.parent / "data" / "diesel-i4-trace.csv"
    content = trace.read_text()
    out, again = tmp_path / "r.h5", tmp_path / "again.h5"
    assert runner.invoke(cli.app, ["engine", str(scenario), "-q", "-o", str(out)]).exit_code == 0
    with h5py.File(out) as handle:
        stored = handle["inputs/file0"]
        assert stored.asstr()[()] == content
        assert stored.attrs["sha256"] == hashlib.sha256(content.encode()).hexdigest()
    trace.unlink()                                        # rerun no longer needs the file
    result = runner.invoke(cli.app, ["rerun", str(out), "-q", "-o", str(again), "--json"])
    assert result.exit_code == 0, result.output
    with h5py.File(out) as a, h5py.File(again) as b:
        assert a["summary"].attrs["tables_json"] == b["summary"].attrs["tables_json"]
    with h5py.File(out, "a") as handle:                 # an edited embedded copy is noticed
        handle["inputs/file0"].attrs["sha256"] = "0" * 64
    result = runner.invoke(cli.app, ["rerun", str(out), "-q", "-o", str(again)])
    assert result.exit_code == 2
    assert result.stderr.strip() == (f"error: {out}: /inputs/file0: embedded copy of data/diesel-i4-trace.csv does "
                                     "not match its sha256 (the result file was edited)")
