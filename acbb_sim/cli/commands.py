"""The ``acbb`` subcommands: their names, one-line helps and registrars (``acbb_sim.cli.acbb.build_parser``)."""

COMMANDS = {
    "bearing": ("Hertz constants, quasi-static state and characteristic frequencies", "bearing"),
    "simulate": ("simulate one vibration signal and write it as one Parquet row", "simulate"),
    "compare": ("compare a measured recording with a simulated row (Table 6-7 metrics and more)", "compare"),
    "grids": ("list the grids that ship with acbb-sim, or copy one to edit", "grids"),
    "plot": ("plot one row of a generated dataset: signal, spectrum, envelope spectrum", "plot"),
    "generate": ("simulate a dataset grid into labelled Parquet shards (resumable)", "acbb_sim.cli.generate"),
    "train": ("train the 1D-CNN fault classifier / defect-size regressor", "acbb_sim.cli.train"),
    "evaluate": ("re-evaluate a trained checkpoint on a dataset's test split", "acbb_sim.cli.train"),
    "benchmark": ("evaluate a synthetic-trained model on real recordings", "acbb_sim.cli.train"),
    "sim2real": ("generate a grid, train on it and benchmark on real sets, in one command", "acbb_sim.cli.train"),
    "diagnose": ("call unlabelled recordings with a trained model: each recording's decision", "acbb_sim.cli.diagnose"),
}
"""The subcommands in the order of ``acbb --help``: name -> (its one-line help, its registrar: a function of
``acbb_sim.cli.acbb`` or a module with ``register(subparsers)``). A registrar builds its commands' options and
imports what they need (the simulator, the trainer); only the registrar of the command being run is called, the
other commands are listed from this table, so that ``acbb --help``, ``acbb grids`` and ``acbb bearing`` answer
without importing either.
"""
