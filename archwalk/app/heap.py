"""Giving the malloc heap's free pages back to the system (glibc's ``malloc_trim``).

Arrays between 128 KiB and 32 MiB come from glibc's heap once a bigger one has been freed (its
mmap threshold rises to the freed block's size).  Freed, they stay resident: glibc returns only
the free space at the heap's top, so a block freed below a live one keeps its pages.  The viewer
frees such arrays by the hundred MiB while it opens a big model (the levels of detail's
cluster-ordered triangles once attached, the BVH build's and the spawn search's temporaries),
and the heap then holds tens of MiB of free pages; ``malloc_trim(0)`` gives every free whole page
back (madvise), keeping the heap's layout, so what comes after (walking) starts lower.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys


def _trim_function():
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):       # not glibc (musl has no malloc_trim)
        return None
    trim.argtypes = [ctypes.c_size_t]
    trim.restype = ctypes.c_int
    return trim


_TRIM = _trim_function()


def release_free_heap() -> bool:
    """Give the heap's free pages back to the system; False where there is no glibc (nothing
    done).  A few milliseconds for a heap of a few hundred MiB; safe from any thread."""
    if _TRIM is None:
        return False
    _TRIM(0)
    return True
