"""Which task thread is collecting its simulate() calls (see :func:`drivenvh.solvers.batch.run_collected`)."""

from __future__ import annotations

import threading
from typing import Any

LOCAL = threading.local()
"""``LOCAL.collector``: the collector of the calling task thread, absent or None elsewhere."""


def active_collector() -> Any:
    """The collector of the calling task thread (inside ``run_collected``), else None."""
    return getattr(LOCAL, "collector", None)
