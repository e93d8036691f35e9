"""wmr_planner.lru: the planner's request-map cache, least recently used out."""

from __future__ import annotations

import threading

import pytest

from wmr_planner.lru import LruCache

pytestmark = pytest.mark.unit


def test_the_least_recently_used_goes_first() -> None:
    cache: LruCache[str, int] = LruCache(2)
    cache.put('a', 1)
    cache.put('b', 2)
    assert cache.get('a') == 1  # a is now the most recently used
    cache.put('c', 3)
    assert (cache.get('a'), cache.get('b'), cache.get('c'), len(cache)) == (1, None, 3, 2)
    cache.put('a', 4)  # a new value for a key refreshes it
    cache.put('d', 5)
    assert (cache.get('a'), cache.get('c'), cache.get('d')) == (4, None, 5)


def test_resize_trims_now_and_zero_keeps_nothing() -> None:
    cache: LruCache[int, str] = LruCache(3)
    for key in range(3):
        cache.put(key, str(key))
    cache.resize(1)
    assert len(cache) == 1 and cache.get(2) == '2' and cache.capacity == 1
    cache.resize(0)
    cache.put(7, 'seven')
    assert len(cache) == 0 and cache.get(7) is None
    cache.resize(2)
    cache.put(7, 'seven')
    cache.clear()
    assert len(cache) == 0
    with pytest.raises(ValueError, match='capacity must be >= 0, got -1'):
        LruCache(-1)


def test_threads_never_see_more_than_the_capacity() -> None:
    cache: LruCache[int, int] = LruCache(4)
    sizes: list[int] = []

    def work(offset: int) -> None:
        for k in range(2000):
            cache.put(offset + k % 16, k)
            cache.get(offset + (k * 7) % 16)
            sizes.append(len(cache))

    threads = [threading.Thread(target=work, args=(100 * n,)) for n in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert max(sizes) <= 4 and len(cache) == 4
