"""Every bundled example (scenarios/*.yaml) and sweep (scenarios/sweeps/*.yaml) runs and plots.

Each example runs with the command it is written for, on short settings (a few with the options
that give every figure of their kind, and a threshold run of the rattle baseline), and
:func:`drivenvh.plots.plot_result_file` draws every figure its file supports (Agg backend). Every
figure is checked as it is saved: no two tick labels of an axis overlap, and no axis is labelled
in an SI unit an engineer does not read (rad/s, K, m, Pa, an unformatted ``N*m``). Every result
file also opens in xarray with named coordinates only (no ``phony_dim``).
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from drivenvh import plots
from drivenvh.io.result_file import write_result_file
from drivenvh.scenario.loader import load_source, validate_source

ROOT = Path(__file__).resolve().parents[2]
RPM = np.pi / 30.0

pytestmark = pytest.mark.skipif(importlib.util.find_spec("matplotlib") is None, reason="needs matplotlib")

# the command each example is written for (the rest: the first word of the file name)
COMMAND = {"network-branched": "modes", "network-dct": "rattle", "network-dmf-pendulum": "modes",
           "network-hybrid-p2": "tipin"}
SHORT = {"rattle": ["simulation.duration=0.1 s", "simulation.settle=0.05 s"],
         "runup": ["simulation.duration=0.3 s"], "tipin": [], "engine": [], "modes": []}
OPTIONS = {"engine": {}, "rattle": {}, "modes": {}, "tipin": {}, "runup": {}}
# a few examples run with the options that give every figure of their kind
EXAMPLE_OPTIONS = {
    "engine-i4-gasoline": {"speeds": [1000 * RPM, 3000 * RPM]},
    "rattle-dmf": {"speeds": [800 * RPM, 1000 * RPM]},
    "network-dmf-pendulum": {"speeds": [800 * RPM, 2000 * RPM], "from_body": "crank", "to_body": "input_shaft"},
    "tipin-2nd-gear": {"compare": True, "robustness": [-0.2, 0.0, 0.2], "speeds": [800 * RPM, 2000 * RPM]},
}
EXPECTED = {        # figure files of those (and of a plain run of each kind)
    "engine-i4-gasoline": {"cycle", "order-map"},
    "engine-i6": {"cycle"},
    "rattle-baseline": {"phase", "transmissibility", "campbell"},
    "rattle-dmf": {"phase-speed0", "phase-speed1", "transmissibility", "campbell"},
    "threshold-rattle-baseline": {"map"},
    "network-dmf-pendulum": {"energy", "campbell", "transmissibility"},
    "network-branched": {"energy"},
    "tipin-2nd-gear": {"response", "response-feedback", "input-spectrum", "robustness", "speed-limit"},
    "tipin-low-rpm": {"response", "input-spectrum"},
}
# the sweeps, shortened: fewer values, every parameter kept (categories all kept)
SWEEP_PARAMS = {
    "rattle-viscosity-backlash": ["transmission.pairs[0].backlash=20 um,300 um",
                                  "transmission.pairs[0].drag.viscous_coefficient=1e-4,2.5e-3"],
    "tipin-model-error": ["controller.model_error=-0.3,0,0.3"],
    "network-halfshaft": ["network.elements.halfshaft_left.stiffness=4000 N*m/rad,16000 N*m/rad"],
}
SI_LABELS = re.compile(r"\[(rad/s|K|m|Pa|rad|N\*m[^\]]*|kg\*m\^2)\]")

EXAMPLES = sorted(p.stem for p in (ROOT / "scenarios").glob("*.yaml"))
SWEEPS = sorted(p.stem for p in (ROOT / "scenarios" / "sweeps").glob("*.yaml"))


def _command(stem: str) -> str:
    return COMMAND.get(stem, stem.split("-")[0])


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Result file of every bundled example and sweep (real runners, short settings)."""
    from drivenvh.runners import RUNNERS
    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import run_sweep

    tmp = tmp_path_factory.mktemp("examples")
    out = {}
    for stem in EXAMPLES:
        command = _command(stem)
        source = load_source(ROOT / "scenarios" / f"{stem}.yaml", SHORT[command])
        spec = validate_source(source)
        options = EXAMPLE_OPTIONS.get(stem, OPTIONS[command])
        result = RUNNERS[command](spec, base_dir=source.base_dir, **options)
        assert result.success, f"{stem}: {result.message}"
        write_result_file(tmp / f"{stem}.h5", result, spec, source.base_dir, options)
        out[stem] = tmp / f"{stem}.h5"
    source = load_source(ROOT / "scenarios" / "rattle-baseline.yaml", SHORT["rattle"])
    spec = validate_source(source)
    result = RUNNERS["threshold"](spec, base_dir=source.base_dir, check=False)
    write_result_file(tmp / "threshold-rattle-baseline.h5", result, spec, source.base_dir, {"check": False})
    out["threshold-rattle-baseline"] = tmp / "threshold-rattle-baseline.h5"
    for stem in SWEEPS:
        path = ROOT / "scenarios" / "sweeps" / f"{stem}.yaml"
        command = load_sweep(path).command
        plan = load_sweep(path, sets=SHORT[command], extra_params=SWEEP_PARAMS[stem])
        run_sweep(plan, tmp / f"sweep-{stem}.h5", jobs=1)
        out[f"sweep-{stem}"] = tmp / f"sweep-{stem}.h5"
    return out


def _overlaps(boxes, along):
    """Pairs of neighbouring boxes (sorted along x or y) that overlap by more than a pixel."""
    lo, hi = ("x0", "x1") if along == "x" else ("y0", "y1")
    boxes = sorted(boxes, key=lambda b: getattr(b, lo))
    return [(a, b) for a, b in zip(boxes, boxes[1:], strict=False) if getattr(a, hi) > getattr(b, lo) + 1.0]


def _check_figure(fig, problems, drawn):
    """Tick labels apart, engineering units; record the lines and their labels per axes."""
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        for axis, along in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            if not axis.get_visible():
                continue
            lo, hi = sorted(axis.get_view_interval())
            boxes = [t.label1.get_window_extent(renderer) for t in axis.get_major_ticks()
                     if t.label1.get_visible() and t.label1.get_text() and lo <= t.get_loc() <= hi]
            if _overlaps(boxes, along):
                texts = [t.label1.get_text() for t in axis.get_major_ticks()]
                problems.append(f"{ax.get_title() or fig.texts}: {along} tick labels overlap: {texts}")
            label = axis.get_label().get_text()
            if SI_LABELS.search(label):
                problems.append(f"{ax.get_title()}: axis label in SI: {label!r}")
        drawn.append((ax.get_title(), [line.get_label() for line in ax.get_lines()
                                       if not line.get_label().startswith("_")]))


@pytest.fixture
def checked(monkeypatch):
    """plt.close runs the figure checks first (each figure is closed right after it is saved)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    problems: list[str] = []
    drawn: list[tuple[str, list[str]]] = []
    close = plt.close

    def checking_close(fig=None):
        if fig is not None and hasattr(fig, "axes"):
            _check_figure(fig, problems, drawn)
        close(fig)

    monkeypatch.setattr(plt, "close", checking_close)
    return problems, drawn


KEYS = [*EXAMPLES, "threshold-rattle-baseline", *(f"sweep-{s}" for s in SWEEPS)]


@pytest.mark.parametrize("key", KEYS)
def test_every_bundled_example_and_sweep_plots(results, checked, tmp_path, key):
    problems, drawn = checked
    written = plots.plot_result_file(results[key], tmp_path, "png")
    assert written, key
    if key in EXPECTED:
        assert {p.name for p in written} == {f"{key}-{figure}.png" for figure in EXPECTED[key]}
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 2_000, path.name
    assert len(drawn) >= len(written)
    assert not problems, "\n".join(problems)


def test_a_categorical_sweep_draws_a_line_per_category(results, checked, tmp_path):
    _, drawn = checked
    plots.plot_result_file(results["sweep-tipin-model-error"], tmp_path, "png")
    categories = {"precomp", "twostep", "ramp"}        # controller.shaper of the sweep file
    assert drawn and all(categories <= set(labels) for _, labels in drawn), drawn


@pytest.mark.parametrize("key", KEYS)
def test_every_result_file_opens_in_xarray_with_named_coordinates(results, key):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    with xr.open_datatree(results[key], engine="h5netcdf", phony_dims="sort") as tree:
        dims = {d for node in tree.subtree for d in node.dataset.dims}
    assert dims and not [d for d in dims if d.startswith("phony_dim")], sorted(dims)


def test_plot_and_summary_commands_read_a_sweep_file(results, tmp_path):
    from typer.testing import CliRunner

    from drivenvh import cli

    runner = CliRunner()
    path = str(results["sweep-tipin-model-error"])
    plotted = runner.invoke(cli.app, ["plot", path, "-o", str(tmp_path)])
    assert plotted.exit_code == 0, plotted.output
    assert (tmp_path / "sweep-tipin-model-error-residual-ratio.png").exists()
    summary = runner.invoke(cli.app, ["summary", path], env={"COLUMNS": "80"})
    assert summary.exit_code == 0 and "precomp" in summary.stdout, summary.output


def test_run_up_order_and_bin_axes_have_coordinates(results):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    key = next(k for k in KEYS if "runup" in k)
    with xr.open_datatree(results[key], engine="h5netcdf") as tree:
        order_map = tree["runup/order_map"].dataset
        assert order_map["amplitude"].dims == ("speed", "order")
        for pair in tree["runup/bins"].children.values():
            peak = pair.dataset["peak_force"]
            assert peak.dims == ("speed",)
            edges = tree["runup/bins"].dataset["speed_edges"].values
            assert (peak["speed"].values > edges[:-1]).all() and (peak["speed"].values < edges[1:]).all()
