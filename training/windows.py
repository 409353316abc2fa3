"""Signals -> fixed-length windows: the one windowing rule of the trainer and of the benchmark on real recordings.

Pure functions on arrays (no torch), so the benchmark's envelope baseline and the scripts use them without the
trainer's dependencies.
"""

from __future__ import annotations

import numpy as np

__all__ = ["window_starts", "cut_windows"]


def window_starts(n: int, window_length: int, hop: int, shift: int = 0) -> np.ndarray:
    """Start indices of the windows of a row of ``n`` samples, delayed by ``shift`` samples."""
    if n - shift < window_length:
        return np.zeros(0, dtype=np.int64)
    return np.arange(shift, n - window_length + 1, hop, dtype=np.int64)


def cut_windows(x: np.ndarray, length: int = 2048, hop: int | None = None) -> np.ndarray:
    """Non-overlapping (or ``hop``-spaced) windows of a 1-D signal: (n_windows, length), starts ``window_starts``."""
    hop = length if hop is None else hop
    if length < 2 or hop < 1:
        raise ValueError("length must be >= 2 and hop >= 1")
    starts = window_starts(len(x), length, hop)
    if starts.size == 0:
        return np.empty((0, length))
    return np.asarray(x)[starts[:, None] + np.arange(length)]
