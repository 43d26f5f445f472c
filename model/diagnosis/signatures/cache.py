"""In-memory LRUs of signature libraries (speed nodes and their views) and store reads.

Thread-safe: the service diagnoses in worker threads that share these caches.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict

from model.diagnosis.signatures.library import SignatureLibrary, SignatureStore
from model.errors import ParameterError

LRU_SIZE = 32


_CACHE: OrderedDict[str, SignatureLibrary] = OrderedDict()  # views, by library_key
_NODES: OrderedDict[str, SignatureLibrary] = OrderedDict()  # nodes, by node_key
_CACHE_LOCK = threading.Lock()
_BUILD_LOCKS: dict[str, threading.Lock] = {}
_STATS = {"hits": 0, "misses": 0, "store_hits": 0, "simulations": 0}


def clear_signature_cache() -> None:
    """Empty the in-memory LRUs and reset their counters."""
    with _CACHE_LOCK:
        _CACHE.clear()
        _NODES.clear()
        for name in _STATS:
            _STATS[name] = 0


def signature_cache_info() -> dict[str, int]:
    """Counters of the in-memory cache: hits, misses, store_hits, simulations, size, nodes."""
    with _CACHE_LOCK:
        return {**_STATS, "size": len(_CACHE), "nodes": len(_NODES)}


def _from_store(store: SignatureStore, key: str) -> SignatureLibrary | None:
    raw = store.get(key)
    if raw is None:
        return None
    if isinstance(raw, bytes | bytearray):
        raw = json.loads(bytes(raw).decode())
    try:
        library = SignatureLibrary.from_dict(raw)
    except ParameterError:
        return None  # stale or foreign entry: rebuild
    return library if library.key == key else None


def _memory_get(
    cache: OrderedDict[str, SignatureLibrary], key: str, *, count: bool = True
) -> SignatureLibrary | None:
    with _CACHE_LOCK:
        cached = cache.get(key)
        if cached is not None:
            cache.move_to_end(key)
        if count:
            _STATS["hits" if cached is not None else "misses"] += 1
        return cached


def _remember(
    cache: OrderedDict[str, SignatureLibrary], key: str, library: SignatureLibrary
) -> SignatureLibrary:
    with _CACHE_LOCK:
        library = cache.setdefault(key, library)  # a concurrent view of the same key wins
        cache.move_to_end(key)
        while len(cache) > LRU_SIZE:
            cache.popitem(last=False)
    return library


def _key_lock(key: str) -> threading.Lock:
    with _CACHE_LOCK:
        lock = _BUILD_LOCKS.get(key)
        if lock is None:
            lock = _BUILD_LOCKS[key] = threading.Lock()
            while len(_BUILD_LOCKS) > 4 * LRU_SIZE:
                # Forget the oldest lock that nobody holds.
                for old, held in list(_BUILD_LOCKS.items()):
                    if old != key and not held.locked():
                        del _BUILD_LOCKS[old]
                        break
                else:
                    break
        return lock
