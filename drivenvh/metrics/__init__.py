"""Metrics: kernel output -> the named scalars of a RunResult (one module per result kind)."""
