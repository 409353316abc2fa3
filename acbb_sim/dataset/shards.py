"""The rows' Parquet schema and the atomic writing of shards (and of ``acbb simulate --out`` files).

The column list and its documentation (:data:`COLUMN_DOCS`), the one table builder (:func:`rows_to_table`), the
dataset-level metadata every shard carries, and writes to a temporary name that is renamed into place.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections import Counter
from pathlib import Path
from string import Template

import numpy as np

from acbb_sim import __version__

from .checks import sha256_file
from .folder import FORMAT, FORMAT_VERSION
from .grid import CHANNELS, GridConfig
from .options import arrow_kind, column_docs
from .plan import Plan, Shard
from .simulate import FAULTS, ROW_COLUMNS

__all__ = [
    "EXTRA_COLUMNS",
    "shard_schema",
    "rows_to_table",
    "write_rows",
]

EXTRA_COLUMNS = ("sample_id", "condition_id", "split", "nominal_speed_rpm")
"""Columns the generator adds to the row schema of :mod:`acbb_sim.dataset.simulate`."""

BACKGROUND_COLUMNS = ("background_recording", "background_start_s", "background_speed_ratio",
                      "background_floor_rel")
"""Provenance columns of a grid with a measured ``background`` (hybrid dataset, :mod:`acbb_sim.dataset.background`)."""

COLUMN_DOCS = {
    "accel_y_m_s2": "ring acceleration along the radial load (y) [m/s^2], float32 list",
    "accel_x_m_s2": "ring acceleration across the load (x) [m/s^2], float32 list",
    "fs_hz": "sample rate [Hz]",
    "duration_s": "duration [s]",
    "fault": "class label: " + ", ".join(FAULTS),
    "defect_length_mm": "defect length along the rolling direction [mm] (0 for healthy)",
    "speed_rpm": "shaft speed of this sample [rpm] (nominal + jitter)",
    "radial_load_n": "radial load [N]",
    "axial_load_n": "axial load [N]",
    "bearing": "bearing name",
    "model": "dynamic model",
    "seed": "simulator seed: with the other columns, `acbb simulate --from-row DATASET:SAMPLE_ID` rebuilds the row",
    **column_docs(),  # the per-sample options (acbb_sim.dataset.options.OPTIONS)
    "bpfo_hz": "ball-pass frequency, outer race [Hz]",
    "bpfi_hz": "ball-pass frequency, inner race [Hz]",
    "bsf_hz": "ball spin frequency [Hz]",
    "ftf_hz": "fundamental train (cage) frequency [Hz]",
    "shaft_hz": "shaft frequency [Hz]",
    "status": "simulation status (always ok in the shards; failures are listed in dataset_info.json)",
    "acbb_sim_version": "package version that simulated the row",
    "sample_id": "sample number, unique in the dataset (condition_id * samples_per_condition + k)",
    "condition_id": "grid point number (order of the grid's cartesian product)",
    "split": "split of the sample's condition",
    "nominal_speed_rpm": "grid speed of the condition [rpm]",
    "background_recording": "hybrid datasets: the measured healthy recording under the sample (<file>:<signal_key>, "
                            "listed with its checksum in dataset_info.json grid.background)",
    "background_start_s": "hybrid datasets: where the background read starts in the recording's file [s] (a "
                          "warped segment's first 64 output samples are filter margin, cut)",
    "background_speed_ratio": "hybrid datasets: sample speed / recording speed, the time warp of the segment [-] "
                              "(1: used as recorded)",
    "background_floor_rel": "hybrid datasets: the segment's RMS as a share of the grid's reference fault's at this "
                            "condition [-] (null: a healthy sample, the background alone)",
}

LICENSE = "mit"
"""The license of the generated data: the project's (MIT, ``LICENSE``), as a Hugging Face license id."""
HOMEPAGE = "https://github.com/acbb-sim/acbb-sim"
CITATION = """\
@article{qin2020fault,
  author  = {Qin, Yi and Li, Chen and Cao, Fenfen and Chen, Haizhou},
  title   = {A fault dynamic model of high-speed angular contact ball bearings},
  journal = {Mechanism and Machine Theory},
  volume  = {143},
  pages   = {103627},
  year    = {2020},
  doi     = {10.1016/j.mechmachtheory.2019.103627}
}
@software{acbb_sim,
  author  = {{acbb-sim contributors}},
  title   = {acbb-sim: physics-based synthetic vibration data for high-speed angular contact ball bearing fault
             diagnosis},
  version = {$version},
  url     = {https://github.com/acbb-sim/acbb-sim},
  license = {MIT}
}"""
"""BibTeX of the model the data comes from and of this package (``$version``: the package version)."""

_STRING_COLUMNS = {"fault", "bearing", "model", "status", "acbb_sim_version", "split", "background_recording"}
_INT_COLUMNS = {"seed", "sample_id", "condition_id"}
_KNOWN_COLUMNS = {*ROW_COLUMNS, *EXTRA_COLUMNS, *BACKGROUND_COLUMNS}


# ----------------------------------------------------------------------------------------------
# Shards


def _columns(grid: GridConfig) -> list[str]:
    dropped = set(CHANNELS) - set(grid.signal.channels)
    return [c for c in ROW_COLUMNS if c not in dropped] + list(EXTRA_COLUMNS) \
        + (list(BACKGROUND_COLUMNS) if grid.background is not None else [])


def _arrow_type(name: str):
    """The Arrow type of a known column (the row's, the generator's extras, the background's); None for another."""
    import pyarrow as pa

    if name.startswith("accel_"):
        return pa.list_(pa.float32())
    kind = arrow_kind(name)  # an option column: by its table entry
    if kind is not None:
        return {"string": pa.string(), "int64": pa.int64(), "bool": pa.bool_(), "float64": pa.float64()}[kind]
    if name in _STRING_COLUMNS:
        return pa.string()
    if name in _INT_COLUMNS:
        return pa.int64()
    if name in _KNOWN_COLUMNS:
        return pa.float64()
    return None


def shard_schema(grid: GridConfig):
    """The Arrow schema of every shard of a grid (the same in all shards, empty ones included)."""
    import pyarrow as pa

    return pa.schema([pa.field(c, _arrow_type(c)) for c in _columns(grid)])


def _rows_schema(rows: list[dict]):
    """The schema of rows that no grid describes (``acbb simulate``): ``ROW_COLUMNS`` by their known types, then any
    other keys of the first row, typed from their values."""
    import pyarrow as pa

    extra = [k for k in (rows[0] if rows else {}) if k not in ROW_COLUMNS]
    return pa.schema([pa.field(c, _arrow_type(c) or pa.array([r.get(c) for r in rows]).type)
                      for c in (*ROW_COLUMNS, *extra)])


def rows_to_table(rows: list[dict], metadata: dict | None = None, schema=None):
    """Rows -> pyarrow Table: the one table builder of the shards and of ``acbb simulate --out``.

    Signals become float32 lists, every other column the type of ``schema`` (a grid's :func:`shard_schema`; None: the
    row columns' known types, see :func:`_rows_schema`); a column a row lacks is null. The key-value metadata is
    ``acbb_sim_version`` and ``metadata`` (values that are not strings as JSON).
    """
    import pyarrow as pa

    schema = _rows_schema(rows) if schema is None else schema
    arrays = []
    for fld in schema:
        values = [r.get(fld.name) for r in rows]
        if fld.name.startswith("accel_") and all(v is not None for v in values):
            signals = [np.asarray(v, dtype=np.float32) for v in values]
            offsets = np.zeros(len(rows) + 1, dtype=np.int32)
            offsets[1:] = np.cumsum([len(v) for v in signals])
            flat = np.concatenate(signals) if signals else np.zeros(0, np.float32)
            arrays.append(pa.ListArray.from_arrays(pa.array(offsets), pa.array(flat, type=pa.float32())))
        else:
            arrays.append(pa.array(values, type=fld.type))
    meta = {"acbb_sim_version": __version__, **(metadata or {})}
    meta = {k: v if isinstance(v, str) else json.dumps(v, sort_keys=True) for k, v in meta.items()}
    return pa.Table.from_arrays(arrays, schema=schema.with_metadata(meta))


def _atomic_write_bytes(path: Path, write, checksum: bool = False) -> dict | None:
    """Write via ``write(file)`` to a hidden temporary name, fsync, then rename over ``path``. With ``checksum``:
    returns ``{"sha256", "bytes"}`` of the file as written, read back before the rename."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        digest = None
        if checksum:
            sha, size = sha256_file(tmp)
            digest = {"sha256": sha, "bytes": size}
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return digest


def _atomic_write_text(path: Path, text: str) -> None:
    _atomic_write_bytes(path, lambda f: f.write(text.encode()))


def write_rows(path, rows: list[dict], metadata: dict | None = None) -> None:
    """Write simulated rows (``acbb simulate --out``) to one Parquet file, through the shards' atomic writer
    (``_atomic_write_bytes``: a temporary name, fsync, then rename; removed on failure)."""
    import pyarrow.parquet as pq

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = rows_to_table(rows, metadata)
    _atomic_write_bytes(path, lambda f: pq.write_table(table, f))


def stored_schema(grid: GridConfig):
    """The Arrow schema as a reader sees it in the Parquet shards (list items are named ``element`` there, not
    ``item`` as in :func:`shard_schema`): what the card's type column and ``dataset_info.json`` show."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = pa.BufferOutputStream()
    pq.write_table(shard_schema(grid).empty_table(), buf)
    return pq.read_schema(pa.BufferReader(buf.getvalue())).remove_metadata()


def _dataset_meta(plan: Plan) -> dict:
    """The dataset-level description stored in every shard's schema metadata (``acbb_dataset``): the same in all
    shards and in every state of the run (``acbb_shard`` holds each shard's own summary)."""
    grid = plan.grid
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "dataset_id": grid.dataset_id,
            "description": grid.description, "acbb_sim_version": __version__, "grid_sha256": grid.fingerprint(),
            "license": LICENSE, "homepage": HOMEPAGE, "citation": Template(CITATION).substitute(version=__version__),
            "labels": {"fault": list(FAULTS)}, "samples_planned": plan.n_samples,
            "splits": {name: sum(len(s.sample_ids) for s in plan.shards if s.split == name)
                       for name in plan.split_names() if any(s.split == name for s in plan.shards)},
            "shards": [s.name for s in plan.shards]}


def _write_shard(path: Path, plan: Plan, shard: Shard, rows: list[dict]) -> dict:
    import pyarrow.parquet as pq

    grid = plan.grid
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [{"sample_id": r["sample_id"], "condition_id": r["condition_id"], "split": r["split"],
               "fault": r["fault"], "seed": r["seed"], "status": r["status"]} for r in rows if r.get("status") != "ok"]
    summary = {
        "dataset_id": grid.dataset_id, "grid_sha256": grid.fingerprint(), "acbb_sim_version": __version__,
        "file": shard.name, "split": shard.split, "shard_index": shard.index, "shard_count": shard.count,
        "sample_ids": list(shard.sample_ids), "n_rows": len(ok),
        "counts_by_fault": {f: n for f, n in sorted(Counter(r["fault"] for r in ok).items())},
        "failed_samples": failed,
    }
    table = rows_to_table(ok, {"acbb_dataset": _dataset_meta(plan), "acbb_shard": summary,
                               "acbb_grid": grid.to_dict()}, shard_schema(grid))  # acbb_sim_version: added there
    # Dictionary encoding only for the label strings: on float signals it costs ~50 % more disk for nothing.
    labels = [f.name for f in table.schema if str(f.type) == "string"]
    checksum = _atomic_write_bytes(path, lambda f: pq.write_table(table, f, use_dictionary=labels), checksum=True)
    return {**summary, "checksum": checksum}  # the checksum: for dataset_info.json, not in the shard


def _read_summary(path: Path, fingerprint: str, shard: Shard) -> dict | None:
    """The summary of a finished shard, or None if the file is not a complete shard of this grid."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
        summary = json.loads(meta[b"acbb_shard"] if b"acbb_shard" in meta else meta[b"acbb_dataset"])  # or older
    except Exception:
        return None
    if summary.get("grid_sha256") != fingerprint or summary.get("sample_ids") != list(shard.sample_ids):
        return None
    return summary
