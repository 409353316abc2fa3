__version__ = "0.1.0"

DATA_FORMAT_VERSION = 8
"""Version of what the generator writes: bumped whenever the rows of a given grid and seed change (the simulator's
output, a column, the random streams). It is part of every grid fingerprint, so a dataset folder made by another
format version is never resumed, and ``tests/test_format_version.py`` fails when a fixed seed's output changes while
it stays the same. What each version changed, and when, is in ``CHANGELOG.md`` at the repository root."""

API = ("simulate_signal", "generate_dataset", "load_dataset", "train_model", "benchmark_model",
       "diagnose_recordings")
"""The Python API (:mod:`acbb_sim.cli.api`), re-exported here and imported on first use: ``import acbb_sim`` stays
light (``acbb --version`` reads this module alone)."""

__all__ = ["__version__", "DATA_FORMAT_VERSION", *API]


def __getattr__(name):
    if name in API:
        from .cli import api

        return getattr(api, name)
    raise AttributeError(f"module 'acbb_sim' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(API))
