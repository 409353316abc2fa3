"""The C heap a training leaves behind: kept for reuse while a network trains, given back between stages.

Both act through glibc's allocator (``ctypes``); on another C library they do nothing (the collection aside) and
change no result either way.
"""

from __future__ import annotations

import ctypes
import gc

__all__ = ["hold_freed_heap", "release_memory", "HEAP_MMAP_THRESHOLD", "HEAP_TRIM_THRESHOLD"]

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc <malloc.h> mallopt parameters
HEAP_MMAP_THRESHOLD = 32 * 2**20  # [B] glibc's largest (DEFAULT_MMAP_THRESHOLD_MAX on 64-bit systems)
HEAP_TRIM_THRESHOLD = 128 * 2**20  # [B] free heap top kept for reuse


def _glibc():
    """glibc as a ``ctypes`` library, or None where the C library is another."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt, libc.malloc_trim  # noqa: B018 - both must exist
    except (OSError, AttributeError):
        return None
    return libc


def hold_freed_heap() -> bool:
    """Let glibc's allocator keep freed blocks for reuse instead of handing them back to the system at once: blocks
    below ``HEAP_MMAP_THRESHOLD`` come from the heap, not each from a mapping of its own, and up to
    ``HEAP_TRIM_THRESHOLD`` of free heap top stays (``mallopt`` ``M_MMAP_THRESHOLD``, ``M_TRIM_THRESHOLD``). A training
    step allocates and frees activations of 0.1-2 MiB; glibc's threshold starts at 128 KiB and rises only once a
    larger mapped block is freed (a validation pass's, or the first epoch's inputs), so until then every step maps,
    faults in and unmaps its activations: a later epoch of the quick grid 2.4 s with the thresholds set, 3.4-3.8 s
    without (2026-12-25, 2 cores, docs/experiments.md). ``release_memory`` still gives the heap back between stages.
    Returns whether it was set: False where the C library is not glibc."""
    libc = _glibc()
    if libc is None:
        return False
    return bool(libc.mallopt(M_MMAP_THRESHOLD, HEAP_MMAP_THRESHOLD)) and bool(
        libc.mallopt(M_TRIM_THRESHOLD, HEAP_TRIM_THRESHOLD))


def release_memory() -> None:
    """Collect what a finished training left unreachable and give the freed heap back to the system (glibc's
    ``malloc_trim``; elsewhere only the collection). Without it the next member of an ensemble starts on the first
    one's fragmented heap (and ``sim2real``'s training on the generator's): peak memory of the default pair on the
    quick grid 0.77 -> 0.71 GiB (docs/experiments.md, "Peak memory of the pair and of sim2real")."""
    gc.collect()
    libc = _glibc()
    if libc is not None:
        libc.malloc_trim(0)
