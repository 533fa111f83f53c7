"""Pressure-trace CSV reader: valid layouts load, each kind of bad file names the file and the row."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivenvh.errors import ScenarioError
from drivenvh.io.pressure_trace import read_pressure_trace, write_pressure_trace


def trace_text(angles, columns, header="crank_angle_deg,p_bar"):
    lines = [header] if header else []
    lines += [",".join([f"{a:g}"] + [f"{c[i]:g}" for c in columns]) for i, a in enumerate(angles)]
    return "\n".join(lines) + "\n"


def smooth(angles):
    return 1.0 + 30.0 * np.exp(-((np.asarray(angles) - 10.0) / 30.0) ** 2)


def test_open_trace_one_column(write):
    angles = np.arange(-360.0, 360.0, 2.0)
    path = write("p.csv", trace_text(angles, [smooth(angles)]))
    trace = read_pressure_trace(path, strokes=4, cylinders=4)
    assert trace.pressure.shape == (360, 1)
    assert_allclose(trace.angle, np.deg2rad(angles), rtol=1e-15)
    assert_allclose(trace.pressure[:, 0], smooth(angles) * 1e5, rtol=1e-5)   # bar -> Pa; %g keeps 6 digits (<= 5e-6)


def test_closed_trace_drops_duplicate_endpoint_and_per_cylinder_columns(write):
    angles = np.arange(0.0, 721.0, 1.0)
    cols = [smooth(angles - 360.0 - k) for k in range(4)]
    path = write("p.csv", "# measured 2000 rpm\n" + trace_text(angles, cols))
    trace = read_pressure_trace(path, strokes=4, cylinders=4)
    assert trace.pressure.shape == (720, 4)
    assert_allclose(np.rad2deg(trace.angle[[0, -1]]), [0.0, 719.0], rtol=1e-14)


def test_writer_roundtrip(tmp_path):
    angles = np.arange(-180.0, 180.0, 0.5)
    write_pressure_trace(tmp_path / "t.csv", angles, smooth(angles))
    trace = read_pressure_trace(tmp_path / "t.csv", strokes=2)
    assert_allclose(trace.pressure[:, 0] / 1e5, smooth(angles), atol=1e-6)   # 6 decimals written


@pytest.mark.parametrize(("mutate", "match"), [
    (lambda a, p: (a, np.where(a == 100.0, -0.5, p)), r"bad\.csv:232: column 2: negative pressure -0\.5 bar"),
    (lambda a, p: (np.where(a == 100.0, 98.0, a), p), r"bad\.csv:232: column 1: crank angle 98 deg is not "
                                                       r"greater than 98 deg of line 231"),
    (lambda a, p: (a * 0.5, p), r"bad\.csv: lines 2\.\.361: crank angle spans 359 deg .* one cycle of 720 deg"),
])
def test_bad_values_name_file_and_row(write, mutate, match):
    angles = np.arange(-360.0, 360.0, 2.0)   # row 2 is -360 deg, row 232 is 100 deg
    a, p = mutate(angles, smooth(angles))
    path = write("bad.csv", trace_text(a, [p]))
    with pytest.raises(ScenarioError, match=match):
        read_pressure_trace(path, strokes=4)


def test_closed_trace_not_periodic(write):
    angles = np.arange(-360.0, 361.0, 1.0)
    p = smooth(angles)
    p[-1] = p[0] + 0.02 * p.max()   # 2 % of the peak off: beyond the 1 % tolerance
    path = write("np.csv", trace_text(angles, [p]))
    with pytest.raises(ScenarioError, match=r"np\.csv:722: column 2: trace is not periodic"):
        read_pressure_trace(path, strokes=4)
    p[-1] = p[0] + 0.005 * p.max()  # within tolerance: accepted, endpoint dropped
    path = write("ok.csv", trace_text(angles, [p]))
    assert read_pressure_trace(path, strokes=4).angle.size == 720


def test_non_numeric_cell_and_ragged_row(write):
    text = "angle,p\n-360,1.0\n-359,1.0\n-358,abc\n"
    with pytest.raises(ScenarioError, match=r"t\.csv:4: column 2: 'abc' is not a finite number"):
        read_pressure_trace(write("t.csv", text))
    with pytest.raises(ScenarioError, match=r"r\.csv:3: 3 columns, expected 2"):
        read_pressure_trace(write("r.csv", "angle,p\n-360,1\n-359,1,2\n-358,1\n-357,1\n"))
    with pytest.raises(ScenarioError, match=r"n\.csv:2: column 2: 'nan' is not a finite number"):
        read_pressure_trace(write("n.csv", "-360,1\n-359,nan\n-358,1\n-357,1\n"))


def test_wrong_column_count_and_missing_file(write, tmp_path):
    angles = np.arange(-360.0, 360.0, 4.0)
    path = write("c.csv", trace_text(angles, [smooth(angles)] * 3))
    with pytest.raises(ScenarioError, match=r"c\.csv: 3 pressure columns, expected 1 .* or 4"):
        read_pressure_trace(path, strokes=4, cylinders=4)
    with pytest.raises(ScenarioError, match=r"missing\.csv: cannot read pressure trace"):
        read_pressure_trace(tmp_path / "missing.csv")
