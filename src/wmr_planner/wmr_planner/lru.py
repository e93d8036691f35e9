"""A thread-safe least-recently-used cache (no rclpy here).

The planner node keeps the request maps it prepared in one, by content; at most ``capacity``
values are kept, the least recently used (read or written) dropped first, and a capacity of 0
keeps nothing.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Generic, TypeVar

__all__ = ['LruCache']

K = TypeVar('K')
V = TypeVar('V')


class LruCache(Generic[K, V]):
    """At most ``capacity`` values by key; every method may be called from any thread."""

    def __init__(self, capacity: int) -> None:
        self._values: OrderedDict[K, V] = OrderedDict()
        self._lock = threading.Lock()
        self.capacity = 0
        self.resize(capacity)

    def get(self, key: K) -> V | None:
        """The value of ``key`` (now the most recently used), or None."""
        with self._lock:
            value = self._values.get(key)
            if value is not None:
                self._values.move_to_end(key)
            return value

    def put(self, key: K, value: V) -> None:
        with self._lock:
            self._values[key] = value
            self._values.move_to_end(key)
            self._trim()

    def resize(self, capacity: int) -> None:
        """Keep at most ``capacity`` values from now on (dropping the least recently used)."""
        if capacity < 0:
            raise ValueError(f'capacity must be >= 0, got {capacity}')
        with self._lock:
            self.capacity = capacity
            self._trim()

    def clear(self) -> None:
        with self._lock:
            self._values.clear()

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)

    def _trim(self) -> None:
        while len(self._values) > self.capacity:
            self._values.popitem(last=False)
