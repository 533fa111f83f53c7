"""Named dimensions of result datasets: HDF5 dimension scales and xarray coordinates (drivenvh.io.dims)."""

import h5py
import numpy as np
import pytest

from drivenvh.io.dims import plan_dimensions
from drivenvh.io.hdf5 import read_result, write_result
from drivenvh.results import Dataset, Metric, RunResult


def shapes(**kw):
    return {k.replace("__", "/"): (v[0], v[1] if len(v) > 1 else {}) for k, v in kw.items()}


def test_coordinates_are_found_in_the_group_or_above():
    plan = plan_dimensions(shapes(speed_0__time=((100,),), speed_0__pairs__a__force=((100,),),
                                  speed_0__omega=((100, 3), {"bodies": ["crank", "shaft", "wheel"]})))
    assert plan.dims["speed_0/pairs/a/force"] == ("speed_0/time",)
    assert plan.dims["speed_0/omega"] == ("speed_0/time", "speed_0/body")
    assert plan.labels == {"speed_0/body": ["crank", "shaft", "wheel"]}


def test_a_lower_ranked_coordinate_of_the_same_length_becomes_data_along_the_first():
    # engine: rpm is the same axis as speed; tip-in: the engine_speed series runs along time
    plan = plan_dimensions(shapes(speed=((5,),), rpm=((5,),), time=((40,),), engine_speed=((40,),),
                                  torque=((5, 7),)))
    assert plan.coordinates == ["time", "speed"]
    assert plan.dims["rpm"] == ("speed",) and plan.dims["engine_speed"] == ("time",)
    assert plan.dims["torque"] == ("speed", "dim_7")


def test_a_coordinate_name_taken_above_with_another_length_is_data_below():
    # run-up: the order-tracking blocks have their own (coarse) times below the run's time
    plan = plan_dimensions(shapes(time=((600,),), speed=((600,),), frequency_map__time=((5,),),
                                  frequency_map__frequency=((101,),), frequency_map__amplitude=((5, 101),)))
    assert plan.coordinates == ["time", "frequency_map/frequency"]
    assert plan.dims["frequency_map/time"] == plan.dims["frequency_map/amplitude"][:1] == ("frequency_map/dim_5",)
    assert plan.dims["frequency_map/amplitude"][1] == "frequency_map/frequency"


def test_mode_tables_get_dof_and_element_coordinates():
    plan = plan_dimensions(shapes(modes__shapes=((3, 2), {"dofs": ["crank", "hub", "wheel"]}),
                                  modes__strain_share=((2, 2), {"elements": ["spring", "mesh"]})))
    assert plan.dims["modes/shapes"] == ("modes/dof", "modes/dim_2")
    assert plan.labels["modes/element"] == ["spring", "mesh"]


def test_unnamed_axes_share_one_dimension_per_length_and_square_arrays_get_two():
    plan = plan_dimensions(shapes(a=((4,),), g__b=((4, 4),), g__c=((4,),)))
    assert plan.dims["a"] == ("dim_4",)
    assert plan.dims["g/b"] == ("dim_4", "g/dim_4_1")
    assert plan.dims["g/c"] == ("dim_4",)


def test_explicit_dims_attribute_wins():
    plan = plan_dimensions(shapes(time=((10,),), poincare=((10, 3), {"dims": ["cycle", "state"]})))
    assert plan.dims["poincare"] == ("cycle", "state")
    assert plan.plain == {"cycle": 10, "state": 3}


def sample():
    t = np.linspace(0.0, 1.0, 50)
    return RunResult(command="rattle", datasets={
        "speed_0/time": Dataset(t, "s", "t"),
        "speed_0/pairs/3rd/force": Dataset(np.sin(t), "N", "F"),
        "speed_0/omega": Dataset(np.ones((50, 2)), "rad/s", "w", {"bodies": ["crank", "wheel"]}),
        "speed_0/poincare": Dataset(np.zeros((6, 3)), "SI", "p"),
        "transmissibility/frequency": Dataset(np.geomspace(1, 100, 9), "Hz", "f"),
        "transmissibility/magnitude": Dataset(np.ones(9), "-", "m")},
        metrics={"pairs.3rd.peak_impact_force": Metric(62.0, "N")})


def test_every_axis_of_every_dataset_has_a_dimension_scale(tmp_path):
    path = write_result(tmp_path / "r.h5", sample(), scenario_yaml="x: 1\n")
    with h5py.File(path) as f:
        force = f["rattle/speed_0/pairs/3rd/force"]
        assert force.dims[0][0].name == "/rattle/speed_0/time"
        assert f["rattle/speed_0/omega"].dims[1][0].asstr()[()].tolist() == ["crank", "wheel"]
        names = []
        f["rattle"].visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        for name in names:
            ds = f["rattle"][name]
            assert all(len(ds.dims[k]) >= 1 or h5py.h5ds.is_scale(ds.id) for k in range(ds.ndim)), name
    back, _ = read_result(path)
    assert set(back.datasets) == set(sample().datasets)       # the dimension datasets are not results
    assert "DIMENSION_LIST" not in back.datasets["speed_0/omega"].attrs


def test_xarray_opens_the_file_with_named_coordinates(tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    path = write_result(tmp_path / "r.h5", sample(), scenario_yaml="x: 1\n")
    tree = xr.open_datatree(path, engine="h5netcdf")
    force = tree["rattle/speed_0/pairs/3rd"].to_dataset(inherit=True)["force"]
    assert force.dims == ("time",)
    np.testing.assert_allclose(force["time"].values, np.linspace(0.0, 1.0, 50), rtol=0, atol=0)
    omega = tree["rattle/speed_0"]["omega"]
    assert omega.dims == ("time", "body") and list(omega["body"].values) == ["crank", "wheel"]
    assert isinstance(omega["body"].values[0], str)
    assert tree["rattle/transmissibility"]["magnitude"].dims == ("frequency",)
    assert tree["rattle/speed_0"]["omega"].attrs["units"] == "rad/s"


def test_to_datatree_matches_the_file(tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    from drivenvh.io.dims import to_datatree

    result = sample()
    tree = to_datatree(result)
    assert tree.attrs["pairs.3rd.peak_impact_force"] == 62.0 and tree.attrs["pairs.3rd.peak_impact_force.unit"] == "N"
    assert tree["speed_0"]["omega"].dims == ("time", "body")
    on_disk = xr.open_datatree(write_result(tmp_path / "r.h5", result, scenario_yaml=""), engine="h5netcdf")
    assert tree["speed_0/poincare"].dims == on_disk["rattle/speed_0/poincare"].dims


def test_group_attributes_round_trip_and_reach_xarray(tmp_path):
    from dataclasses import replace

    result = replace(sample(), group_attrs={"speed_0": {"speed": 83.78, "speed.unit": "rad/s", "rpm": 800.0}})
    path = write_result(tmp_path / "r.h5", result, scenario_yaml="")
    back, _ = read_result(path)
    assert back.group_attrs["speed_0"] == {"speed": 83.78, "speed.unit": "rad/s", "rpm": 800.0}
    with h5py.File(path) as f:
        assert f["rattle/speed_0"].attrs["rpm"] == 800.0
    pytest.importorskip("xarray")
    from drivenvh.io.dims import to_datatree

    assert to_datatree(back)["speed_0"].attrs["rpm"] == 800.0


# --------------------------------------------------------------------------------------------
# sweep result files
# --------------------------------------------------------------------------------------------
TIPIN_SWEEP = """\
schema_version: 1
name: shapers
command: tipin
base: base.yaml
parameters:
  controller.shaper: [precomp, ramp]
  controller.model_error: [-0.1, 0.1]
metrics: [p2p_acceleration, residual_ratio]
store: full
"""


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    """A 2 x 2 tip-in sweep over a text parameter (the shaper), series kept per case."""
    from pathlib import Path

    from drivenvh.sweeps.plan import load_sweep
    from drivenvh.sweeps.run import run_sweep

    folder = tmp_path_factory.mktemp("sweep")
    root = Path(__file__).resolve().parents[2]
    (folder / "base.yaml").write_text((root / "scenarios" / "tipin-2nd-gear.yaml").read_text())
    (folder / "sweep.yaml").write_text(TIPIN_SWEEP)
    run_sweep(load_sweep(folder / "sweep.yaml"), folder / "out.h5", jobs=1)
    return folder / "out.h5"


def test_sweep_table_columns_are_utf8_text_along_the_case_scale(sweep_file):
    with h5py.File(sweep_file) as f:
        table = f["sweep/table"]
        assert h5py.h5ds.is_scale(f["sweep/case"].id) and f["sweep/case"][()].tolist() == [0, 1, 2, 3]
        shaper = table["controller.shaper"]
        assert h5py.check_string_dtype(shaper.dtype).encoding == "utf-8"
        assert shaper.asstr()[()].tolist() == ["precomp", "precomp", "ramp", "ramp"]      # grid: first slowest
        assert shaper.dims[0][0].name == "/sweep/case"
        assert table["p2p_acceleration"].attrs["units"] == "m/s^2"
        assert table["p2p_acceleration"].dims[0][0].name == "/sweep/case"
        # the compound tables run along the same case dimension
        assert f["sweep/metrics"].dims[0][0].name == "/sweep/case"
        # per-case series: every axis has a dimension scale
        case = f["cases/case_000000"]
        names = [n for n in case if isinstance(case[n], h5py.Dataset)]
        assert names and all(len(case[n].dims[k]) >= 1 or h5py.h5ds.is_scale(case[n].id)
                             for n in names for k in range(case[n].ndim))
    back, _ = read_result(sweep_file)
    # the column view and the case scale are not results of their own
    assert set(back.datasets) == {"parameters", "metrics", "definition", "base_scenario"}


def test_xarray_opens_a_sweep_file_with_named_coordinates_and_str_text(sweep_file):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    tree = xr.open_datatree(sweep_file, engine="h5netcdf")
    table = tree["sweep/table"].to_dataset(inherit=True)
    assert table["case"].values.tolist() == [0, 1, 2, 3]
    assert table["controller.shaper"].dims == ("case",)
    assert all(isinstance(v, str) for v in table["controller.shaper"].values)       # not bytes
    assert list(table["controller.shaper"].values) == ["precomp", "precomp", "ramp", "ramp"]
    np.testing.assert_allclose(table["controller.model_error"].values, [-0.1, 0.1, -0.1, 0.1], rtol=0, atol=0)
    assert table["success"].values.tolist() == [True] * 4
    series = tree["cases/case_000000"].to_dataset()
    assert not [d for d in series.dims if d.startswith("phony_dim")]
