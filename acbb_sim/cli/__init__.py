"""The command line, every entry point in one folder: it may import every layer below it.

:mod:`~acbb_sim.cli.acbb` (``acbb``), :mod:`~acbb_sim.cli.generate` (``generate-dataset`` / ``acbb generate``),
:mod:`~acbb_sim.cli.train` (``acbb train / evaluate / benchmark / sim2real``, ``train-diagnosis``),
:mod:`~acbb_sim.cli.workflow` (``sim2real`` and the seed ensembles), :mod:`~acbb_sim.cli.api` (the commands' steps
as Python functions, re-exported at the package top) and :mod:`~acbb_sim.cli.plotting` (``acbb plot``).

The console scripts of ``pyproject.toml`` point here (``acbb_sim.cli:main`` ...); importing this package loads
neither NumPy nor the simulator, so ``acbb --version`` answers at once.
"""

from .acbb import generate_main, main, train_main

__all__ = ["main", "generate_main", "train_main"]
