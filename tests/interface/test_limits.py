"""Memory limits: a run whose series would not fit is refused up front with the estimate."""

import pytest
from conftest import ROOT
from typer.testing import CliRunner

import drivenvh.cli as cli
from drivenvh.errors import ScenarioError
from drivenvh.runners.limits import MEMORY_ENV, parse_size

runner = CliRunner()
RATTLE = ROOT / "scenarios" / "rattle-baseline.yaml"


@pytest.fixture(autouse=True)
def _no_limit(monkeypatch, tmp_path):
    monkeypatch.delenv(MEMORY_ENV, raising=False)
    monkeypatch.chdir(tmp_path)


def lines(*args):
    res = runner.invoke(cli.app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stderr.strip().splitlines()


@pytest.mark.parametrize(("text", "size"), [("8GB", 8 * 10**9), ("512MiB", 512 * 2**20), ("2e9", 2 * 10**9),
                                            ("1.5 kB", 1500), ("100", 100)])
def test_sizes(text, size):
    assert parse_size(text) == size


def test_bad_size_is_one_line():
    with pytest.raises(ScenarioError, match=r"^--max-memory lots: expected a size such as 8GB, 512MiB or 2e9 "
                                            r"\(bytes\)$"):
        parse_size("lots")
    assert lines("--max-memory", "0GB", "validate", RATTLE) == (2, ["error: --max-memory 0GB: must be greater than 0"])


def test_rattle_series_beyond_the_limit_is_refused_before_running(tmp_path):
    # 1 s recorded at 1 ns: 1e9 + 1 samples of 2 * (5 + 3) + 3 + 1 = 20 signals, 3 copies of 8 B
    code, out = lines("--max-memory", "1GB", "rattle", RATTLE, "-o", "r.h5", "--set", "simulation.output_step=1 ns")
    assert code == 2 and len(out) == 1
    assert out[0] == ("error: rattle: needs about 480 GB of memory (1 speed(s) x 1e+09 samples x 20 signals x 8 B "
                      "x 3), more than the limit of 1 GB (--max-memory); increase simulation.output_step or shorten "
                      "simulation.duration, or raise the limit with --max-memory SIZE")
    assert not (tmp_path / "r.h5").exists()


def test_engine_rpm_count_counts(tmp_path):
    # 720 deg at 0.5 deg: 1441 crank angles, 4 cylinders + 8 signals
    code, out = lines("--max-memory", "10MB", "engine", RATTLE, "-o", "e.h5", "--rpm", "800:6000:100")
    assert code == 2 and out[0].startswith("error: engine: needs about 41.5 MB of memory (100 speed(s) x 1.44e+03 "
                                           "crank angles x 12 signals x 8 B x 3)")


def test_sweep_case_count_against_the_limit(write):
    write("base.yaml", "schema_version: 1\nname: b\nsimulation: {crank_resolution: 3 deg}\n")
    sweep = write("s.yaml", "schema_version: 1\ncommand: engine\nbase: base.yaml\nparameters:\n"
                            "  engine.bore: {linspace: [80 mm, 90 mm, 1000]}\n")
    code, out = lines("--max-memory", "1MB", "sweep", sweep, "-j", "1", "-o", "s.h5")
    # 1000 x 4400 B = 4.4 MB, plus one engine case: 721 angles (720 deg at 3 deg, +1) x 12 x 8 B x 3 = 69.4 kB
    assert code == 2 and out[0] == ("error: sweep s: needs about 4.47 MB of memory (1000 cases x 4400 B in the parent "
                                    "+ 1 worker(s) x 69.4 kB), more than the limit of 1 MB (--max-memory); split the "
                                    "sweep into several files, or raise the limit with --max-memory SIZE")
