"""An explicit, size-bounded memo that the caller owns (no module-level caches anywhere in drivenvh).

Keys are tuples of plain values (numbers, strings, tuples of them), never object ids, so a value
found under a key is the value that key describes. Values are shared: callers do not mutate them.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any, TypeVar

T = TypeVar("T")

DEFAULT_ENTRIES = 512   # plant-level arrays of a tip-in run are at most a few kB each


class BoundedCache:
    """At most ``max_entries`` values (all dropped when full), plus one slot for the last large array.

    Examples
    --------
    >>> cache = BoundedCache(max_entries=2)
    >>> cache.get(("a", 1), lambda: 10), cache.get(("a", 1), lambda: 99)
    (10, 10)
    >>> _ = cache.get(("b",), lambda: 2); _ = cache.get(("c",), lambda: 3)   # full: emptied, then c
    >>> len(cache)
    1
    """

    def __init__(self, max_entries: int = DEFAULT_ENTRIES) -> None:
        if max_entries < 1:
            raise ValueError(f"max_entries must be at least 1, got {max_entries}")
        self.max_entries = max_entries
        self._entries: dict[Hashable, Any] = {}
        self._last: tuple[Hashable, Any] | None = None

    def get(self, key: Hashable, build: Callable[[], T]) -> T:
        """``build()``, memoised on ``key``."""
        value = self._entries.get(key)
        if value is None:
            if len(self._entries) >= self.max_entries:
                self._entries.clear()
            value = self._entries[key] = build()
        return value

    def last(self, key: Hashable, build: Callable[[], T]) -> T:
        """``build()``, kept only while ``key`` is the last one asked for (one large array, e.g. a time grid)."""
        if self._last is None or self._last[0] != key:
            self._last = (key, build())
        return self._last[1]

    def clear(self) -> None:
        self._entries.clear()
        self._last = None

    def __len__(self) -> int:
        return len(self._entries)
