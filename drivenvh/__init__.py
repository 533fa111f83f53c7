"""drivenvh: driveline NVH simulation (engine excitation, gear rattle, tip-in shuffle).

The top-level package stays light: importing it must not pull in numpy, scipy or numba,
so that ``drivenvh --help`` starts fast. The Python API of :mod:`drivenvh.api` is re-exported
here and imported on first use::

    import drivenvh
    result = drivenvh.run("rattle", drivenvh.load("scenarios/rattle-baseline.yaml"))
"""

from typing import Any

__version__ = "0.1.0"

_API = ("load", "run", "open", "sweep", "Result")
__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    """``drivenvh.load``, ``run``, ``open``, ``sweep``, ``Result``: from :mod:`drivenvh.api`, lazily."""
    if name in _API:
        from drivenvh import api

        return getattr(api, name)
    raise AttributeError(f"module 'drivenvh' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
