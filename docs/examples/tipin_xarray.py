"""Tip-in shapers compared, saved, reopened with xarray, and the residual shuffle tabulated.

``python docs/examples/tipin_xarray.py``; needs xarray and h5netcdf (``pip install xarray h5netcdf``).
"""

import os
import tempfile
from pathlib import Path

import xarray as xr

import drivenvh

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(os.environ.get("DRIVENVH_EXAMPLES_OUT") or tempfile.mkdtemp(prefix="drivenvh-example-"))

result = drivenvh.run("tipin", ROOT / "scenarios/tipin-2nd-gear.yaml", compare=True)
path = result.save(OUT / "tipin-compare.h5")          # the same file `drivenvh tipin --compare` writes

# the file opens in xarray with a time coordinate in every shaper's group
tree = xr.open_datatree(path, engine="h5netcdf")
for shaper in ("none", "precomp", "twostep"):
    acceleration = tree[f"tipin/{shaper}"].to_dataset(inherit=True)["acceleration"]
    late = acceleration.sel(time=slice(1.5, None))     # after the tip-in transient
    print(f"{shaper:8s} peak-to-peak after 1.5 s: {float(late.max() - late.min()):.4f} {acceleration.attrs['units']}")

# drivenvh.open reads the same file back: metrics with units
again = drivenvh.open(path)
for name in ("shapers.none.p2p_acceleration", "shapers.precomp.p2p_acceleration"):
    print(name, again.metrics[name].value, again.metrics[name].unit)
