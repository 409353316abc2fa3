"""The layout of a dataset folder and its state on disk.

``OUT/dataset_info.json``, ``OUT/README.md`` (the dataset card) and ``OUT/data/{split}-NNNNN-of-NNNNN.parquet``;
whether a folder holds this grid's dataset, another one, or something else (:class:`DatasetFolderError`).
"""

from __future__ import annotations

import contextlib
import json
import re
from pathlib import Path

from acbb_sim import DATA_FORMAT_VERSION, __version__

from .grid import DATASET_FORMAT, GridConfig

__all__ = [
    "FORMAT",
    "DatasetFolderError",
]

FORMAT = DATASET_FORMAT  # "acbb-sim dataset"
FORMAT_VERSION = DATA_FORMAT_VERSION  # acbb_sim.DATA_FORMAT_VERSION: bumped whenever a seed's rows change
INFO_FILE = "dataset_info.json"
CARD_FILE = "README.md"
DATA_DIR = "data"


class DatasetFolderError(ValueError):
    """The output folder cannot be used as asked (different grid, foreign content, ...)."""


def read_description(info_path: Path) -> dict | None:
    """The parsed ``dataset_info.json`` at ``info_path``, or None where the file is not an acbb-sim dataset
    description (unreadable, not JSON, not a mapping, or of another ``format``)."""
    try:
        info = json.loads(Path(info_path).read_text())
        return info if info.get("format") == FORMAT else None
    except (ValueError, OSError, AttributeError):
        return None


SHARD_NAME = re.compile(r"^[a-z][a-z0-9_]*-\d{5}-of-\d{5}\.parquet$")
"""The name of a shard (``Shard.name``) of any split and shard count: what the generator may remove from
``data/`` (a user's other files there are left alone)."""
TEMPORARY_NAME = re.compile(r"^\..+\.tmp-\d+$")
"""The temporary name of a file being written (``_atomic_write_bytes``), left behind by a run that was killed."""


# ----------------------------------------------------------------------------------------------
# Output folder


def _left_by_a_start(entry: Path) -> bool:
    """An empty ``data/``: what a run stopped between making the folder and describing it leaves (a SIGTERM there
    left a folder that refused the rerun, ``scripts/soak.py`` 2026-12-24); such a folder counts as new."""
    return entry.name == DATA_DIR and entry.is_dir() and not entry.is_symlink() and not any(entry.iterdir())


def _folder_state(out: Path, grid: GridConfig) -> tuple[str, str]:
    """``("new", "")`` (absent, empty, or holding only an empty ``data/``), ``("same", "")`` (this grid) or
    ``("different", why)``.

    Raises
    ------
    DatasetFolderError
        If ``out`` is a file, or a non-empty folder that is not an acbb-sim dataset (never deleted).
    """
    if out.exists() and not out.is_dir():
        raise DatasetFolderError(f"--out: {out} exists and is not a folder")
    if not out.exists() or all(_left_by_a_start(e) for e in out.iterdir()):
        return "new", ""
    info_path = out / INFO_FILE
    if not info_path.is_file():
        raise DatasetFolderError(f"--out: {out} is not empty and has no {INFO_FILE}: not an acbb-sim dataset "
                                 f"folder; choose a new or empty folder")
    info = read_description(info_path)
    if info is None:
        raise DatasetFolderError(f"--out: {info_path} is not an acbb-sim dataset description; "
                                 f"choose another folder (nothing is deleted)")
    if info.get("grid_sha256") == grid.fingerprint():
        return "same", ""
    if info.get("format_version") != FORMAT_VERSION:
        source = f"another data format version ({info.get('format_version')}; this acbb-sim writes {FORMAT_VERSION})"
    elif info.get("acbb_sim_version") != __version__:
        source = "another acbb-sim version"
    else:
        source = "a different grid"
    return "different", (f"{out} holds dataset {info.get('dataset_id')!r} made from {source} (grid_sha256 "
                         f"{str(info.get('grid_sha256'))[:12]}... != {grid.fingerprint()[:12]}...)")


def _clear(out: Path) -> None:
    """``--overwrite``: remove the dataset's own files (its shards, temporary files, description and card); a file
    anyone else put in the folder or in ``data/`` stays, and ``data/`` with it."""
    data = out / DATA_DIR
    if data.is_dir():
        for p in data.iterdir():
            if (SHARD_NAME.match(p.name) or TEMPORARY_NAME.match(p.name)) and p.is_file():
                p.unlink()
        with contextlib.suppress(OSError):
            data.rmdir()  # only when nothing else is left in it
    for name in (INFO_FILE, CARD_FILE):
        with contextlib.suppress(FileNotFoundError):
            (out / name).unlink()
