"""The byte-bounded LRU cache."""

from __future__ import annotations

from storage.cache import ByteBoundedCache


def test_evicts_least_recently_used_within_budget():
    loads = []
    cache: ByteBoundedCache[bytes] = ByteBoundedCache(10, len)

    def loader(key):
        def load():
            loads.append(key)
            return b"x" * 4

        return load

    for key in "abc":
        cache.get(key, loader(key))  # c evicts a: 12 bytes > 10
    assert loads == ["a", "b", "c"] and len(cache) == 2 and cache.bytes == 8
    cache.get("b", loader("b"))  # a hit; now c is the oldest
    cache.get("a", loader("a"))  # a reloaded, c evicted
    cache.get("b", loader("b"))
    assert loads == ["a", "b", "c", "a"] and (cache.hits, cache.misses) == (2, 4)


def test_oversized_values_are_not_kept():
    cache: ByteBoundedCache[bytes] = ByteBoundedCache(3, len)
    assert cache.get("big", lambda: b"12345") == b"12345"
    assert len(cache) == 0 and cache.bytes == 0


def test_put_replaces_and_discard_removes():
    cache: ByteBoundedCache[bytes] = ByteBoundedCache(100, len)
    cache.put("k", b"abc")
    cache.put("k", b"abcdef")
    assert cache.bytes == 6 and cache.get("k", lambda: b"") == b"abcdef"
    cache.discard("k")
    cache.discard("missing")
    assert cache.bytes == 0 and len(cache) == 0
