"""The grids, real-data manifests and training config that ship with the package (``acbb grids``).

In a source checkout they are ``datasets/*.yaml``, ``datasets/real/*`` and ``training/configs/default.yaml``; an
installed wheel carries the same files as the data-only package ``acbb_sim._datasets`` (``datasets`` itself cannot
be a package: ``import datasets`` is Hugging Face's). So ``generate-dataset --grid quick`` works without the source
tree: a ``--grid`` that is not a file but the name of a shipped grid means that grid.
"""

from __future__ import annotations

import importlib.util
import itertools
import os
import re
import shutil
from pathlib import Path

import yaml

__all__ = ["datasets_dir", "grid_names", "grid_path", "resolve_grid", "grid_summary", "copy_grid",
           "training_config_path"]

_SOURCE_DATASETS = Path(__file__).resolve().parents[2] / "datasets"
_WHEEL_DATASETS = Path(__file__).resolve().parents[1] / "_datasets"  # a namespace package: no __init__.py to import


def datasets_dir() -> Path:
    """The folder of the shipped grids: ``datasets/`` of a source checkout, else the installed package's copy."""
    if (_SOURCE_DATASETS / "quick.yaml").is_file():
        return _SOURCE_DATASETS
    return _WHEEL_DATASETS


def grid_names() -> list[str]:
    """Names of the shipped grids (file stems), sorted."""
    return sorted(p.stem for p in datasets_dir().glob("*.yaml"))


def grid_path(name: str) -> Path:
    """The file of the shipped grid ``name`` (with or without ``.yaml``); an unknown name lists the valid ones."""
    stem = name.removesuffix(".yaml")
    path = datasets_dir() / f"{stem}.yaml"
    if "/" in stem or "\\" in stem or not path.is_file():
        raise FileNotFoundError(f"no shipped grid {name!r} (shipped: {', '.join(grid_names())}; `acbb grids` lists "
                                f"them)")
    return path


def resolve_grid(text: str) -> Path:
    """``--grid``: a path (an existing file, or anything with a folder or a suffix: ``load_grid`` reports it) is
    itself; a bare name is the shipped grid of that name (``quick``)."""
    path = Path(text)
    if path.is_file() or path.suffix or len(path.parts) > 1:
        return path
    try:
        return grid_path(text)
    except FileNotFoundError:
        raise FileNotFoundError(f"--grid: grid file not found: {text}, and no shipped grid of that name (shipped: "
                                f"{', '.join(grid_names())})") from None


def grid_summary(name: str) -> str:
    """The line ``acbb grids`` shows for the shipped grid ``name``: the first sentence of its ``description:``, or of
    the comment at the top of the file where it has none."""
    text = grid_path(name).read_text()
    description = (yaml.safe_load(text) or {}).get("description")
    if not description:  # the comment's first paragraph
        head = itertools.takewhile(lambda line: line.startswith("#") and line.strip("# "), text.splitlines())
        description = " ".join(line.lstrip("#").strip() for line in head) or "(no description)"
    return re.split(r"(?<=\.)\s+(?=[A-Z])", " ".join(str(description).split()), maxsplit=1)[0]


def copy_grid(name: str, dest: str | Path) -> list[Path]:
    """Copy the shipped grid ``name`` to ``dest``, with the bearing file and the background manifest it names by a
    relative path (kept at the same place relative to the copy, so the copy's references point to the copies).

    ``dest`` is a file, or a folder when it exists as one or ends in a path separator (then created): the copy is
    ``dest/NAME.yaml``. The manifest keeps its comments and its ``# root:`` rule (``acbb_sim.dataset.recordings``): rows
    relative to the real-data root stay so (the copy reads the recordings from ``--real-dir`` / ``ACBB_REAL_DATA``
    like the shipped one), rows relative to the manifest become absolute paths of the same files, and the bearing
    files it names by a relative path are copied beside it. Refuses to replace existing files or to create the
    folder of a file ``dest``; then nothing is written.

    Returns
    -------
    list of Path
        The files written, the grid first.
    """
    src = grid_path(name)
    into = str(dest).endswith((os.sep, os.altsep or os.sep)) or Path(dest).is_dir()
    dest = Path(dest)
    target = dest / src.name if into else dest
    folder = target.parent
    if folder.exists() and not folder.is_dir():
        raise FileExistsError(f"{folder} is a file, not a folder; choose another destination (nothing was copied)")
    if not into and not folder.is_dir():
        raise FileNotFoundError(f"the folder {folder} does not exist; create it first, or end DEST with {os.sep} to "
                                f"copy into a new folder DEST (nothing was copied)")
    d = yaml.safe_load(src.read_text()) or {}
    copies = {target: src}  # destination -> source file or text
    bearing = d.get("bearing")
    if isinstance(bearing, str) and bearing.endswith((".yaml", ".yml")) and not Path(bearing).is_absolute():
        copies[folder / bearing] = src.parent / bearing
    background = d.get("background")
    manifests = [background.get("manifest")] if isinstance(background, dict) else []
    for manifest in manifests:
        if isinstance(manifest, str) and not Path(manifest).is_absolute():
            text, bearings = _copied_manifest(src.parent / manifest)
            copies[folder / manifest] = text
            for rel in bearings:
                copies.setdefault((folder / manifest).parent / rel, (src.parent / manifest).parent / rel)
    for to in copies:
        if to.exists():
            raise FileExistsError(f"{to} exists; choose another destination (nothing was copied)")
    for to, frm in copies.items():
        to.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(frm, Path):
            shutil.copyfile(frm, to)
        else:
            to.write_text(frm)
    return list(copies)


def _copied_manifest(path: Path) -> tuple[str, list[str]]:
    """The text of a copy of the manifest CSV ``path`` that reads the same recordings from another folder, and the
    bearing files (relative to the CSV) to copy beside it.

    Rows relative to the real-data root (``# root: data``) stay as they are; rows relative to the manifest become
    absolute. A bearing file named by a plain relative path (no ``..``) is copied with it; any other becomes
    absolute."""
    from .recordings import read_manifest

    mf = read_manifest(path)
    bearings = []
    for row in mf.rows:
        v = (row.get("path") or "").strip()
        if v and not Path(v).is_absolute() and mf.root == "manifest":
            row["path"] = str((path.parent / v).resolve())
        b = (row.get("bearing") or "").strip()
        if b.endswith((".yaml", ".yml")) and not Path(b).is_absolute():
            if ".." in Path(b).parts or not (path.parent / b).is_file():
                row["bearing"] = str((path.parent / b).resolve())
            elif b not in bearings:
                bearings.append(b)
    return mf.text(), bearings


def training_config_path() -> Path:
    """``training/configs/default.yaml``: every TrainConfig key with its default, for ``acbb train --config``."""
    return Path(importlib.util.find_spec("training").origin).parent / "configs" / "default.yaml"
