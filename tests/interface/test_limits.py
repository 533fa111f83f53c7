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


TIPIN = ROOT / "scenarios" / "tipin-2nd-gear.yaml"     # 2.1 s at a 0.1 ms step, output every 1 ms


def test_robustness_points_count(tmp_path):
    # 21001 steps (6 full-rate arrays), 7 compared runs of 2101 samples x 16 signals x 3 copies, and per model
    # error a table row of 1 + 2 x 7 + 5 values: 50000 x 20 = 1e6 values of 100 B
    steps, stored = 21001, 2101
    needed = 8.0 * (6 * steps + 7 * stored * 16 * 3) + 50000 * 20 * 100
    code, out = lines("--max-memory", "100MB", "tipin", TIPIN, "-o", "t.h5", "--compare",
                      "--robustness", "-0.3:0.3:50000")
    assert code == 2 and len(out) == 1
    assert out[0] == (f"error: tipin: needs about {needed / 1e6:.3g} MB of memory (6 x 2.1e+04 steps + 7 run(s) x "
                      "2.1e+03 samples x 16 signals x 3, 8 B each + 1e+06 table values (50000 --robustness model "
                      "error(s), 0 --rpm speed(s)) x 100 B), more than the limit of 100 MB (--max-memory); increase "
                      "simulation.step or simulation.output_step, shorten simulation.duration, or give fewer "
                      "--robustness/--rpm points, or raise the limit with --max-memory SIZE")
    assert not (tmp_path / "t.h5").exists()


def test_design_band_and_modes_speeds_count(tmp_path):
    # design: 3 kinds x (1 + 11 x 11 + 60) evaluations, each keeping its residual per model error
    code, out = lines("--max-memory", "1GB", "design", TIPIN, "-o", "d.h5", "--error", "-0.3:0.3:90000")
    assert code == 2 and out[0].startswith(f"error: design: needs about {3 * 182 * 90000 * 8 * 3 / 1e9:.3g} GB of "
                                           "memory (3 shaper kind(s) x 182 evaluations x 90000 model errors x 8 B x 3)")
    # modes of the branched network (8 bodies + 8 elements counted): Campbell table and order lines per speed
    network = ROOT / "scenarios" / "network-branched.yaml"
    code, out = lines("--max-memory", "100MB", "modes", network, "-o", "m.h5", "--rpm", "800:6000:90000")
    values = 90000 * 16 * 2 + 16 * 16 + 602
    assert code == 2 and out[0].startswith(f"error: modes: needs about {values * 100 / 1e6:.3g} MB of memory "
                                           "(90000 --rpm speed(s) x 16 modes x 2")
    assert not list(tmp_path.glob("*.h5"))


def test_runup_output_step_counts(tmp_path):
    # 5.3 s recorded every 1 us: 5.3e6 + 1 samples; 3 gear pairs: 2 x (5 + 3) + 3 + 4 = 23 signals
    code, out = lines("--max-memory", "1GB", "runup", ROOT / "scenarios" / "runup-baseline.yaml", "-o", "u.h5",
                      "--set", "simulation.output_step=1 us")
    assert code == 2 and out[0].startswith(f"error: runup: needs about {(5_300_001 * 23 * 8 * 3) / 1e9:.3g} GB of "
                                           "memory (5.3e+06 samples x 23 signals x 8 B x 3)")


def test_list_options_are_capped_before_they_are_built():
    # 10^9 values would take minutes and gigabytes to build: refused from the count alone
    for option, command, path in (("--robustness", "tipin", TIPIN), ("--rpm", "engine", RATTLE)):
        code, out = lines(command, path, "-o", "x.h5", option, "-0.3:0.3:1000000000")
        assert (code, out) == (2, [f"error: {option} -0.3:0.3:1000000000: 1000000000 values, more than the 100000 a "
                                   "list option may have"])
    code, out = lines("tipin", TIPIN, "-o", "x.h5", "--robustness", "0:nan:3")
    assert (code, out) == (2, ["error: --robustness 0:nan:3: expected a finite number, a list a,b,c or a range "
                               "START:STOP:COUNT (COUNT an integer >= 1)"])
