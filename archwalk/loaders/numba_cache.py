"""Whether numba kernels can be loaded from its disk cache instead of compiled: one look at
numba's own index of each kernel's cached overloads, shared by the loaders' kernels and the
collision kernels (`archwalk.walk.warmup`).  Imports numba only when called."""

from __future__ import annotations


def disk_cached(dispatchers) -> bool:
    """True when every numba dispatcher in ``dispatchers`` has an entry in numba's disk cache
    for this machine's CPU and its current source (so its first call loads instead of
    compiling); False when one has none, or when numba's cache cannot be inspected (then
    assume the worst)."""
    try:
        from numba.core.registry import cpu_target

        magic = cpu_target.target_context.codegen().magic_tuple()
        for dispatcher in dispatchers:
            # the index is empty when missing, stale or written by another numba version;
            # its keys are (signature, magic tuple, hashes)
            index = dispatcher._cache._cache_file._load_index()
            if not any(isinstance(key, tuple) and len(key) > 1 and key[1] == magic
                       for key in index):
                return False
        return True
    except Exception:  # noqa: BLE001 - numba internals differ: treat the cache as cold
        return False
