__version__ = "0.1.0"

DATA_FORMAT_VERSION = 7
"""Version of what the generator writes: bumped whenever the rows of a given grid and seed change (the simulator's
output, a column, the random streams). It is part of every grid fingerprint, so a dataset folder made by another
format version is never resumed, and ``tests/test_format_version.py`` fails when a fixed seed's output changes while
it stays the same. 1: up to the hybrid datasets; 2: ``background:`` columns, the version in the fingerprint; 3: every
value of a sample's simulation in its row (``cap``, ``coupling``, ``noise_color``, ``random_am_hz``, ``line_hz``,
``ball_track_memory``, the solver settings; ``transfer_path`` from the simulator; ``tones``, ``noise_structural``
and ``ball_track_fraction`` as drawn), the resolved grid loadable as a grid file; 4: long RK4 steps between the
defect windows (``dynamics.long_step_rule``; signals change at the 1e-4 level); 5: one random stream per option
of a sample (``acbb_sim.options``) and per stage of the simulator (``simulate.STAGES``), the transfer path always
drawn by the generator, the option columns in table order, the ``gain_error`` column; 6: the slip, each contact's
spline peaks and the ball gate from their own children of the dynamics stage's stream; 7: steps of two recording
intervals inside the ring-down after an impact (``dynamics.RING_PAIR_TIME_CONSTANTS``) and 10 fine steps per transit
for a capped defect (``dynamics.steps_per_transit_for``); signals change at the 1e-4 level."""

API = ("simulate_signal", "generate_dataset", "load_dataset", "train_model", "benchmark_model")
"""The Python API (:mod:`acbb_sim.api`), re-exported here and imported on first use: ``import acbb_sim`` stays
light (``acbb --version`` reads this module alone)."""

__all__ = ["__version__", "DATA_FORMAT_VERSION", *API]


def __getattr__(name):
    if name in API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'acbb_sim' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(API))
