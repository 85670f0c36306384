"""Handing memory the process no longer uses back to the system.

glibc's allocator keeps what Python frees inside its heap, and a heap cannot shrink past
the objects that still live above the freed space: after a phase that made large
temporaries (a year's summary read, its incident record parsed), the process would keep
their pages for the rest of its run. ``malloc_trim`` returns every whole free page.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
from collections.abc import Callable

__all__ = ["release_free_memory"]


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    return getattr(ctypes.CDLL(name), "malloc_trim", None)  # glibc only


def release_free_memory() -> None:
    """Return the C heap's free pages to the system (glibc); elsewhere nothing."""
    trim = _malloc_trim()
    if trim is not None:
        trim(0)
