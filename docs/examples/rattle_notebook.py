"""A notebook in ten lines: load a scenario, run it, read metrics, a table, xarray, a sweep and a plot.

Run it as ``python docs/examples/rattle_notebook.py`` (the test suite runs it too). Figures go to
a temporary folder unless DRIVENVH_EXAMPLES_OUT names one.
"""

import os
import tempfile
from pathlib import Path

import drivenvh

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(os.environ.get("DRIVENVH_EXAMPLES_OUT") or tempfile.mkdtemp(prefix="drivenvh-example-"))
SHORT = {"simulation.duration": "1.2 s", "simulation.settle": "0.4 s"}     # a quick run for the example

# 1. load (extends and overrides resolved, every value validated and SI)
spec = drivenvh.load(ROOT / "scenarios/rattle-baseline.yaml", set=SHORT)
# 2. run: the same command and options as `drivenvh rattle`
result = drivenvh.run("rattle", spec)
peak = result.metrics["pairs.3rd.peak_impact_force"]
print(f"3rd gear peak impact force: {peak.value:.1f} {peak.unit}; warnings: {result.warnings}")
# 3. the printed table as a DataFrame, in display units (rpm, um, degC ...)
print(result.table(0).to_string())
# 4. the time series as xarray, with named coordinates
force = result.to_xarray()["speed_0/pairs/3rd"].to_dataset(inherit=True)["force"]
print(f"force samples: {force.sizes['time']}, from {float(force.time[0]):.2f} s to {float(force.time[-1]):.2f} s")
# 5. a sweep -> DataFrame, one row per case, swept values in the unit they were given
table = drivenvh.sweep(ROOT / "scenarios/rattle-baseline.yaml", {"transmission.pairs[2].backlash": ["40 um", "80 um"]},
                       command="rattle", metrics=["pairs.3rd.peak_impact_force"], set=SHORT, units="display")
print(table.drop(columns=["message"]).to_string(index=False))
# 6. every figure of the run, as `drivenvh plot` draws them (matplotlib: pip install 'drivenvh[plot]')
for path in result.plot(OUT):
    print(f"wrote {path}")
