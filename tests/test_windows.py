"""``training.windows``: cutting signals into windows."""

import numpy as np

from training.windows import cut_windows, window_starts


def test_window_starts_count():
    assert list(window_starts(1280, 512, 256)) == [0, 256, 512, 768]
    assert list(window_starts(1280, 512, 512, shift=100)) == [100, 612]
    assert window_starts(500, 512, 256).size == 0


def test_cut_windows():
    w = cut_windows(np.arange(10.0), 4)
    assert w.shape == (2, 4) and w[1, 0] == 4
    assert cut_windows(np.arange(3.0), 4).shape == (0, 4)
