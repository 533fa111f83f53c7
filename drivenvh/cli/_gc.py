"""The command line imports with the cyclic garbage collector paused.

Importing the CLI creates a few hundred thousand objects that live as long as the process: typer's
and pydantic's modules, the scenario models and their core schemas. While they are created, the
collector runs every few hundred allocations and each full collection walks all of them again; and
every later full collection (during the command's own imports and its run) walks them once more.
None of them is garbage. So :mod:`drivenvh.cli` pauses the collector before its first import
(:func:`pause`) and, once everything is imported, moves the objects that exist into the permanent
generation, which collections skip (:func:`resume`: ``gc.freeze()``), and switches the collector on
again: the command's own cyclic garbage (a long sweep's) is still collected. Measured on ``drivenvh
rattle bench/r1.yaml``: see ``bench/README.md`` (start-up). The Python API (``import drivenvh``)
is not affected; a collector that was off already stays off.
"""

from __future__ import annotations

import gc

_paused: list[bool] = []
"""True once :func:`pause` switched the collector off (and :func:`resume` has not yet switched it on)."""


def pause() -> bool:
    """Switch the collector off if it is on. Returns True if it did."""
    if not gc.isenabled():
        return False
    gc.disable()
    _paused.append(True)
    return True


def resume() -> bool:
    """Freeze every object that exists now into the permanent generation and switch the collector on
    again, if :func:`pause` switched it off. Returns True if it did."""
    if not _paused:
        return False
    _paused.clear()
    gc.freeze()
    gc.enable()
    return True


pause()
