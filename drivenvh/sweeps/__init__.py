"""Parameter sweeps: plan (the sweep file), cases, journal, executors (local processes, Dask), run.

The Python entry point is :func:`drivenvh.sweep` (drivenvh.api); this package is its machinery.
"""
