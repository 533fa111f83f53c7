"""Scenario -> plain arrays for the solvers (the schema stops here)."""
