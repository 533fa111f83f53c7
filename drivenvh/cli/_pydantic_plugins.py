"""The command line starts without looking for pydantic plugins.

The first time a pydantic model is built, pydantic's plugin loader (``pydantic.plugin._loader``)
imports :mod:`importlib.metadata` (with ``email``, ``zipfile``, ``csv``) and reads the entry points
of every installed distribution: about 4 % of the instructions of a whole ``drivenvh rattle``
process, for plugins (observability hooks) a command line run has no use for. So, unless the
environment sets ``PYDANTIC_DISABLE_PLUGINS`` (then pydantic's own loader runs and follows it), the
CLI puts a loader module in its place whose :func:`get_plugins` returns no plugin: what pydantic's
loader returns with ``PYDANTIC_DISABLE_PLUGINS=__all__``. This module is imported by
:mod:`drivenvh.cli` before any scenario model is defined; the Python API (``import drivenvh``) is
not affected.
"""

from __future__ import annotations

import os
import sys
import types
from collections.abc import Iterable
from typing import Any

LOADER = "pydantic.plugin._loader"
"""The module of pydantic that finds plugins (imported by pydantic when it builds its first validator)."""


def get_plugins() -> Iterable[Any]:
    """No plugin: the value of pydantic's ``get_plugins`` with ``PYDANTIC_DISABLE_PLUGINS=__all__``."""
    return ()


def skip_plugin_search() -> bool:
    """Put the plugin-free loader in place, unless plugins are configured or already loaded.

    Returns True if it did (``PYDANTIC_DISABLE_PLUGINS`` unset and pydantic's loader not yet
    imported), False otherwise.
    """
    if "PYDANTIC_DISABLE_PLUGINS" in os.environ or LOADER in sys.modules:
        return False
    loader = types.ModuleType(LOADER, "pydantic's plugin loader as the drivenvh CLI runs it: no plugins.")
    loader.get_plugins = get_plugins  # type: ignore[attr-defined]
    sys.modules[LOADER] = loader
    return True


skip_plugin_search()
