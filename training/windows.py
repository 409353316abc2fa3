"""Signals -> fixed-length windows: the one windowing rule of the trainer and of the benchmark on real recordings.

Pure functions on arrays (no torch), so the benchmark's envelope baseline and the scripts use them without the
trainer's dependencies.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cut_windows"]


def cut_windows(x: np.ndarray, length: int = 2048, hop: int | None = None) -> np.ndarray:
    """Non-overlapping (or ``hop``-spaced) windows of a 1-D signal: (n_windows, length)."""
    hop = length if hop is None else hop
    if length < 2 or hop < 1:
        raise ValueError("length must be >= 2 and hop >= 1")
    n = 1 + (len(x) - length) // hop if len(x) >= length else 0
    if n == 0:
        return np.empty((0, length))
    idx = np.arange(length)[None, :] + hop * np.arange(n)[:, None]
    return np.asarray(x)[idx]
