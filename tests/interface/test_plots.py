"""``drivenvh plot`` figures, ``drivenvh.plots`` helpers and ``make paper --quick``.

Figures are drawn (Agg backend) from small result files written by the real runners; every figure
kind of every bundled example is drawn in test_plot_examples.py.
The numeric helpers are checked against closed forms: the roll-off of a two-inertia isolator
(-40 dB/decade above resonance) and the spectrum of a one-period ramp (|sinc|).
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import typer
from numpy.testing import assert_allclose
from typer.testing import CliRunner

from drivenvh import plots
from drivenvh.io.hdf5 import read_result
from drivenvh.io.result_file import write_result_file
from drivenvh.scenario.loader import load_source, validate_source

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper"
RPM = np.pi / 30.0
MAX_FIGURE_BYTES = 150_000          # committed paper figures stay small

pytestmark = pytest.mark.skipif(importlib.util.find_spec("matplotlib") is None, reason="needs matplotlib")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Small engine and rattle result files (real runners, shortened)."""
    from drivenvh.runners.engine import run_engine
    from drivenvh.runners.rattle import run_rattle

    tmp = tmp_path_factory.mktemp("results")
    out = {}

    def run(key, runner, scenario, sets, **options):
        source = load_source(scenario, sets)
        spec = validate_source(source)
        result = runner(spec, base_dir=source.base_dir, **options)
        path = tmp / f"{key}.h5"
        write_result_file(path, result, spec, source.base_dir,
                          {k: list(map(float, v)) if isinstance(v, list) else v for k, v in options.items()})
        out[key] = path

    short = ["simulation.duration=0.12 s", "simulation.settle=0.06 s"]
    run("engine1", run_engine, PAPER / "excitation-i4.yaml", [])
    run("rattle", run_rattle, PAPER / "isolation-dual-mass.yaml", short)
    run("rattle2", run_rattle, PAPER / "rattle-r1.yaml", short, speeds=[900 * RPM, 1000 * RPM])
    return out


# every figure kind of every bundled example and sweep: tests/interface/test_plot_examples.py;
# the paper's figures (one-parameter sweeps included): test_make_paper_quick below


@pytest.mark.parametrize("fmt", ["svg", "pdf"])
def test_vector_formats(files, tmp_path, fmt):
    written = plots.plot_result_file(files["engine1"], tmp_path, fmt)
    assert [p.suffix for p in written] == [f".{fmt}"]
    head = written[0].read_bytes()[:400]
    assert head.startswith(b"%PDF-") if fmt == "pdf" else b"<svg" in head


def test_comparison_figures(files, tmp_path):
    """The multi-run figures of make paper: transmissibility overlay, phase portraits per run."""
    a, ma = read_result(files["rattle"])
    b, mb = read_result(files["rattle2"])
    written = plots.plot_transmissibility([("dual mass", a), ("dual mass again", a)], tmp_path, firing_hz=33.3,
                                          bands=[(300.0, 1000.0), None])
    written += plots.plot_phase_comparison([("dmf", a, ma), ("r1", b, mb)], tmp_path)
    assert [p.name for p in written] == ["transmissibility.png", "rattle-phase-comparison.png"]


def test_bad_format_and_missing_data(files, tmp_path):
    with pytest.raises(plots.PlotDataError, match="--format must be one of png, svg, pdf"):
        plots.plot_result_file(files["engine1"], tmp_path, "gif")
    result, meta = read_result(files["engine1"])
    with pytest.raises(plots.PlotDataError, match="several speeds"):
        plots.plot_engine_order_map(result, meta, tmp_path)
    with pytest.raises(plots.PlotDataError, match="dataset /engine/transmissibility/frequency missing"):
        plots.plot_transmissibility([("engine", result)], tmp_path)


def test_without_matplotlib_says_how_to_install(monkeypatch, files, tmp_path):
    monkeypatch.setitem(sys.modules, "matplotlib", None)        # import matplotlib -> ImportError
    with pytest.raises(plots.PlotDependencyError, match=re.escape("pip install 'drivenvh[plot]'")):
        plots.plot_result_file(files["engine1"], tmp_path)


# ------------------------------------------------------------------------------------------
# numeric helpers against closed forms
# ------------------------------------------------------------------------------------------
def test_roll_off_slope_of_two_inertia_isolator():
    # |H| = 1 / |1 - (f/fn)^2| (undamped, J2/(J1+J2) = 1): far above fn the slope is -40 dB/decade
    # minus the 20 log10(1 - (fn/f)^2) correction; over 100..1000 fn that correction is < 1e-3 dB
    from drivenvh.physics.isolation import single_mass_transmissibility

    f = np.geomspace(1.0, 1e4, 2001)
    h = single_mass_transmissibility(f, 1e6, 1.0, (2 * np.pi * 10.0) ** 2, 0.0)     # fn = 10 Hz
    assert_allclose(plots.roll_off_slope(f, np.abs(h), (1e3, 1e4)), -40.0, atol=0.01)  # correction < 1e-3 dB
    with pytest.raises(plots.PlotDataError, match="fewer than 2 grid points"):
        plots.roll_off_slope(f, np.abs(h), (2e4, 3e4))


def test_ramp_spectrum_is_a_sinc():
    # a ramp of duration T from 0 to 1: derivative 1/T on [0, T) -> |S(f)| = |sin(pi f T)/(pi f T)|
    dt, duration = 1e-4, 0.2
    t = np.arange(0.0, 2.0, dt)
    request = np.clip((t - 0.1) / duration, 0.0, 1.0)
    f, mag = plots.shaped_input_spectrum(t, request)
    sel = f < 20.0
    # rectangular-rule FFT of a sampled rectangle: error ~ (pi f dt)^2 / 6 < 1e-4 below 20 Hz
    assert_allclose(mag[sel], np.abs(np.sinc(f[sel] * duration)), atol=1e-3)
    band = (f > 2.5) & (f < 7.5)
    # the notch at 1/T, within half a bin of the zero-padded grid 1/(2^16 dt) = 0.153 Hz
    assert abs(f[band][np.argmin(mag[band])] - 1.0 / duration) <= 0.5 / (plots.SPECTRUM_PAD * dt)


def test_cell_edges_midpoints():
    assert_allclose(plots.sweep._edges(np.array([1.0, 2.0, 3.0])), [0.5, 1.5, 2.5, 3.5], rtol=1e-12)
    assert_allclose(plots.sweep._edges(np.array([20.0, 300.0])), [0.0, 160.0, 440.0], rtol=1e-12)  # not < 0
    assert_allclose(plots.sweep._edges(np.array([-1.0, 1.0])), [-2.0, 0.0, 2.0], rtol=1e-12)
    assert_allclose(plots.sweep._edges(np.array([1.0, 10.0, 100.0])), [0.1 ** 0.5, 10 ** 0.5, 1000 ** 0.5, 10 ** 2.5],
                    rtol=1e-12)


# ------------------------------------------------------------------------------------------
# CLI
# ------------------------------------------------------------------------------------------
def _app():
    from drivenvh.cli.plotting import plot

    app = typer.Typer()
    app.command()(plot)

    @app.command()
    def _other() -> None:          # a second command keeps `plot` a sub-command, as in drivenvh
        """placeholder"""

    return app


def test_cli_plot(files, tmp_path):
    runner = CliRunner()
    res = runner.invoke(_app(), ["plot", str(files["engine1"]), "-o", str(tmp_path), "--format", "png"])
    assert res.exit_code == 0, res.output
    assert res.output.strip().endswith("engine1-cycle.png") and (tmp_path / "engine1-cycle.png").exists()
    res = runner.invoke(_app(), ["plot", str(files["engine1"]), "--format", "gif"])
    assert res.exit_code == 2 and res.output.strip().splitlines() == ["error: --format: expected one of png, svg, "
                                                                      "pdf, got 'gif'"]
    res = runner.invoke(_app(), ["plot", str(tmp_path / "nope.h5")])
    assert res.exit_code == 2 and "file not found" in res.output
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    res = runner.invoke(_app(), ["plot", str(bad)])
    assert res.exit_code == 2 and "not a drivenvh result file" in res.output and len(res.output.splitlines()) == 1


# ------------------------------------------------------------------------------------------
# make paper --quick
# ------------------------------------------------------------------------------------------
def test_make_paper_quick(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("make_paper", ROOT / "paper" / "make_paper.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "make_paper", module)     # dataclasses look their module up
    spec.loader.exec_module(module)
    out = tmp_path / "paper"
    assert module.main(["--quick", "--out", str(out), "--results", str(tmp_path / "results")]) == 0
    report = (out / "REPORT.md").read_text()
    for key, _, _ in module.STUDIES:
        assert f'<a id="{key}"></a>' in report, key
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary) == sorted(key for key, _, _ in module.STUDIES)
    assert all(not entry["skipped"] for entry in summary.values()), summary
    linked = re.findall(r"\]\((figures/[^)]+\.png)\)", report)
    assert len(linked) >= 14
    for rel in linked:
        path = out / rel
        assert path.exists() and path.stat().st_size < MAX_FIGURE_BYTES, rel
    verdicts = re.findall(r"\| \*\*(agrees|partly|disagrees|not checked)\*\* \|", report)
    assert len(verdicts) >= 25


@pytest.mark.parametrize("path", sorted((PAPER / "sweeps").glob("*.yaml")), ids=lambda p: p.name)
def test_paper_sweeps_validate(path):
    """The sweep files of scenarios/paper/sweeps/ (test_scenarios.py validates the scenarios)."""
    from drivenvh.sweeps.cases import validate_cases
    from drivenvh.sweeps.plan import load_sweep

    plan = load_sweep(path)
    validate_cases(plan)                  # every case, as `drivenvh sweep` does before running
    assert plan.n_cases >= 25
