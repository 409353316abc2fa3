"""Deprecated: the recording I/O moved to ``acbb_sim.recordings``, the rest to ``training``.

Kept for code outside the project that still imports ``acbb_sim.realdata`` (the project itself imports the new
homes; ``tests/test_layers.py`` checks it). The names it re-exports are those of ``acbb_sim.recordings``; the others
moved up a layer and are not re-exported here (physics and dataset code must not import ``training``):

- ``cut_windows`` -> ``training.windows.cut_windows``
- ``default_band``, ``envelope_diagnosis`` -> ``training.baseline``
"""

import warnings

from .recordings import (  # noqa: F401
    _CWRU_FAULT,
    _CWRU_NAME,
    CWRU12K_LABEL_INCONSISTENT,
    LABELS,
    G,
    RealDataError,
    Recording,
    _cwru_file,
    file_sha256,
    load_cwru,
    load_manifest,
    parse_real_spec,
    read_signal,
)

warnings.warn("acbb_sim.realdata is deprecated: import acbb_sim.recordings (recording I/O), training.windows "
              "(cut_windows) or training.baseline (envelope_diagnosis, default_band)", DeprecationWarning, stacklevel=2)
