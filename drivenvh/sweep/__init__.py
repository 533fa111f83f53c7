"""Parameter sweeps: plan (the sweep file), cases, journal, executors (local processes, Dask), run."""
