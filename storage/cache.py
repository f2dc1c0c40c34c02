"""A thread-safe least-recently-used cache bounded by the bytes of what it holds."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

Value = TypeVar("Value")


class ByteBoundedCache(Generic[Value]):
    """Keeps the most recently used values whose sizes sum to at most ``max_bytes``.

    ``size`` gives the bytes a value holds. A value larger than the whole budget is returned but not kept.
    Loading happens outside the lock, so two threads may load the same key once each; the values are
    equal, and the later one wins.
    """

    def __init__(self, max_bytes: int, size: Callable[[Value], int]) -> None:
        assert max_bytes >= 0, max_bytes
        self.max_bytes = max_bytes
        self._size = size
        self._items: OrderedDict[Hashable, tuple[Value, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    @property
    def bytes(self) -> int:
        return self._bytes

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: Hashable, load: Callable[[], Value]) -> Value:
        """The cached value of ``key``, or ``load()`` kept for next time."""
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                self.hits += 1
                return self._items[key][0]
            self.misses += 1
        value = load()
        self.put(key, value)
        return value

    def put(self, key: Hashable, value: Value) -> None:
        size = self._size(value)
        with self._lock:
            if key in self._items:
                self._bytes -= self._items.pop(key)[1]
            if size > self.max_bytes:
                return
            self._items[key] = (value, size)
            self._bytes += size
            while self._bytes > self.max_bytes:
                _, (_, evicted) = self._items.popitem(last=False)
                self._bytes -= evicted

    def discard(self, key: Hashable) -> None:
        with self._lock:
            if key in self._items:
                self._bytes -= self._items.pop(key)[1]
