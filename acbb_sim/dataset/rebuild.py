"""Rebuilding one stored row from its columns (``acbb simulate --from-row DATASET:SAMPLE_ID``).

A row holds every value of its simulation, so :func:`rebuild_row` simulates it again from its columns
(:func:`config_from_row`) and the grid's bearing (and background), bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path

from acbb_sim import __version__

from .folder import DATA_DIR, FORMAT_VERSION, INFO_FILE, DatasetFolderError, read_description
from .generate import _simulate_chunk
from .grid import CHANNELS, GridConfig
from .plan import make_plan
from .sampling import _background_columns
from .shards import EXTRA_COLUMNS
from .simulate import SimulationConfig

__all__ = [
    "load_row",
    "config_from_row",
    "rebuild_row",
]


# ----------------------------------------------------------------------------------------------
# Rebuilding one row from its columns


def load_row(dataset: str | Path, sample_id: int, where: str = "--from-row",
             real_dir: str | Path | None = None) -> tuple[dict, GridConfig]:
    """One stored row of a dataset folder and the dataset's grid (from its ``dataset_info.json``).

    Parameters
    ----------
    dataset : str or Path
        A folder written by :func:`generate`.
    sample_id : int
        The row's ``sample_id``.
    where : str
        What the errors name (the command-line flag).
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) of a hybrid dataset's background manifest (``grid_from_dict``).

    Returns
    -------
    row : dict
        The row as stored (every column of the shard).
    grid : GridConfig
        The grid of ``dataset_info.json`` (its ``grid``: a grid file's mapping), validated.

    Raises
    ------
    DatasetFolderError
        If ``dataset`` is not a dataset folder of this data format, its grid does not load (a hybrid dataset's
        background manifest or recording is missing: the message names the file), or it holds no row
        ``sample_id`` (unknown id, a failed sample, a shard not written yet).
    """
    import pyarrow.parquet as pq

    from .checks import warn
    from .grid import grid_from_dict
    from .validate import GridError

    folder = Path(dataset)
    info_path = folder / INFO_FILE
    if not info_path.is_file():
        raise DatasetFolderError(f"{where}: {folder} is not an acbb-sim dataset folder (no {INFO_FILE}); give a "
                                 f"folder written by generate-dataset")
    info = read_description(info_path)
    if info is None:
        raise DatasetFolderError(f"{where}: {info_path} is not an acbb-sim dataset description")
    if info.get("format_version") != FORMAT_VERSION:
        raise DatasetFolderError(f"{where}: {folder} was written in data format {info.get('format_version')} "
                                 f"(acbb-sim {info.get('acbb_sim_version')}); this code writes format "
                                 f"{FORMAT_VERSION} and cannot rebuild its rows: rebuild them with the code that "
                                 f"writes format {info.get('format_version')}, or regenerate the dataset")
    try:
        grid = grid_from_dict(info["grid"], real_dir=real_dir)
    except GridError as exc:
        raise DatasetFolderError(f"{where}: the grid in {info_path} does not load: {exc}") from None
    if grid.fingerprint() != info.get("grid_sha256") and info.get("acbb_sim_version") == __version__:
        warn(f"{where}: the grid in {info_path} gives another fingerprint than the dataset's "
             f"({grid.fingerprint()[:12]}... != {str(info.get('grid_sha256'))[:12]}...): the rebuilt row may differ")
    plan = make_plan(grid)
    if not (isinstance(sample_id, int) and 0 <= sample_id < plan.n_samples):
        raise DatasetFolderError(f"{where}: no sample {sample_id} in {folder}: its sample ids are 0 to "
                                 f"{plan.n_samples - 1}")
    failed = {f["sample_id"]: f for f in info.get("failed_samples", [])}
    if sample_id in failed:
        raise DatasetFolderError(f"{where}: sample {sample_id} of {folder} failed when it was generated (status "
                                 f"{failed[sample_id]['status']!r}): it has no signal to rebuild")
    shard = next(s for s in plan.shards if sample_id in s.sample_ids)
    path = folder / DATA_DIR / shard.name
    if not path.is_file():
        raise DatasetFolderError(f"{where}: sample {sample_id} belongs to shard {shard.name}, which {folder} does not "
                                 f"hold yet (state {info.get('state')!r}): rerun generate-dataset to finish it")
    table = pq.read_table(path, filters=[("sample_id", "==", sample_id)])
    if table.num_rows != 1:
        raise DatasetFolderError(f"{where}: {path} holds no row with sample_id {sample_id}")
    return table.to_pylist()[0], grid


def config_from_row(row: dict, grid: GridConfig) -> tuple[SimulationConfig, dict]:
    """The simulation of a stored row and the columns the generator adds, as :func:`sample_config` gave them.

    The row's own columns give the :class:`~acbb_sim.dataset.simulate.SimulationConfig`
    (:func:`acbb_sim.dataset.simulate.config_from_row`); the grid gives the bearing's definition and, for a hybrid grid,
    the background recording named by ``background_recording`` and the reference level of the row's condition.

    Parameters
    ----------
    row : dict
        A row of a shard of ``grid`` (:func:`load_row`).
    grid : GridConfig

    Returns
    -------
    config : SimulationConfig
    labels : dict
        As :func:`sample_config` returns them (with the ``_mix`` spec of a hybrid row).
    """
    from .background import Draw
    from .simulate import config_from_row as simulation_of

    config = simulation_of(row, grid.bearing)
    labels = {k: row[k] for k in EXTRA_COLUMNS}
    if grid.background is not None:
        names = [r.name for r in grid.background.recordings]
        if row["background_recording"] not in names:
            raise DatasetFolderError(f"the row's background recording {row['background_recording']!r} is not one of "
                                     f"the grid's ({', '.join(names)})")
        cond = make_plan(grid).conditions[row["condition_id"]]  # the grid's length, not the row's drawn one
        floor_rel = row["background_floor_rel"]  # null: the background alone, the level unused
        d = Draw(names.index(row["background_recording"]), row["background_start_s"],
                 row["background_speed_ratio"], math.nan if floor_rel is None else floor_rel)
        labels |= _background_columns(grid, cond, d)
    return config, labels


def rebuild_row(dataset: str | Path, sample_id: int, where: str = "--from-row",
                real_dir: str | Path | None = None) -> tuple[dict, dict]:
    """Simulate a stored row again from its columns, as the generator did (``acbb simulate --from-row``).

    Parameters
    ----------
    dataset : str or Path
        A folder written by :func:`generate`.
    sample_id : int
        The row's ``sample_id``.
    where : str
        What the errors name.
    real_dir : str or Path, optional
        The real-data root of a hybrid dataset's background manifest (:func:`load_row`).

    Returns
    -------
    rebuilt : dict
        The new row: the row schema of :mod:`acbb_sim.dataset.simulate` and the generator's columns; a signal column the
        grid does not keep is None. Its signals equal the stored ones bit for bit.
    stored : dict
        The row as stored.
    """
    stored, grid = load_row(dataset, sample_id, where, real_dir=real_dir)
    config, labels = config_from_row(stored, grid)
    _, _, (row,) = _simulate_chunk(0, 0, [config], [labels])
    for name in set(CHANNELS) - set(grid.signal.channels):
        row[name] = None
    return row, stored
