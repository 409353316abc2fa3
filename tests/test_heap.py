"""training.heap: glibc's thresholds while a network trains, and the heap given back between stages."""

import ctypes
import platform

import pytest

from training import heap


class FakeLibc:
    def __init__(self):
        self.calls = []

    def mallopt(self, param, value):
        self.calls.append(("mallopt", param, value))
        return 1

    def malloc_trim(self, pad):
        self.calls.append(("malloc_trim", pad))
        return 1


def test_hold_freed_heap_raises_glibcs_thresholds_and_release_memory_trims(monkeypatch):
    """The trainer lets glibc keep freed blocks (mallopt M_MMAP_THRESHOLD -3 and M_TRIM_THRESHOLD -1) and the workflow
    trims the heap between stages through the same library."""
    libc = FakeLibc()
    monkeypatch.setattr(ctypes, "CDLL", lambda name: libc)
    assert heap.hold_freed_heap() is True
    heap.release_memory()
    assert libc.calls == [("mallopt", -3, 32 * 2**20), ("mallopt", -1, 128 * 2**20), ("malloc_trim", 0)]


def test_on_another_c_library_both_change_nothing(monkeypatch):
    def no_glibc(name):
        raise OSError(f"{name}: cannot open shared object file")

    monkeypatch.setattr(ctypes, "CDLL", no_glibc)
    assert heap.hold_freed_heap() is False
    heap.release_memory()  # the collection alone, no error


@pytest.mark.skipif(not (platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"), reason="not glibc")
def test_the_real_glibc_takes_both_values():
    assert heap.hold_freed_heap() is True
